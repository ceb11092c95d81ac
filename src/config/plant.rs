//! `[plant]`, the nominal quadrotor the controller believes (paper Table 3),
//! and `[truth]`, the simulated one where it differs (docs/design.md §10).

use super::{non_negative, positive};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The true plant as factors on the nominal `[plant]` (1 = as nominal).
/// The controller's feed-forward m·g and mixing inverse keep the nominal
/// values; the simulated rigid body and rotors use these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthConfig {
    /// True mass / nominal mass, dimensionless (default 1).
    pub mass_scale: f64,
    /// True Jx, Jy, Jz / nominal, dimensionless (default 1, 1, 1).
    pub inertia_scale: [f64; 3],
    /// True thrust coefficient k / nominal (default 1).
    pub thrust_coeff_scale: f64,
    /// True drag-torque coefficient d / nominal (default 1).
    pub drag_coeff_scale: f64,
    /// True arm length l / nominal (default 1).
    pub arm_length_scale: f64,
    /// True motor time constants / nominal (default 1): the airframe's
    /// tau_up and tau_down (the paper's plant.motor_tau is drawn by
    /// ensemble.motor_tau instead).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub motor_tau_scale: f64,
}

fn one() -> f64 {
    1.0
}

fn is_one(v: &f64) -> bool {
    *v == 1.0
}

impl PlantConfig {
    /// The plant `truth` describes: the nominal one with its factors applied.
    pub fn true_plant(&self, truth: &TruthConfig) -> PlantConfig {
        PlantConfig {
            mass: self.mass * truth.mass_scale,
            jx: self.jx * truth.inertia_scale[0],
            jy: self.jy * truth.inertia_scale[1],
            jz: self.jz * truth.inertia_scale[2],
            thrust_coeff: self.thrust_coeff * truth.thrust_coeff_scale,
            drag_coeff: self.drag_coeff * truth.drag_coeff_scale,
            arm_length: self.arm_length * truth.arm_length_scale,
            ..self.clone()
        }
    }
}

/// Paper Table 3. SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Gravitational acceleration, m/s² (default 9.81).
    pub g: f64,
    /// Mass m, kg (default 0.65, Table 3).
    pub mass: f64,
    /// Arm length l, m (default 0.23, Table 3).
    pub arm_length: f64,
    /// Inertia about the body x axis, kg·m² (default 7.5e-3, Table 3).
    pub jx: f64,
    /// Inertia about y, kg·m² (default 7.5e-3, Table 3).
    pub jy: f64,
    /// Inertia about z, kg·m² (default 1.3e-2, Table 3).
    pub jz: f64,
    /// Thrust coefficient k, N·s² (rotor thrust k·ω²; default 3.13e-5, Table 3).
    pub thrust_coeff: f64,
    /// Drag-torque coefficient d, N·m·s² (rotor torque d·ω²; default 7.5e-7, Table 3).
    pub drag_coeff: f64,
    /// Rotor speed limit, rad/s (default 400: thrust/weight ≈ 3.1; ours, the
    /// paper gives none).
    pub omega_max: f64,
    /// Translational drag c_d, N·s/m: m·v̇ += c_d·(w − v) per earth axis
    /// (docs/design.md §10; default 0, the paper's drag-free plant).
    pub drag_coeff_translational: f64,
    /// Motor time constant τ_m, s: ω̇ᵢ = (ω_cmd,i − ωᵢ)/τ_m (docs/design.md §10;
    /// default 0, rotors at their command at once).
    pub motor_tau: f64,
}

impl PlantConfig {
    /// The fields that describe the paper's vehicle (what an `[airframe]`
    /// replaces), with their values.
    pub fn vehicle_fields(&self) -> [(&'static str, f64); 9] {
        [
            ("mass", self.mass),
            ("arm_length", self.arm_length),
            ("jx", self.jx),
            ("jy", self.jy),
            ("jz", self.jz),
            ("thrust_coeff", self.thrust_coeff),
            ("drag_coeff", self.drag_coeff),
            ("omega_max", self.omega_max),
            ("motor_tau", self.motor_tau),
        ]
    }

    /// Every plant value positive (the realism terms may be 0); a motor lag
    /// RK4 can resolve at step `dt`.
    pub(super) fn validate(&self, dt: f64) -> Result<()> {
        let p = self;
        for (name, v) in [
            ("plant.g", p.g),
            ("plant.mass", p.mass),
            ("plant.arm_length", p.arm_length),
            ("plant.jx", p.jx),
            ("plant.jy", p.jy),
            ("plant.jz", p.jz),
            ("plant.thrust_coeff", p.thrust_coeff),
            ("plant.drag_coeff", p.drag_coeff),
            ("plant.omega_max", p.omega_max),
        ] {
            positive(name, v)?;
        }
        non_negative("plant.motor_tau", p.motor_tau)?;
        if p.motor_tau > 0.0 && p.motor_tau < dt {
            bail!(
                "plant.motor_tau ({}) must be 0 or at least one step of sim.dt ({dt}) for RK4 to resolve it",
                p.motor_tau
            );
        }
        non_negative("plant.drag_coeff_translational", p.drag_coeff_translational)
    }
}

impl TruthConfig {
    /// Every factor positive.
    pub(super) fn validate(&self) -> Result<()> {
        let t = self;
        for (name, v) in [
            ("truth.mass_scale", t.mass_scale),
            ("truth.inertia_scale[0]", t.inertia_scale[0]),
            ("truth.inertia_scale[1]", t.inertia_scale[1]),
            ("truth.inertia_scale[2]", t.inertia_scale[2]),
            ("truth.thrust_coeff_scale", t.thrust_coeff_scale),
            ("truth.drag_coeff_scale", t.drag_coeff_scale),
            ("truth.arm_length_scale", t.arm_length_scale),
            ("truth.motor_tau_scale", t.motor_tau_scale),
        ] {
            positive(name, v)?;
        }
        Ok(())
    }
}
