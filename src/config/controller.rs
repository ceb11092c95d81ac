//! The controllers: `[controller]` (which cascade flies), `[pid]` (the
//! paper cascade's gains, Table 4), `[anfis]` (the four ANFIS' training,
//! Table 2) and `[scaling]` (the gains `simulate` flies them with).

use super::{finite, non_negative, positive};
use crate::channels::{CHANNELS, FAMILIES};
use crate::keyed::{keyed, Keyed};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The controller structure a vehicle runs (docs/design.md §3): its kernel
/// file and shader section, its parameters, its controllers in the
/// catalogue (`controllers::catalogue`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cascade {
    /// The paper's cascade: x, y, z, φ, θ, ψ each a PID, ANFIS or ANFIS+I
    /// channel at the integrator's rate (Housny et al. 2020, Fig. 3).
    Paper,
    /// The Crazyflie firmware's PID cascade (crazyflie-firmware 2026.08,
    /// controller_pid.c): position → velocity → attitude → rate PIDs in the
    /// firmware's units, its legacy power distribution, its parameters by
    /// their firmware names (`[crazyflie]`, docs/design.md §20).
    Crazyflie,
    /// PX4's multicopter cascade (PX4-Autopilot main, mc_pos_control →
    /// mc_att_control → mc_rate_control → control_allocator): position P,
    /// velocity PID, thrust vector, quaternion attitude P with its
    /// reference model, rate PID, sequential desaturation, its parameters
    /// by their PX4 names (`[px4]`, docs/design.md §21).
    Px4,
}

impl Keyed for Cascade {
    const WHAT: &'static str = "cascade";
    const ALL: &'static [Cascade] = &[Cascade::Paper, Cascade::Crazyflie, Cascade::Px4];

    /// The config spelling.
    fn key(self) -> &'static str {
        match self {
            Cascade::Paper => "paper",
            Cascade::Crazyflie => "crazyflie",
            Cascade::Px4 => "px4",
        }
    }
}

keyed!(Cascade);

impl Cascade {
    /// The loops it runs, in the order the firmware runs them each tick;
    /// each may have its own rate (`[controller] rates`).
    pub fn loops(self) -> &'static [&'static str] {
        match self {
            // x, y, z → θ_d, φ_d, u_z; then φ, θ, ψ → torques.
            Cascade::Paper => &["position", "attitude"],
            // Position and velocity PIDs; then attitude and rate PIDs.
            Cascade::Crazyflie => &["position", "attitude"],
            // mc_pos_control; mc_att_control; mc_rate_control and the
            // control allocator (the gyro filters run every base tick).
            Cascade::Px4 => &["position", "attitude", "rate"],
        }
    }

    /// Each loop's rate when `[controller] rates` does not name it, Hz
    /// (`None`: every step). The Crazyflie's are the firmware's
    /// POSITION_RATE and ATTITUDE_RATE (stabilizer_types.h), which its PIDs'
    /// dt assume.
    pub fn default_rate(self, l: &str) -> Option<f64> {
        match (self, l) {
            (Cascade::Crazyflie, "position") => Some(100.0),
            (Cascade::Crazyflie, "attitude") => Some(500.0),
            // mc_pos_control on each EKF2 output (100 Hz), mc_att_control on
            // each vehicle_attitude (IMU_INTEG_RATE, 200 Hz), mc_rate_control
            // on each vehicle_angular_velocity (IMU_GYRO_RATEMAX, 400 Hz).
            (Cascade::Px4, "position") => Some(100.0),
            (Cascade::Px4, "attitude") => Some(200.0),
            (Cascade::Px4, "rate") => Some(400.0),
            _ => None,
        }
    }
}

/// `[controller]`: what flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The cascade every flight flies and every swarm tunes (default `paper`).
    pub cascade: Cascade,
    /// Rate of each of the cascade's loops, Hz, by name (the paper
    /// cascade's: `position`, `attitude`); a loop not named runs every
    /// step. Each rate must divide the base tick 1/`sim.dt`: a loop runs
    /// on ticks k with k mod (1/(dt·rate)) = 0, as the firmware's
    /// RATE_DO_EXECUTE does, and holds its output in between. Empty by
    /// default: every loop at the integrator's rate.
    // Not written when empty: a config.toml (and a checkpoint's
    // fingerprint) of a single-rate run is what it was before rates existed.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub rates: std::collections::BTreeMap<String, f64>,
}

impl ControllerConfig {
    /// Every named loop is the cascade's and its rate divides the base tick.
    pub(super) fn validate(&self, dt: f64) -> Result<()> {
        let loops = self.cascade.loops();
        let base = 1.0 / dt;
        for (name, hz) in &self.rates {
            if !loops.contains(&name.as_str()) {
                bail!(
                    "controller.rates.{name}: the {} cascade has no loop '{name}' (its loops: {})",
                    self.cascade,
                    loops.join(", ")
                );
            }
            positive(&format!("controller.rates.{name}"), *hz)?;
        }
        for name in loops {
            let Some(hz) = self
                .rates
                .get(*name)
                .copied()
                .or(self.cascade.default_rate(name))
            else {
                continue;
            };
            let ticks = base / hz;
            let n = ticks.round();
            if n < 1.0 || (ticks - n).abs() > 1e-9 * ticks {
                bail!(
                    "controller.rates.{name} = {hz} Hz does not divide the base tick of {base} Hz (sim.dt = {dt} s): use {base} Hz divided by a whole number"
                );
            }
        }
        self.validate_nesting(dt)
    }

    /// PX4's loops nest: the position loop's period a multiple of the
    /// attitude loop's, the attitude's of the rate loop's (a new setpoint
    /// then reaches the inner loop on the tick it is made).
    pub(super) fn validate_nesting(&self, dt: f64) -> Result<()> {
        if self.cascade != Cascade::Px4 {
            return Ok(());
        }
        let e = self.every(dt);
        if e[0] % e[1] != 0 || e[1] % e[2] != 0 {
            bail!(
                "controller.rates: PX4's loops must nest (the rate loop's rate a whole multiple of the attitude loop's, that of the position loop's): got position every {} ticks, attitude every {}, rate every {}",
                e[0], e[1], e[2]
            );
        }
        Ok(())
    }

    /// Each loop's period in base ticks, in [`Cascade::loops`] order.
    pub fn every(&self, dt: f64) -> Vec<u32> {
        self.cascade
            .loops()
            .iter()
            .map(
                |l| match self.rates.get(*l).copied().or(self.cascade.default_rate(l)) {
                    Some(hz) => (1.0 / (dt * hz)).round() as u32,
                    None => 1,
                },
            )
            .collect()
    }

    /// Every loop at the integrator's rate.
    pub fn single_rate(&self, dt: f64) -> bool {
        self.every(dt).iter().all(|n| *n == 1)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain (command unit per error unit).
    pub kp: f64,
    /// Integral gain (per error unit·s).
    pub ki: f64,
    /// Derivative gain (per error unit/s).
    pub kd: f64,
}

/// Paper Table 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidConfig {
    /// N of the derivative filter kd·N·s/(s+N), rad/s (default 100; N·dt < 1).
    pub derivative_filter: f64,
    /// Per channel (Table 4): x, y → θ_d, φ_d (rad per m), z → thrust (N per
    /// m), φ, θ, ψ → torque (N·m per rad).
    pub x: PidGains,
    /// y → φ_d, rad per m (Table 4: the signs mirror x's).
    pub y: PidGains,
    /// z → thrust about m·g, N per m.
    pub z: PidGains,
    /// φ → τφ, N·m per rad.
    pub phi: PidGains,
    /// θ → τθ, N·m per rad.
    pub theta: PidGains,
    /// ψ → τψ, N·m per rad.
    pub psi: PidGains,
}

impl PidConfig {
    /// Gains in channel order x, y, z, φ, θ, ψ.
    pub fn channels(&self) -> [PidGains; 6] {
        [self.x, self.y, self.z, self.phi, self.theta, self.psi]
    }
}

impl PidConfig {
    /// Finite gains; a derivative filter forward Euler keeps stable at `dt`.
    pub(super) fn validate(&self, dt: f64) -> Result<()> {
        positive("pid.derivative_filter", self.derivative_filter)?;
        if self.derivative_filter * dt >= 1.0 {
            bail!(
                "pid.derivative_filter × sim.dt = {} must be below 1 for the forward-Euler filter to be stable",
                self.derivative_filter * dt
            );
        }
        for (name, g) in CHANNELS.iter().zip(self.channels()) {
            finite(&format!("pid.{name}.kp"), g.kp)?;
            finite(&format!("pid.{name}.ki"), g.ki)?;
            finite(&format!("pid.{name}.kd"), g.kd)?;
        }
        Ok(())
    }
}

/// ANFIS training of the four controller families (paper Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnfisConfig {
    /// Gaussian MFs per input (default 3; the flight kernel runs exactly 3).
    pub mfs: u32,
    /// Hybrid-learning epochs (default 20).
    pub epochs: u32,
    /// Stop once the training RMSE reaches this, in u's unit (default 0).
    pub error_goal: f64,
    /// Initial premise step size (default 0.01, MATLAB's; ×1.1 / ×0.9 rule).
    pub initial_step: f64,
    /// Fraction of the samples that train; the rest check (default 0.7).
    pub split: f64,
    /// Seeds the split (default 2020).
    pub seed: u64,
    /// Record (e, ė, u) every N-th step of the PID flight (default 10).
    pub sample_every: u32,
    /// What u is (default `pd`).
    pub target: TrainTarget,
    /// The premise step-size rule: `matlab` (MathWorks' exactly) or
    /// `legacy` (quadtune 0.1's; the default, so the paper's default run
    /// keeps its results byte for byte).
    pub step_rule: crate::anfis::train::StepRule,
}

/// What the ANFIS learns from the PID flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainTarget {
    /// kp·e + kd·ė: the integral stays beside the ANFIS (ANFIS+I ≈ PID).
    Pd,
    /// kp·e + ki·∫e + kd·ė: the PID's whole output.
    Total,
}

/// Input/output scaling gains of one family.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilyGains {
    /// Input gain on e, dimensionless (1 = unscaled).
    pub ge: f64,
    /// Input gain on ė, dimensionless.
    pub gd: f64,
    /// Output gain, dimensionless.
    pub gu: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalingConfig {
    /// Per family (default 1 everywhere: the unscaled ANFIS).
    pub xy: FamilyGains,
    /// The z family.
    pub z: FamilyGains,
    /// The attitude family (φ and θ).
    pub att: FamilyGains,
    /// The ψ family.
    pub yaw: FamilyGains,
}

impl ScalingConfig {
    /// The 12 gains in kernel order (Ge, Gd, Gu per family xy, z, att, yaw).
    pub fn gains(&self) -> [f32; 12] {
        let mut g = [0.0f32; 12];
        for (f, fg) in self.families().iter().enumerate() {
            g[3 * f] = fg.ge as f32;
            g[3 * f + 1] = fg.gd as f32;
            g[3 * f + 2] = fg.gu as f32;
        }
        g
    }

    /// Per family, in `channels::FAMILIES` order.
    pub fn families(&self) -> [FamilyGains; 4] {
        [self.xy, self.z, self.att, self.yaw]
    }
}

impl AnfisConfig {
    /// 3 MFs (the kernel's 3×3 rules), epochs within the limit, a split
    /// that leaves both halves, a seed TOML can write.
    pub(super) fn validate(&self) -> Result<()> {
        let a = self;
        if a.mfs != 3 {
            bail!("anfis.mfs must be 3 for the flight controllers (the kernel runs 3×3 rules), got {}", a.mfs);
        }
        if a.epochs == 0 {
            bail!("anfis.epochs must be at least 1");
        }
        non_negative("anfis.error_goal", a.error_goal)?;
        positive("anfis.initial_step", a.initial_step)?;
        if !(a.split > 0.0 && a.split < 1.0) {
            bail!(
                "anfis.split must be strictly between 0 and 1, got {}",
                a.split
            );
        }
        if a.sample_every == 0 {
            bail!("anfis.sample_every must be at least 1");
        }
        crate::limits::admit_epochs("anfis.epochs", a.epochs as usize)?;
        super::toml_seed("anfis.seed", a.seed)
    }
}

impl ScalingConfig {
    /// Finite gains.
    pub(super) fn validate(&self) -> Result<()> {
        for (name, fg) in FAMILIES.iter().zip(self.families()) {
            finite(&format!("scaling.{name}.ge"), fg.ge)?;
            finite(&format!("scaling.{name}.gd"), fg.gd)?;
            finite(&format!("scaling.{name}.gu"), fg.gu)?;
        }
        Ok(())
    }
}
