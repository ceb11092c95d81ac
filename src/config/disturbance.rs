//! `[wind]` and `[noise]`: what disturbs a flight from outside the plant
//! (docs/design.md §10).

use super::{finite, non_negative, positive};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// Wind w(t) = w₀ + g(t) + Σ aₖ·sin(Ωₖt + φₖ) per earth axis, m/s, with one
/// discrete 1−cos gust g(t) = ½·A·(1 − cos(2π(t − t_g)/L))·n̂ for
/// t_g ≤ t ≤ t_g + L (MIL-F-8785C's shape). It acts through the drag
/// c_d·(w − v) and is held over each step, like the control. Default calm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindConfig {
    /// Mean wind w₀, m/s, earth frame x, y, z (default 0).
    pub mean: [f64; 3],
    /// Gust amplitude A, m/s (default 0: no gust).
    pub gust_amplitude: f64,
    /// Gust direction n̂ (normalised here; default x).
    pub gust_direction: [f64; 3],
    /// Gust start t_g, s (default 0).
    pub gust_start: f64,
    /// Gust length L, s (default 1; may outlast the flight).
    pub gust_length: f64,
    /// Up to three sinusoidal components per axis (default none).
    pub sines: Vec<WindSine>,
}

/// Sensor noise (docs/design.md §10): the controller sees each measured channel plus
/// σ·n, n a unit-variance Irwin–Hall sample drawn per step from a
/// counter-based hash of (seed, step, channel) — the same for every particle
/// of a scenario. The envelope and the ITAE use the true state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// σ per measured channel (default 0 everywhere).
    pub sigma: NoiseSigma,
    /// Seeds the noise (at most 2³² − 1; default 1).
    pub seed: u64,
}

/// σ per measured channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSigma {
    /// Position x, y, z, m.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Attitude φ, θ, ψ, rad.
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    /// Vertical rate ż, m/s (the z loop's D signal).
    pub vz: f64,
    /// Horizontal velocity vx, vy (m/s, earth frame) and the gyro's body
    /// rates p, q, r (rad/s): measured by the firmware cascades only (the
    /// paper's cascade reads neither). Default 0, and then not written.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub vx: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub vy: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub p: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub q: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub r: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The names of [`NoiseSigma::motion`]'s channels.
pub const MOTION_CHANNELS: [&str; 5] = ["vx", "vy", "p", "q", "r"];

impl NoiseSigma {
    /// No noise on any channel.
    pub const ZERO: NoiseSigma = NoiseSigma {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        phi: 0.0,
        theta: 0.0,
        psi: 0.0,
        vz: 0.0,
        vx: 0.0,
        vy: 0.0,
        p: 0.0,
        q: 0.0,
        r: 0.0,
    };

    /// In `kernel::noise::NOISE_CHANNELS` order.
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.x, self.y, self.z, self.phi, self.theta, self.psi, self.vz,
        ]
    }

    /// vx, vy, p, q, r ([`MOTION_CHANNELS`]): what only a firmware cascade
    /// measures.
    pub fn motion(&self) -> [f64; 5] {
        [self.vx, self.vy, self.p, self.q, self.r]
    }

    /// Every channel scaled by `f`.
    pub fn scaled(&self, f: f64) -> NoiseSigma {
        NoiseSigma {
            x: f * self.x,
            y: f * self.y,
            z: f * self.z,
            phi: f * self.phi,
            theta: f * self.theta,
            psi: f * self.psi,
            vz: f * self.vz,
            vx: f * self.vx,
            vy: f * self.vy,
            p: f * self.p,
            q: f * self.q,
            r: f * self.r,
        }
    }

    /// σ ≥ 0 on every channel, named under `section`.
    pub(super) fn validate(&self, section: &str) -> Result<()> {
        let names = crate::channels::SENSED.iter().chain(MOTION_CHANNELS.iter());
        let values = self.as_array().into_iter().chain(self.motion());
        for (name, v) in names.zip(values) {
            non_negative(&format!("{section}.{name}"), v)?;
        }
        Ok(())
    }
}

/// `[impulse]`: a rate disturbance (docs/design.md §20) — a torque τ (N·m,
/// body x, y, z) held from `at` for `length` seconds, as a knock or a
/// bump against a frame would give. Default none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpulseConfig {
    /// τ, N·m, body frame (default 0: none).
    pub torque: [f64; 3],
    /// Its start, s (default 5).
    pub at: f64,
    /// How long it acts, s (default 0.01; the angular impulse is τ·length).
    pub length: f64,
}

impl Default for ImpulseConfig {
    fn default() -> ImpulseConfig {
        ImpulseConfig {
            torque: [0.0; 3],
            at: 5.0,
            length: 0.01,
        }
    }
}

impl ImpulseConfig {
    /// Whether any torque acts.
    pub fn is_on(&self) -> bool {
        self.torque != [0.0; 3]
    }

    /// Not written into a config when it is the default (none).
    pub fn is_default(&self) -> bool {
        *self == ImpulseConfig::default()
    }

    /// Finite torques, a start, a positive length.
    pub(super) fn validate(&self) -> Result<()> {
        for (i, v) in self.torque.iter().enumerate() {
            finite(&format!("impulse.torque[{i}]"), *v)?;
        }
        finite("impulse.at", self.at)?;
        positive("impulse.length", self.length)
    }
}

/// One sinusoidal wind component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSine {
    /// The earth axis it blows along.
    pub axis: WindAxis,
    /// a, m/s.
    pub amplitude: f64,
    /// Ω, rad/s.
    pub omega: f64,
    /// φ, rad.
    pub phase: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindAxis {
    X,
    Y,
    Z,
}

impl WindAxis {
    pub fn index(self) -> usize {
        self as usize
    }
}

impl WindConfig {
    /// No wind at all (drag may still act, against the drone's own motion).
    pub fn is_calm(&self) -> bool {
        self.mean == [0.0; 3]
            && self.gust_amplitude == 0.0
            && self.sines.iter().all(|s| s.amplitude == 0.0)
    }
}

impl WindConfig {
    /// Finite components, a direction for a gust, at most three sines per axis.
    pub(super) fn validate(&self) -> Result<()> {
        let w = self;
        for (i, v) in w.mean.iter().enumerate() {
            finite(&format!("wind.mean[{i}]"), *v)?;
        }
        non_negative("wind.gust_amplitude", w.gust_amplitude)?;
        for (i, v) in w.gust_direction.iter().enumerate() {
            finite(&format!("wind.gust_direction[{i}]"), *v)?;
        }
        if w.gust_amplitude > 0.0 && w.gust_direction == [0.0; 3] {
            bail!("wind.gust_direction must not be zero when wind.gust_amplitude is set");
        }
        finite("wind.gust_start", w.gust_start)?;
        positive("wind.gust_length", w.gust_length)?;
        let mut per_axis = [0usize; 3];
        for (i, s) in w.sines.iter().enumerate() {
            finite(&format!("wind.sines[{i}].amplitude"), s.amplitude)?;
            non_negative(&format!("wind.sines[{i}].omega"), s.omega)?;
            finite(&format!("wind.sines[{i}].phase"), s.phase)?;
            per_axis[s.axis.index()] += 1;
            if per_axis[s.axis.index()] > 3 {
                bail!(
                    "wind.sines: at most three components per axis, axis {:?} has more",
                    s.axis
                );
            }
        }
        Ok(())
    }
}

impl NoiseConfig {
    /// σ ≥ 0 per channel; a seed the kernel's 32-bit hash takes.
    pub(super) fn validate(&self) -> Result<()> {
        self.sigma.validate("noise.sigma")?;
        if self.seed > u32::MAX as u64 {
            bail!(
                "noise.seed is {}; at most {} (the kernel hashes 32 bits)",
                self.seed,
                u32::MAX
            );
        }
        Ok(())
    }
}
