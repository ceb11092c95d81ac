//! `[ensemble]`: the distributions scenario ensembles are drawn from (docs/design.md
//! §11). Every quantity is uniform on a closed range `[lo, hi]` (a range
//! with lo = hi is that value); symmetric offsets are a half-width `a`
//! (uniform on [−a, a]). The defaults are the paper's nominal flight, so an
//! ensemble of the defaults is N copies of it (each with its own noise seed).
//! Off by default: `training = 0` tunes on `[tune] scenarios`, as the paper.

use super::{finite, non_negative, positive, NoiseSigma};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// A closed range `[lo, hi]` a quantity is drawn uniformly from.
pub type Range = [f64; 2];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleConfig {
    /// Training scenarios every particle flies (default 0: no ensemble, the
    /// swarm flies `[tune] scenarios`). `tune --ensemble N` overrides it.
    pub training: usize,
    /// Held-out scenarios flown by every controller after tuning, never seen
    /// by the tuner (default 0). `tune --holdout M` overrides it.
    pub holdout: usize,
    /// Seeds the draw (default 2021; the held-out set uses another stream).
    pub seed: u64,
    /// Also fly the fixed stress set (docs/design.md §11) with every controller
    /// (default false).
    pub stress: bool,
    /// True mass / nominal, dimensionless (default [1, 1]).
    pub mass: Range,
    /// True Jx, Jy, Jz / nominal, each axis drawn (default [1, 1]).
    pub inertia: Range,
    /// True thrust coefficient k / nominal (default [1, 1]).
    pub thrust_coeff: Range,
    /// True drag-torque coefficient d / nominal (default [1, 1]).
    pub drag_coeff: Range,
    /// Motor time constant τ_m, s (default [0, 0]; a draw below one step of
    /// `sim.dt` is taken as 0: RK4 cannot resolve it).
    pub motor_tau: Range,
    /// True airframe motor time constants / nominal, one factor for
    /// tau_up and tau_down (default [1, 1]; an `[airframe]`'s lag: the
    /// paper plant's is `motor_tau`).
    // Not written at [1, 1]: a config.toml (and a checkpoint's fingerprint)
    // is then what it was before the factor existed.
    #[serde(default = "unit_range", skip_serializing_if = "is_unit_range")]
    pub motor_tau_scale: Range,
    /// Translational drag c_d, N·s/m (default [0, 0]; wind acts through it).
    pub drag_translational: Range,
    /// Mean wind speed, m/s, horizontal, in a uniformly random direction
    /// (default [0, 0]).
    pub wind_speed: Range,
    /// 1−cos gust amplitude A, m/s, horizontal, random direction (default [0, 0]).
    pub gust_amplitude: Range,
    /// Gust length L, s (default [1, 1]).
    pub gust_length: Range,
    /// Gust start t_g, s (default [0, 0]).
    pub gust_start: Range,
    /// Factor on `noise_sigma` (default [0, 0]: no noise).
    pub noise: Range,
    /// Sensor noise σ at factor 1, per measured channel (m, rad, m/s).
    pub noise_sigma: NoiseSigma,
    /// Initial position offset half-width per axis x, y, z, m (default 0).
    pub initial_position: f64,
    /// Initial φ, θ half-width, rad (default 0).
    pub initial_attitude: f64,
    /// Initial velocity half-width per axis, m/s (default 0).
    pub initial_velocity: f64,
    /// Relative payload δ added during the flight (default [0, 0]: none).
    pub payload: Range,
    /// When it is added, s (default [15, 15]).
    pub payload_at: Range,
    /// Step heights, m (rad for ψ); a range across 0 flies both directions
    /// (defaults: the paper's 0.1, 0.15, 0.1, 0).
    pub step_x: Range,
    pub step_y: Range,
    pub step_z: Range,
    pub step_psi: Range,
    /// Step time, s, the same for every axis of a scenario (default [0, 0]).
    pub step_at: Range,
    /// Prefilter time constant τ, s (default [1, 1]).
    pub prefilter_tau: Range,
    /// Probability that a scenario's references are not prefiltered at all
    /// (default 0).
    pub unfiltered: f64,
    /// Hard-scenario mining for the robust swarms (default off: pool 0).
    pub mining: MiningConfig,
}

/// `[ensemble] mining`: every `every` iterations the robust swarm's current
/// best is flown on a pool of `pool` scenarios drawn from their own seed
/// stream (never the held-out one, never the training one) in one batch,
/// and the `add` worst of them (diverged first, then highest cost; ties by
/// pool index; a scenario mined once is not mined again) join the training
/// set. At most `cap` mined scenarios are kept: beyond it the
/// earliest-mined leave (the drawn training set never does). The personal
/// bests are then flown again on the new set (one batch), so the swarm
/// compares costs of one objective. PSO only; without training scenarios
/// (no robust swarm) it does nothing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MiningConfig {
    /// Pool scenarios (default 0: no mining).
    pub pool: usize,
    /// Scenarios added per mining (default 4).
    pub add: usize,
    /// Iterations between minings: before iterations every, 2·every, …
    /// (default 2).
    pub every: usize,
    /// Most mined scenarios in the training set at once (default 16).
    pub cap: usize,
}

impl MiningConfig {
    pub fn is_on(&self) -> bool {
        self.pool > 0
    }

    pub fn validate(&self) -> Result<()> {
        if !self.is_on() {
            return Ok(());
        }
        // The pool is drawn and flown as one batch of scenarios: admitted
        // like any other scenario count, before anything is allocated.
        if self.pool > crate::limits::MAX_SCENARIOS {
            bail!(
                "ensemble.mining.pool is {}; at most {} scenarios are allowed",
                self.pool,
                crate::limits::MAX_SCENARIOS
            );
        }
        crate::limits::admit_memory(
            &format!("ensemble.mining.pool = {} scenarios", self.pool),
            (self.pool as u64).saturating_mul(crate::limits::BYTES_PER_SCENARIO),
        )?;
        if self.add == 0 || self.add > self.pool {
            bail!(
                "ensemble.mining.add must be between 1 and the pool ({}), got {}",
                self.pool,
                self.add
            );
        }
        if self.every == 0 {
            bail!("ensemble.mining.every must be at least 1");
        }
        if self.cap < self.add {
            bail!(
                "ensemble.mining.cap ({}) must hold at least one mining's {} scenarios",
                self.cap,
                self.add
            );
        }
        Ok(())
    }
}

impl EnsembleConfig {
    /// Whether the run tunes on an ensemble, validates on one, or flies the
    /// stress set; false for the paper's run.
    pub fn is_on(&self) -> bool {
        self.training > 0 || self.holdout > 0 || self.stress
    }

    /// Every named range, for validation (name, range, lower limit kind).
    fn ranges(&self) -> [(&'static str, Range, Floor); 22] {
        use Floor::*;
        [
            ("mass", self.mass, Positive),
            ("inertia", self.inertia, Positive),
            ("thrust_coeff", self.thrust_coeff, Positive),
            ("drag_coeff", self.drag_coeff, Positive),
            ("motor_tau", self.motor_tau, NonNegative),
            ("motor_tau_scale", self.motor_tau_scale, Positive),
            ("drag_translational", self.drag_translational, NonNegative),
            ("wind_speed", self.wind_speed, NonNegative),
            ("gust_amplitude", self.gust_amplitude, NonNegative),
            ("gust_length", self.gust_length, Positive),
            ("gust_start", self.gust_start, Any),
            ("noise", self.noise, NonNegative),
            ("payload", self.payload, AboveMinusOne),
            ("payload_at", self.payload_at, Any),
            ("step_x", self.step_x, Any),
            ("step_y", self.step_y, Any),
            ("step_z", self.step_z, Any),
            ("step_psi", self.step_psi, Any),
            ("step_at", self.step_at, Any),
            ("prefilter_tau", self.prefilter_tau, NonNegative),
            (
                "initial_position",
                [0.0, self.initial_position],
                NonNegative,
            ),
            (
                "initial_velocity",
                [0.0, self.initial_velocity],
                NonNegative,
            ),
        ]
    }

    /// Checks every range and count; the error names the field.
    pub fn validate(&self, tilt_bound: f64) -> Result<()> {
        for (name, [lo, hi], floor) in self.ranges() {
            let field = format!("ensemble.{name}");
            finite(&format!("{field}[0]"), lo)?;
            finite(&format!("{field}[1]"), hi)?;
            if lo > hi {
                bail!("{field}: the lower end {lo} is above the upper end {hi}");
            }
            match floor {
                Floor::Positive => positive(&format!("{field}[0]"), lo)?,
                Floor::NonNegative => non_negative(&format!("{field}[0]"), lo)?,
                Floor::AboveMinusOne if lo <= -1.0 => {
                    bail!("{field}[0] must be greater than -1 (the mass stays positive), got {lo}")
                }
                _ => {}
            }
        }
        non_negative("ensemble.initial_attitude", self.initial_attitude)?;
        if self.initial_attitude >= tilt_bound {
            bail!(
                "ensemble.initial_attitude {} rad reaches the flight envelope (|φ|, |θ| < {tilt_bound})",
                self.initial_attitude
            );
        }
        self.mining.validate()?;
        if !(0.0..=1.0).contains(&self.unfiltered) {
            bail!(
                "ensemble.unfiltered is a probability in [0, 1], got {}",
                self.unfiltered
            );
        }
        self.noise_sigma.validate("ensemble.noise_sigma")?;
        if self.seed > i64::MAX as u64 {
            bail!("ensemble.seed is {}; at most 2^63 − 1", self.seed);
        }
        for (name, n) in [
            ("ensemble.training (--ensemble)", self.training),
            ("ensemble.holdout (--holdout)", self.holdout),
        ] {
            if n > crate::limits::MAX_SCENARIOS {
                bail!(
                    "{name} is {n}; at most {} scenarios are allowed",
                    crate::limits::MAX_SCENARIOS
                );
            }
        }
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Floor {
    Any,
    Positive,
    NonNegative,
    AboveMinusOne,
}

fn unit_range() -> Range {
    [1.0, 1.0]
}

fn is_unit_range(r: &Range) -> bool {
    *r == [1.0, 1.0]
}
