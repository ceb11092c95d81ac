//! `[airframe]`: a vehicle as a file (docs/design.md §19) — its mass and
//! inertia, four rotors anywhere in the rotor plane with their spin, the
//! motor command its firmware sends, the rotors' lag, and what the firmware
//! believes where that differs from the vehicle (`[airframe.nominal]`).
//! Shipped ones are `config/airframes/NAME.toml`, each number with its unit
//! and source; `--airframe NAME|FILE` lays one over the config.
//!
//! What the kernel and the f64 model read is its resolved form,
//! `config::vehicle::Vehicle`.

use super::allocation::{allocation, invert4};
use super::plant::PlantConfig;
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
/// sensor noise, the flight it starts from and its steps, its base tick
/// and loop rates, gains scaled to it, a firmware's parameters for it, and how uncertain its numbers are (`[ensemble]`'s
/// ranges, used when an ensemble is drawn).
pub const OVERLAY_SECTIONS: &[&str] = &[
    "airframe",
    "noise",
    "impulse",
    "reference",
    "controller",
    "pid",
    "ensemble",
    "crazyflie",
    "px4",
    "sim",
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

fn frd_to_flu(r: &RotorConfig, frame: Frame) -> [f64; 3] {
    let y = match frame {
        Frame::Flu => r.y,
        Frame::Frd => -r.y,
    };
    [r.x, y, r.spin.yaw_sign()]
}

pub(super) fn four(rotors: &[RotorConfig], frame: Frame, what: &str) -> Result<[[f64; 3]; 4]> {
    if rotors.len() != 4 {
        bail!("{what} must list 4 rotors, got {}", rotors.len());
    }
    Ok(std::array::from_fn(|i| frd_to_flu(&rotors[i], frame)))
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
