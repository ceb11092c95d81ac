//! `[airframe]`: a vehicle as a file (docs/design.md §19) — its mass and
//! inertia, four rotors anywhere in the rotor plane with their spin, the
//! motor command its firmware sends, the rotors' lag, and what the firmware
//! believes where that differs from the vehicle (`[airframe.nominal]`).
//! Shipped ones are `config/airframes/NAME.toml`, each number with its unit
//! and source; `--airframe NAME|FILE` lays one over the config.
//!
//! [`Vehicle`] is the resolved form the kernel and the f64 model read: body
//! frame FLU (x forward, y left, z up, the paper's), the true vehicle with
//! `[truth]`'s factors applied, the nominal one as the firmware has it.

use super::plant::{PlantConfig, TruthConfig};
use super::{non_negative, positive};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The airframes shipped in the binary: (name, TOML text).
pub const SHIPPED: &[(&str, &str)] = &[
    ("paper", include_str!("../../config/airframes/paper.toml")),
    (
        "crazyflie21",
        include_str!("../../config/airframes/crazyflie21.toml"),
    ),
    ("x500", include_str!("../../config/airframes/x500.toml")),
    ("iris", include_str!("../../config/airframes/iris.toml")),
];

/// Sections an airframe file may hold besides `[airframe]`: the vehicle's
/// sensor noise, the flight it starts from and its steps, its loop rates,
/// gains scaled to it, and how uncertain its numbers are (`[ensemble]`'s
/// ranges, used when an ensemble is drawn).
pub const OVERLAY_SECTIONS: &[&str] = &[
    "airframe",
    "noise",
    "reference",
    "controller",
    "pid",
    "ensemble",
];

/// The TOML of `--airframe NAME|FILE`: a shipped name, else a path.
/// Returns (origin for messages, text).
pub fn overlay_text(name_or_path: &str) -> Result<(String, String)> {
    if let Some((name, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
        return Ok((format!("airframe {name}"), text.to_string()));
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
        bail!(
            "unknown airframe '{name_or_path}' (expected a file or one of: {})",
            names.join(", ")
        );
    }
    let text = crate::fsutil::read_text(path, crate::limits::MAX_CONFIG_BYTES, "airframe file")?;
    Ok((path.display().to_string(), text))
}

/// The body frame rotor positions are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// x forward, y left, z up: quadtune's, the paper's and the Crazyflie's.
    #[default]
    Flu,
    /// x forward, y right, z down: PX4's (`CA_ROTORn_PX/PY`).
    Frd,
}

/// Which way a rotor turns, seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spin {
    /// Clockwise from above: its drag turns the body counter-clockwise
    /// (a positive yaw torque, z up).
    Cw,
    /// Counter-clockwise from above: a negative yaw torque.
    Ccw,
}

impl Spin {
    /// The sign of the yaw torque its drag puts on the body (z up).
    pub fn yaw_sign(self) -> f64 {
        match self {
            Spin::Cw => 1.0,
            Spin::Ccw => -1.0,
        }
    }
}

/// One rotor: where it sits in the rotor plane and how it turns. Its thrust
/// is along body +z (a flat quadrotor: tilted rotors are not modelled).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorConfig {
    /// Position along body x (forward), m.
    pub x: f64,
    /// Position along body y, m (left in `flu`, right in `frd`).
    pub y: f64,
    /// "cw" or "ccw", seen from above.
    pub spin: Spin,
}

/// The command a firmware sends its motors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotorCommand {
    /// ω² per rotor, clamped to [0, ω_max²]; thrust k·ω² (the paper's).
    OmegaSquared,
    /// A linear thrust command 0 … command_max (the Crazyflie's 16-bit
    /// motor ratio with battery compensation): thrust = cmd/command_max ·
    /// thrust_max. Commands are whole numbers; when one exceeds the top,
    /// every rotor is lowered by the excess (the firmware's cap).
    ThrustLinear,
    /// A normalised output u ∈ [0, 1] through the thrust curve
    /// (1 − f)·u + f·u² (PX4's `THR_MDL_FAC` f) and an ESC range: the rotor
    /// turns at rotor_min + (rotor_max − rotor_min)·u, thrust k·ω².
    Normalised,
}

/// `[airframe.motor]`: the true motors. Which fields a command needs:
/// `omega_squared` thrust_coeff, omega_max; `thrust_linear` thrust_max,
/// command_max; `normalised` thrust_coeff, rotor_min, rotor_max,
/// thrust_curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConfig {
    /// The command type.
    pub command: MotorCommand,
    /// k, N·s²: a rotor's thrust k·ω² (ω in rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_coeff: Option<f64>,
    /// ω_max, rad/s (omega_squared).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_max: Option<f64>,
    /// Thrust at the full command, N per rotor (thrust_linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_max: Option<f64>,
    /// The full command (thrust_linear; 65535 for a 16-bit one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_max: Option<f64>,
    /// Rotor speed at u = 0 and u = 1, rad/s (normalised: the ESC range).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_max: Option<f64>,
    /// The firmware's thrust-curve factor f ∈ [0, 1] (normalised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_curve: Option<f64>,
    /// First-order lag of the rotor (ω, or thrust for thrust_linear)
    /// speeding up and slowing down, s (0 = at its command at once).
    pub tau_up: f64,
    pub tau_down: f64,
}

/// `[airframe.nominal]`: what the firmware believes, where it differs from
/// the vehicle (each absent field: the vehicle's own number).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalConfig {
    /// Mass its hover feed-forward uses, kg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Rotor positions and spins its allocation uses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotors: Option<Vec<RotorConfig>>,
    /// κ its allocation uses, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_moment: Option<f64>,
    /// k its allocation uses, N·s² (omega_squared).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_coeff: Option<f64>,
    /// Thrust it takes for the full command, N per rotor (thrust_linear,
    /// normalised: PX4's `CA_ROTORn_CT`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_max: Option<f64>,
}

/// `[airframe]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirframeConfig {
    /// What it is, for messages and reports.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia Jx, Jy, Jz, kg·m² (products of inertia
    /// are not modelled).
    pub inertia: [f64; 3],
    /// The frame `rotors` are written in: "flu" (default) or "frd".
    #[serde(default)]
    pub frame: Frame,
    /// The four rotors in the firmware's motor order.
    pub rotors: Vec<RotorConfig>,
    /// κ, m: a rotor's drag torque is κ·thrust (the Crazyflie's
    /// THRUST2TORQUE; Gazebo's momentConstant).
    pub yaw_moment: f64,
    pub motor: MotorConfig,
    #[serde(default)]
    pub nominal: NominalConfig,
}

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

fn frd_to_flu(r: &RotorConfig, frame: Frame) -> [f64; 3] {
    let y = match frame {
        Frame::Flu => r.y,
        Frame::Frd => -r.y,
    };
    [r.x, y, r.spin.yaw_sign()]
}

fn four(rotors: &[RotorConfig], frame: Frame, what: &str) -> Result<[[f64; 3]; 4]> {
    if rotors.len() != 4 {
        bail!("{what} must list 4 rotors, got {}", rotors.len());
    }
    Ok(std::array::from_fn(|i| frd_to_flu(&rotors[i], frame)))
}

/// B: (T, τφ, τθ, τψ) = B·f for rotor thrusts f (thrust along +z at (x, y):
/// τ = r × f·ẑ = (y·f, −x·f), and the drag torque ±κ·f).
pub fn allocation(rotors: &[[f64; 3]; 4], kappa: f64) -> [[f64; 4]; 4] {
    [
        [1.0; 4],
        rotors.map(|r| r[1]),
        rotors.map(|r| -r[0]),
        rotors.map(|r| r[2] * kappa),
    ]
}

/// The inverse of a 4×4 matrix by Gauss–Jordan with partial pivoting;
/// `None` when it is singular (to 1e-12 of its largest pivot).
pub fn invert4(m: &[[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
    let mut a = *m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale = m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    for col in 0..4 {
        let p = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        let d = a[col][col];
        for j in 0..4 {
            a[col][j] /= d;
            inv[col][j] /= d;
        }
        for i in 0..4 {
            if i != col {
                let f = a[i][col];
                for j in 0..4 {
                    a[i][j] -= f * a[col][j];
                    inv[i][j] -= f * inv[col][j];
                }
            }
        }
    }
    Some(inv)
}

fn need(v: Option<f64>, field: &str, command: &str) -> Result<f64> {
    v.ok_or_else(|| anyhow!("airframe.motor.{field} is needed for command = \"{command}\""))
}

impl AirframeConfig {
    /// Every number in range; the motor's fields those of its command; the
    /// rotors a layout that can make every torque.
    pub(super) fn validate(&self) -> Result<()> {
        positive("airframe.mass", self.mass)?;
        for (i, j) in self.inertia.iter().enumerate() {
            positive(&format!("airframe.inertia[{i}]"), *j)?;
        }
        positive("airframe.yaw_moment", self.yaw_moment)?;
        let m = &self.motor;
        non_negative("airframe.motor.tau_up", m.tau_up)?;
        non_negative("airframe.motor.tau_down", m.tau_down)?;
        let allowed: &[&str] = match m.command {
            MotorCommand::OmegaSquared => &["thrust_coeff", "omega_max"],
            MotorCommand::ThrustLinear => &["thrust_max", "command_max"],
            MotorCommand::Normalised => &["thrust_coeff", "rotor_min", "rotor_max", "thrust_curve"],
        };
        let key = command_key(m.command);
        for (field, v) in [
            ("thrust_coeff", m.thrust_coeff),
            ("omega_max", m.omega_max),
            ("thrust_max", m.thrust_max),
            ("command_max", m.command_max),
            ("rotor_min", m.rotor_min),
            ("rotor_max", m.rotor_max),
            ("thrust_curve", m.thrust_curve),
        ] {
            match (allowed.contains(&field), v) {
                (true, None) => need(None, field, key).map(|_| ())?,
                (false, Some(_)) => bail!(
                    "airframe.motor.{field} has no meaning for command = \"{key}\" (it takes: {})",
                    allowed.join(", ")
                ),
                (true, Some(v)) if field == "thrust_curve" || field == "rotor_min" => {
                    non_negative(&format!("airframe.motor.{field}"), v)?
                }
                (true, Some(v)) => positive(&format!("airframe.motor.{field}"), v)?,
                (false, None) => {}
            }
        }
        if let (Some(f), MotorCommand::Normalised) = (m.thrust_curve, m.command) {
            if f > 1.0 {
                bail!("airframe.motor.thrust_curve must be in [0, 1], got {f}");
            }
            let (lo, hi) = (m.rotor_min.unwrap_or(0.0), m.rotor_max.unwrap_or(0.0));
            if hi <= lo {
                bail!("airframe.motor.rotor_max ({hi}) must exceed rotor_min ({lo})");
            }
        }
        let n = &self.nominal;
        if let Some(v) = n.mass {
            positive("airframe.nominal.mass", v)?;
        }
        if let Some(v) = n.yaw_moment {
            positive("airframe.nominal.yaw_moment", v)?;
        }
        if let Some(v) = n.thrust_coeff {
            if m.command != MotorCommand::OmegaSquared {
                bail!("airframe.nominal.thrust_coeff is for command = \"omega_squared\"; this airframe's is \"{key}\"");
            }
            positive("airframe.nominal.thrust_coeff", v)?;
        }
        if let Some(v) = n.thrust_max {
            if m.command == MotorCommand::OmegaSquared {
                bail!("airframe.nominal.thrust_max is not for command = \"omega_squared\" (use nominal.thrust_coeff)");
            }
            positive("airframe.nominal.thrust_max", v)?;
        }
        let truth = four(&self.rotors, self.frame, "airframe.rotors")?;
        layout_ok(&truth, self.yaw_moment, "airframe.rotors")?;
        if let Some(r) = &n.rotors {
            let nominal = four(r, self.frame, "airframe.nominal.rotors")?;
            layout_ok(
                &nominal,
                n.yaw_moment.unwrap_or(self.yaw_moment),
                "airframe.nominal.rotors",
            )?;
        }
        Ok(())
    }

    /// The vehicle with `truth`'s factors on its true numbers.
    pub fn vehicle(&self, truth: &TruthConfig) -> Vehicle {
        let m = &self.motor;
        let truth_rotors = four(&self.rotors, self.frame, "").expect("validated");
        let nominal_rotors = match &self.nominal.rotors {
            Some(r) => four(r, self.frame, "").expect("validated"),
            None => truth_rotors,
        };
        let arm = truth.arm_length_scale;
        let rotors = truth_rotors.map(|r| [r[0] * arm, r[1] * arm, r[2]]);
        let k = m.thrust_coeff.unwrap_or(0.0);
        let (model, command_per_newton, command_max, thrust_gain, rotor_min, rotor_span) =
            match m.command {
                MotorCommand::OmegaSquared => {
                    let w = m.omega_max.unwrap_or(0.0);
                    let k_nom = self.nominal.thrust_coeff.unwrap_or(k);
                    (MotorModel::OmegaSquared, 1.0 / k_nom, w * w, k, 0.0, 0.0)
                }
                MotorCommand::ThrustLinear => {
                    let top = m.command_max.unwrap_or(0.0);
                    let t_max = m.thrust_max.unwrap_or(0.0);
                    let t_nom = self.nominal.thrust_max.unwrap_or(t_max);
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
                    let t_nom = self.nominal.thrust_max.unwrap_or(k * hi * hi);
                    (MotorModel::Normalised, 1.0 / t_nom, 1.0, k, lo, hi - lo)
                }
            };
        Vehicle {
            name: self.name.clone(),
            mass: self.mass * truth.mass_scale,
            inertia: std::array::from_fn(|i| self.inertia[i] * truth.inertia_scale[i]),
            rotors,
            yaw_moment: self.yaw_moment * truth.drag_coeff_scale,
            nominal_mass: self.nominal.mass.unwrap_or(self.mass),
            nominal_rotors,
            nominal_yaw_moment: self.nominal.yaw_moment.unwrap_or(self.yaw_moment),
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

    /// The paper's `[plant]` when this airframe is exactly one (a + frame
    /// in the paper's rotor order and spins, ω² commands, one time
    /// constant, no nominal differences): the legacy kernel path then
    /// flies it, bit for bit as without an airframe.
    pub fn paper_form(&self, base: &PlantConfig) -> Option<PlantConfig> {
        let m = &self.motor;
        if m.command != MotorCommand::OmegaSquared
            || m.tau_up != m.tau_down
            || self.nominal != NominalConfig::default()
        {
            return None;
        }
        let r = four(&self.rotors, self.frame, "").ok()?;
        let l = r[0][0];
        let plus = [
            [l, 0.0, -1.0],
            [0.0, -l, 1.0],
            [-l, 0.0, -1.0],
            [0.0, l, 1.0],
        ];
        if l <= 0.0 || r != plus {
            return None;
        }
        let k = m.thrust_coeff?;
        Some(PlantConfig {
            mass: self.mass,
            arm_length: l,
            jx: self.inertia[0],
            jy: self.inertia[1],
            jz: self.inertia[2],
            thrust_coeff: k,
            drag_coeff: self.yaw_moment * k,
            omega_max: m.omega_max?,
            motor_tau: m.tau_up,
            ..base.clone()
        })
    }
}

fn command_key(c: MotorCommand) -> &'static str {
    match c {
        MotorCommand::OmegaSquared => "omega_squared",
        MotorCommand::ThrustLinear => "thrust_linear",
        MotorCommand::Normalised => "normalised",
    }
}

/// A layout must make thrust and all three torques independently: its
/// allocation must be invertible (four rotors on a line, or all at the
/// centre, enclose no area and cannot).
fn layout_ok(rotors: &[[f64; 3]; 4], kappa: f64, what: &str) -> Result<()> {
    let area = {
        // Shoelace area of the polygon in the listed order, and of the hull
        // any order makes: the largest over the three orderings.
        let orders = [[0, 1, 2, 3], [0, 2, 1, 3], [0, 1, 3, 2]];
        orders
            .iter()
            .map(|o| {
                let mut s = 0.0;
                for i in 0..4 {
                    let (a, b) = (rotors[o[i]], rotors[o[(i + 1) % 4]]);
                    s += a[0] * b[1] - b[0] * a[1];
                }
                (0.5 * s).abs()
            })
            .fold(0.0f64, f64::max)
    };
    let reach = rotors
        .iter()
        .map(|r| r[0].hypot(r[1]))
        .fold(0.0f64, f64::max);
    if area <= 1e-9 * reach.max(1e-30) * reach.max(1e-30) || reach == 0.0 {
        bail!("{what} enclose no area: a rotor layout must span the rotor plane to make roll and pitch torques");
    }
    if invert4(&allocation(rotors, kappa)).is_none() {
        bail!("{what} cannot make thrust, roll, pitch and yaw independently (the spins must balance: two cw, two ccw, in opposite corners)");
    }
    Ok(())
}

impl Vehicle {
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
        a.vehicle(truth)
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

/// Reads `text` as an airframe overlay: only [`OVERLAY_SECTIONS`].
pub fn check_overlay(value: &toml::Value, origin: &str) -> Result<()> {
    let table = value
        .as_table()
        .ok_or_else(|| anyhow!("airframe {origin}: expected a table of sections"))?;
    if !table.contains_key("airframe") {
        bail!("airframe {origin}: no [airframe] table");
    }
    for k in table.keys() {
        if !OVERLAY_SECTIONS.contains(&k.as_str()) {
            bail!(
                "airframe {origin}: [{k}] is not an airframe's (it may hold: {})",
                OVERLAY_SECTIONS.join(", ")
            );
        }
    }
    Ok(())
}

/// The `[airframe]` table of a config value, parsed on its own (its shape
/// differs by motor command, so it is not merged over a default).
pub fn parse(value: toml::Value) -> Result<AirframeConfig> {
    value
        .try_into()
        .map_err(|e: toml::de::Error| anyhow!("{}", super::merge::one_line(e.message())))
        .context("airframe")
        .map_err(|e| anyhow!("{e:#}"))
}
