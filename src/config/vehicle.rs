//! The resolved vehicle (docs/design.md §19): what the kernel's
//! `FlightParams` and the f64 model are built from — f64, body frame FLU
//! (x forward, y left, z up, the paper's), SI; the true vehicle with
//! `[truth]`'s factors applied and the nominal one as the firmware has it.

use super::airframe::{
    four, AirframeConfig, Frame, MotorCommand, MotorConfig, NominalConfig, RotorConfig, Spin,
};
use super::allocation::{allocation, invert4};
use super::plant::{PlantConfig, TruthConfig};

/// How a [`Vehicle`]'s motors turn a thrust demand into a command and a
/// command into a rotor's output. Codes as in `kernel::airframe`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum MotorModel {
    OmegaSquared = 0,
    ThrustLinear = 1,
    Normalised = 2,
}

/// The resolved vehicle (f64, FLU, SI): the truth with `[truth]` applied
/// and the firmware's nominal view.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub name: String,
    /// True mass, kg, and inertia, kg·m².
    pub mass: f64,
    pub inertia: [f64; 3],
    /// True rotors: x, y (m, FLU) and yaw sign; κ (m).
    pub rotors: [[f64; 3]; 4],
    pub yaw_moment: f64,
    /// The firmware's: mass (kg), rotors, κ.
    pub nominal_mass: f64,
    pub nominal_rotors: [[f64; 3]; 4],
    pub nominal_yaw_moment: f64,
    pub model: MotorModel,
    /// Command per newton of demanded rotor thrust (the firmware's).
    pub command_per_newton: f64,
    /// The top command: ω_max² (rad²/s²), command_max, or 1.
    pub command_max: f64,
    /// Thrust-curve factor f (normalised; 0 otherwise).
    pub thrust_curve: f64,
    /// ESC range: rotor speed at u = 0 and its span to u = 1, rad/s.
    pub rotor_min: f64,
    pub rotor_span: f64,
    /// True thrust per rotor output: k (N·s², thrust k·ω²) or N per command
    /// (thrust_linear, thrust gain·cmd).
    pub thrust_gain: f64,
    /// True lag up and down, s.
    pub tau_up: f64,
    pub tau_down: f64,
}

impl Vehicle {
    /// The vehicle `a` describes with `truth`'s factors on its true numbers.
    pub fn of(a: &AirframeConfig, truth: &TruthConfig) -> Vehicle {
        let m = &a.motor;
        let truth_rotors = four(&a.rotors, a.frame, "").expect("validated");
        let nominal_rotors = match &a.nominal.rotors {
            Some(r) => four(r, a.frame, "").expect("validated"),
            None => truth_rotors,
        };
        let arm = truth.arm_length_scale;
        let rotors = truth_rotors.map(|r| [r[0] * arm, r[1] * arm, r[2]]);
        let k = m.thrust_coeff.unwrap_or(0.0);
        let (model, command_per_newton, command_max, thrust_gain, rotor_min, rotor_span) =
            match m.command {
                MotorCommand::OmegaSquared => {
                    let w = m.omega_max.unwrap_or(0.0);
                    let k_nom = a.nominal.thrust_coeff.unwrap_or(k);
                    (MotorModel::OmegaSquared, 1.0 / k_nom, w * w, k, 0.0, 0.0)
                }
                MotorCommand::ThrustLinear => {
                    let top = m.command_max.unwrap_or(0.0);
                    let t_max = m.thrust_max.unwrap_or(0.0);
                    let t_nom = a.nominal.thrust_max.unwrap_or(t_max);
                    (
                        MotorModel::ThrustLinear,
                        top / t_nom,
                        top,
                        t_max / top,
                        0.0,
                        0.0,
                    )
                }
                MotorCommand::Normalised => {
                    let (lo, hi) = (m.rotor_min.unwrap_or(0.0), m.rotor_max.unwrap_or(0.0));
                    let t_nom = a.nominal.thrust_max.unwrap_or(k * hi * hi);
                    (MotorModel::Normalised, 1.0 / t_nom, 1.0, k, lo, hi - lo)
                }
            };
        Vehicle {
            name: a.name.clone(),
            mass: a.mass * truth.mass_scale,
            inertia: std::array::from_fn(|i| a.inertia[i] * truth.inertia_scale[i]),
            rotors,
            yaw_moment: a.yaw_moment * truth.drag_coeff_scale,
            nominal_mass: a.nominal.mass.unwrap_or(a.mass),
            nominal_rotors,
            nominal_yaw_moment: a.nominal.yaw_moment.unwrap_or(a.yaw_moment),
            model,
            command_per_newton,
            command_max,
            thrust_curve: m.thrust_curve.unwrap_or(0.0),
            rotor_min,
            rotor_span,
            thrust_gain: thrust_gain * truth.thrust_coeff_scale,
            tau_up: m.tau_up * truth.motor_tau_scale,
            tau_down: m.tau_down * truth.motor_tau_scale,
        }
    }

    /// The paper's plant as a vehicle (+ frame, ω²), for the airframe path
    /// with the paper's numbers (loops at their own rates without an airframe).
    pub fn from_plant(nominal: &PlantConfig, truth: &TruthConfig) -> Vehicle {
        let l = nominal.arm_length;
        let rotor = |x: f64, y: f64, spin: Spin| RotorConfig { x, y, spin };
        let a = AirframeConfig {
            name: "paper".into(),
            mass: nominal.mass,
            inertia: [nominal.jx, nominal.jy, nominal.jz],
            frame: Frame::Flu,
            rotors: vec![
                rotor(l, 0.0, Spin::Ccw),
                rotor(0.0, -l, Spin::Cw),
                rotor(-l, 0.0, Spin::Ccw),
                rotor(0.0, l, Spin::Cw),
            ],
            yaw_moment: nominal.drag_coeff / nominal.thrust_coeff,
            motor: MotorConfig {
                command: MotorCommand::OmegaSquared,
                thrust_coeff: Some(nominal.thrust_coeff),
                omega_max: Some(nominal.omega_max),
                thrust_max: None,
                command_max: None,
                rotor_min: None,
                rotor_max: None,
                thrust_curve: None,
                tau_up: nominal.motor_tau,
                tau_down: nominal.motor_tau,
            },
            nominal: NominalConfig::default(),
        };
        Vehicle::of(&a, truth)
    }

    /// The true allocation B (thrust and torques from rotor thrusts).
    pub fn effect(&self) -> [[f64; 4]; 4] {
        allocation(&self.rotors, self.yaw_moment)
    }

    /// The firmware's allocation inverse: row i gives rotor i's thrust
    /// demand from (T, τφ, τθ, τψ).
    pub fn mix(&self) -> [[f64; 4]; 4] {
        invert4(&allocation(&self.nominal_rotors, self.nominal_yaw_moment))
            .expect("validated layout")
    }

    /// Thrust of one rotor at output r (ω, or the linear command).
    pub fn thrust(&self, r: f64) -> f64 {
        match self.model {
            MotorModel::ThrustLinear => self.thrust_gain * r,
            _ => self.thrust_gain * r * r,
        }
    }

    /// The rotor outputs at which the true vehicle hovers (thrust m·g, no
    /// torque), for gravity `g`.
    pub fn hover_rotors(&self, g: f64) -> [f64; 4] {
        let inv = invert4(&self.effect()).expect("validated layout");
        let f: [f64; 4] = std::array::from_fn(|i| inv[i][0] * self.mass * g);
        f.map(|fi| match self.model {
            MotorModel::ThrustLinear => fi / self.thrust_gain,
            _ => (fi / self.thrust_gain).sqrt(),
        })
    }

    /// 1 − e^(−dt/τ): the share of the way to its target a rotor moves in
    /// one step of `dt` (1 for τ = 0).
    pub fn lag_share(tau: f64, dt: f64) -> f64 {
        if tau > 0.0 {
            1.0 - (-dt / tau).exp()
        } else {
            1.0
        }
    }
}
