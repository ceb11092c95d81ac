//! The flight itself: `[sim]` (step and horizon), `[payload]` (the paper's
//! Fig. 12 test), `[envelope]` (where a flight counts as diverged) and
//! `[reference]` (the trajectory and the start).

use super::{finite, non_negative, positive};
use crate::channels::REFERENCE_AXES;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// RK4 step, s, with the control held over it (default 0.001).
    pub dt: f64,
    /// Flight length, s (default 30; horizon/dt ≤ 2²⁴ steps).
    pub horizon: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadConfig {
    /// Relative mass added, dimensionless (default 0; the paper's test: 0.10, 0.15).
    pub delta: f64,
    /// Time it is added, s (default 15).
    pub at: f64,
    /// The inertia grows by the same factor (default true).
    pub scale_inertia: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeConfig {
    /// |φ|, |θ| must stay below π/2 − this, rad (default 0.05).
    pub tilt_margin: f64,
    /// |x − x_r|, |y − y_r|, |z − z_r| bound, m (default 10).
    pub max_position_error: f64,
    /// |ψ − ψ_r| bound, rad (default 3.14).
    pub max_yaw_error: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    /// Time constant τ of the prefilter 1/(τs+1) on every reference, s
    /// (default 1; 0 = none). Ours: docs/design.md §2's reconstruction.
    pub prefilter_tau: f64,
    /// Start x, y, z (m) and ψ (rad) (default 0).
    pub initial: [f64; 4],
    /// Start φ, θ, rad (default 0: level).
    pub initial_attitude: [f64; 2],
    /// Start earth-frame velocity vx, vy, vz, m/s (default 0: at rest).
    pub initial_velocity: [f64; 3],
    /// Start body rates p, q, r, rad/s (default 0).
    pub initial_body_rates: [f64; 3],
    /// x, m (default a 0.1 m step at 0 s).
    pub x: AxisReference,
    /// y, m (default a 0.15 m step).
    pub y: AxisReference,
    /// z, m (default a 0.1 m step).
    pub z: AxisReference,
    /// ψ, rad (default 0).
    pub psi: AxisReference,
    /// The loop the setpoints enter (default `position`; the others fly
    /// PX4's cascade only). See [`Level`].
    #[serde(default, skip_serializing_if = "Level::is_position")]
    pub level: Level,
}

/// Where a flight's setpoints enter the cascade, as an Offboard setpoint
/// would (docs/design.md §21, "PX4's own flights"): no flight-task
/// smoothing, the rows x, y, z, psi read in the level's units and in
/// quadtune's frames (world z up, body z up).
///
/// - `position`: x, y, z (m) and ψ (rad), every cascade.
/// - `velocity`: x, y, z are vx, vy, vz (m/s, world), psi the heading
///   (rad); the position is free.
/// - `attitude`: x is φ, y is θ (rad), psi the heading ψ (rad); the
///   thrust is held at the hover thrust (z must not move).
/// - `rate`: x, y, psi are the body rates p, q, r (rad/s), what
///   PX4's autotune steps; the thrust is held at hover (z must not move).
///
/// The cost's channels x, y, z, ψ are the level's errors: position,
/// velocity, (φ, θ, climb rate ż, ψ) or (p, q, ż, r), measured − setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Level {
    #[default]
    Position,
    Velocity,
    Attitude,
    Rate,
}

impl crate::keyed::Keyed for Level {
    const WHAT: &'static str = "reference level";
    const ALL: &'static [Level] = &[
        Level::Position,
        Level::Velocity,
        Level::Attitude,
        Level::Rate,
    ];

    fn key(self) -> &'static str {
        match self {
            Level::Position => "position",
            Level::Velocity => "velocity",
            Level::Attitude => "attitude",
            Level::Rate => "rate",
        }
    }
}

crate::keyed::keyed!(Level);

impl Level {
    pub fn is_position(&self) -> bool {
        *self == Level::Position
    }

    /// The kernel's code (`FlightParams::level`).
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The units of rows x, y, z, psi at this level (the cost's units).
    pub fn units(self) -> [&'static str; 4] {
        match self {
            Level::Position => ["m", "m", "m", "rad"],
            Level::Velocity => ["m/s", "m/s", "m/s", "rad"],
            Level::Attitude => ["rad", "rad", "m/s", "rad"],
            Level::Rate => ["rad/s", "rad/s", "m/s", "rad/s"],
        }
    }
}

impl ReferenceConfig {
    /// The four axes in `channels::REFERENCE_AXES` order (x, y, z, ψ).
    pub fn axes(&self) -> [&AxisReference; 4] {
        [&self.x, &self.y, &self.z, &self.psi]
    }
}

/// r(t) = offset + step·H(t−step_at) + ramp·max(t−ramp_at, 0) + amplitude·sin(omega·t + phase).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AxisReference {
    /// Constant part, m (rad for ψ).
    pub offset: f64,
    /// Step height, m (rad).
    pub step: f64,
    /// Step time, s.
    pub step_at: f64,
    /// Ramp slope, m/s (rad/s).
    pub ramp: f64,
    /// Ramp start, s.
    pub ramp_at: f64,
    /// Sine amplitude, m (rad).
    pub amplitude: f64,
    /// Sine angular frequency, rad/s.
    pub omega: f64,
    /// Sine phase, rad.
    pub phase: f64,
}

impl SimConfig {
    /// A positive step, at least one of them, no more than the kernel's limit.
    pub(super) fn validate(&self) -> Result<()> {
        positive("sim.dt", self.dt)?;
        positive("sim.horizon", self.horizon)?;
        if self.horizon < self.dt {
            bail!(
                "sim.horizon ({}) must be at least one step of sim.dt ({})",
                self.horizon,
                self.dt
            );
        }
        let steps = (self.horizon / self.dt).round();
        crate::limits::admit_steps("sim.horizon / sim.dt", steps.min(u64::MAX as f64) as u64)
    }
}

impl EnvelopeConfig {
    /// Positive bounds; a tilt margin that leaves some tilt.
    pub(super) fn validate(&self) -> Result<()> {
        positive("envelope.tilt_margin", self.tilt_margin)?;
        positive("envelope.max_position_error", self.max_position_error)?;
        positive("envelope.max_yaw_error", self.max_yaw_error)?;
        if self.tilt_margin >= std::f64::consts::FRAC_PI_2 {
            bail!(
                "envelope.tilt_margin must be below π/2, got {}",
                self.tilt_margin
            );
        }
        Ok(())
    }

    /// The largest |φ|, |θ| a flight may reach, rad.
    pub fn max_tilt(&self) -> f64 {
        std::f64::consts::FRAC_PI_2 - self.tilt_margin
    }
}

impl PayloadConfig {
    /// Finite; the mass stays positive.
    pub(super) fn validate(&self) -> Result<()> {
        finite("payload.delta", self.delta)?;
        finite("payload.at", self.at)?;
        if self.delta <= -1.0 {
            bail!(
                "payload.delta must be greater than -1 (the mass stays positive), got {}",
                self.delta
            );
        }
        Ok(())
    }
}

impl ReferenceConfig {
    /// Finite values; a start attitude inside the envelope (|φ|, |θ| < `tilt`).
    pub(super) fn validate(&self, tilt: f64) -> Result<()> {
        let r = self;
        non_negative("reference.prefilter_tau", r.prefilter_tau)?;
        for (name, values) in [
            ("reference.initial", &r.initial[..]),
            ("reference.initial_attitude", &r.initial_attitude[..]),
            ("reference.initial_velocity", &r.initial_velocity[..]),
            ("reference.initial_body_rates", &r.initial_body_rates[..]),
        ] {
            for (i, v) in values.iter().enumerate() {
                finite(&format!("{name}[{i}]"), *v)?;
            }
        }
        if let Some(a) = r.initial_attitude.iter().find(|a| a.abs() >= tilt) {
            bail!("reference.initial_attitude: {a} rad is outside the flight envelope (|φ|, |θ| < π/2 − envelope.tilt_margin = {tilt})");
        }
        for (axis, r) in REFERENCE_AXES.iter().zip(r.axes()) {
            for (f, v) in [
                ("offset", r.offset),
                ("step", r.step),
                ("step_at", r.step_at),
                ("ramp", r.ramp),
                ("ramp_at", r.ramp_at),
                ("amplitude", r.amplitude),
                ("omega", r.omega),
                ("phase", r.phase),
            ] {
                finite(&format!("reference.{axis}.{f}"), v)?;
            }
        }
        let z_moves = r.z.step != 0.0 || r.z.ramp != 0.0 || r.z.amplitude != 0.0;
        if matches!(r.level, Level::Attitude | Level::Rate) && z_moves {
            bail!(
                "reference.z: at the {} level the thrust is held at hover, so reference.z must not step, ramp or oscillate (its cost channel is the climb rate)",
                r.level
            );
        }
        Ok(())
    }
}
