//! `[crazyflie]`: the Crazyflie PID cascade's parameters (docs/design.md
//! §20), by the names the firmware gives them — `[crazyflie.pid_rate]
//! roll_kp = 250.0` is the parameter `pid_rate.roll_kp` — and what a
//! firmware build fixes at compile time (`[crazyflie.build]`).
//!
//! The catalogue below is the one list: every name, its type, its default
//! (crazyflie-firmware 2026.08, CF2 defconfig) and the firmware file that
//! sets it. The config holds only what a user changes; everything else is
//! the default. The kernel's layout (`kernel::cascades::crazyflie`), the
//! `crazyflie` search space, the cflib export and `--params FILE.yaml` all
//! read this catalogue.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How the firmware stores a parameter (its `PARAM_*` type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Float,
    U16,
    U32,
}

/// One firmware parameter (or build constant).
#[derive(Debug, Clone, Copy)]
pub struct Param {
    /// The param group (`pid_rate`), or `build` for a compile-time constant.
    pub group: &'static str,
    pub name: &'static str,
    pub ty: ParamType,
    pub default: f64,
    /// The firmware file that defines it (under src/).
    pub source: &'static str,
}

/// One of the cascade's twelve PID objects, in kernel order.
#[derive(Debug, Clone, Copy)]
pub struct Pid {
    /// quadtune's short name (`rate.roll`), for tables.
    pub key: &'static str,
    pub group: &'static str,
    /// kp, ki, kd, kff names in `group`.
    pub gains: [&'static str; 4],
    /// Their firmware defaults.
    pub defaults: [f64; 4],
    /// The `[crazyflie.build]` constant that is its integral limit.
    pub i_limit: &'static str,
    /// The `[crazyflie.build]` D-filter cutoff (Hz) of the loops whose D
    /// the firmware low-passes (position and velocity); `None`: unfiltered
    /// (attitude and rate: ATTITUDE_LPF_ENABLE, ATTITUDE_RATE_LPF_ENABLE
    /// are false).
    pub cutoff: Option<&'static str>,
}

const POS: &str = "modules/src/controller/position_controller_pid.c";
const ATT: &str = "modules/src/controller/attitude_pid_controller.c";
const DEFAULTS: &str = "platform/interface/platform_defaults_cf2.h";

/// The twelve PIDs: position x, y, z → velocity x, y, z → attitude roll,
/// pitch, yaw → rate roll, pitch, yaw (the kernel's order). Gains:
/// platform_defaults_cf2.h (PID_POS_*, PID_VEL_*, PID_ROLL_*, …).
pub const PIDS: [Pid; 12] = [
    pid(
        "pos.x",
        "posCtlPid",
        ["xKp", "xKi", "xKd", "xKff"],
        [2.0, 0.0, 0.0, 0.0],
        "pos_i_limit",
        Some("pos_xy_cutoff"),
    ),
    pid(
        "pos.y",
        "posCtlPid",
        ["yKp", "yKi", "yKd", "yKff"],
        [2.0, 0.0, 0.0, 0.0],
        "pos_i_limit",
        Some("pos_xy_cutoff"),
    ),
    pid(
        "pos.z",
        "posCtlPid",
        ["zKp", "zKi", "zKd", "zKff"],
        [2.0, 0.5, 0.0, 0.0],
        "pos_i_limit",
        Some("pos_z_cutoff"),
    ),
    pid(
        "vel.x",
        "velCtlPid",
        ["vxKp", "vxKi", "vxKd", "vxKFF"],
        [25.0, 1.0, 0.0, 0.0],
        "pos_i_limit",
        Some("vel_xy_cutoff"),
    ),
    pid(
        "vel.y",
        "velCtlPid",
        ["vyKp", "vyKi", "vyKd", "vyKFF"],
        [25.0, 1.0, 0.0, 0.0],
        "pos_i_limit",
        Some("vel_xy_cutoff"),
    ),
    pid(
        "vel.z",
        "velCtlPid",
        ["vzKp", "vzKi", "vzKd", "vzKFF"],
        [25.0, 15.0, 0.0, 0.0],
        "pos_i_limit",
        Some("vel_z_cutoff"),
    ),
    pid(
        "att.roll",
        "pid_attitude",
        ["roll_kp", "roll_ki", "roll_kd", "roll_kff"],
        [6.0, 3.0, 0.0, 0.0],
        "att_roll_i_limit",
        None,
    ),
    pid(
        "att.pitch",
        "pid_attitude",
        ["pitch_kp", "pitch_ki", "pitch_kd", "pitch_kff"],
        [6.0, 3.0, 0.0, 0.0],
        "att_pitch_i_limit",
        None,
    ),
    pid(
        "att.yaw",
        "pid_attitude",
        ["yaw_kp", "yaw_ki", "yaw_kd", "yaw_kff"],
        [6.0, 1.0, 0.35, 0.0],
        "att_yaw_i_limit",
        None,
    ),
    pid(
        "rate.roll",
        "pid_rate",
        ["roll_kp", "roll_ki", "roll_kd", "roll_kff"],
        [250.0, 500.0, 2.5, 0.0],
        "rate_roll_i_limit",
        None,
    ),
    pid(
        "rate.pitch",
        "pid_rate",
        ["pitch_kp", "pitch_ki", "pitch_kd", "pitch_kff"],
        [250.0, 500.0, 2.5, 0.0],
        "rate_pitch_i_limit",
        None,
    ),
    pid(
        "rate.yaw",
        "pid_rate",
        ["yaw_kp", "yaw_ki", "yaw_kd", "yaw_kff"],
        [120.0, 16.7, 0.0, 0.0],
        "rate_yaw_i_limit",
        None,
    ),
];

#[allow(clippy::too_many_arguments)]
const fn pid(
    key: &'static str,
    group: &'static str,
    gains: [&'static str; 4],
    defaults: [f64; 4],
    i_limit: &'static str,
    cutoff: Option<&'static str>,
) -> Pid {
    Pid {
        key,
        group,
        gains,
        defaults,
        i_limit,
        cutoff,
    }
}

/// Every parameter that is not a PID gain.
pub const OTHERS: [Param; 19] = [
    // The hover thrust the z velocity loop adds its output to, and its
    // floor, in the 16-bit thrust unit (PID_VEL_THRUST_BASE, _MIN).
    p("posCtlPid", "thrustBase", ParamType::U16, 36000.0, DEFAULTS),
    p("posCtlPid", "thrustMin", ParamType::U16, 20000.0, DEFAULTS),
    // Roll and pitch setpoint limits, degrees (PID_VEL_ROLL_MAX, _PITCH_MAX).
    p("posCtlPid", "rLimit", ParamType::Float, 20.0, DEFAULTS),
    p("posCtlPid", "pLimit", ParamType::Float, 20.0, DEFAULTS),
    // Velocity setpoint limits, m/s (PID_POS_VEL_*_MAX); the position PIDs'
    // output limit is 1.1 times them (z: at least 0.5 · 1.1).
    p("posCtlPid", "xVelMax", ParamType::Float, 1.0, DEFAULTS),
    p("posCtlPid", "yVelMax", ParamType::Float, 1.0, DEFAULTS),
    p("posCtlPid", "zVelMax", ParamType::Float, 1.0, DEFAULTS),
    // The least command a motor gets after the cap (DEFAULT_IDLE_THRUST).
    p(
        "powerDist",
        "idleThrust",
        ParamType::U32,
        0.0,
        "modules/src/power_distribution_quadrotor.c",
    ),
    // Integral limits (compile-time: PID_*_INTEGRATION_LIMIT, and pid.h's
    // DEFAULT_PID_INTEGRATION_LIMIT for the position and velocity PIDs).
    p(
        "build",
        "rate_roll_i_limit",
        ParamType::Float,
        33.3,
        DEFAULTS,
    ),
    p(
        "build",
        "rate_pitch_i_limit",
        ParamType::Float,
        33.3,
        DEFAULTS,
    ),
    p(
        "build",
        "rate_yaw_i_limit",
        ParamType::Float,
        166.7,
        DEFAULTS,
    ),
    p(
        "build",
        "att_roll_i_limit",
        ParamType::Float,
        20.0,
        DEFAULTS,
    ),
    p(
        "build",
        "att_pitch_i_limit",
        ParamType::Float,
        20.0,
        DEFAULTS,
    ),
    p(
        "build",
        "att_yaw_i_limit",
        ParamType::Float,
        360.0,
        DEFAULTS,
    ),
    p(
        "build",
        "pos_i_limit",
        ParamType::Float,
        5000.0,
        "utils/interface/pid.h",
    ),
    // D low-pass cutoffs, Hz, of the position and velocity PIDs
    // (PID_POS_XY_FILT_CUTOFF, …: platform_defaults.h; the filter is the
    // 2nd-order Butterworth lpf2p of utils/src/filter.c at POSITION_RATE).
    p(
        "build",
        "pos_xy_cutoff",
        ParamType::Float,
        20.0,
        "platform/interface/platform_defaults.h",
    ),
    p(
        "build",
        "pos_z_cutoff",
        ParamType::Float,
        20.0,
        "platform/interface/platform_defaults.h",
    ),
    p(
        "build",
        "vel_xy_cutoff",
        ParamType::Float,
        20.0,
        "platform/interface/platform_defaults.h",
    ),
    p(
        "build",
        "vel_z_cutoff",
        ParamType::Float,
        20.0,
        "platform/interface/platform_defaults.h",
    ),
];

const fn p(
    group: &'static str,
    name: &'static str,
    ty: ParamType,
    default: f64,
    source: &'static str,
) -> Param {
    Param {
        group,
        name,
        ty,
        default,
        source,
    }
}

/// Every parameter and build constant: the PIDs' gains (in [`PIDS`]
/// order, kp ki kd kff each), then [`OTHERS`]; built once.
pub fn catalogue() -> &'static [Param] {
    static ALL: std::sync::OnceLock<Vec<Param>> = std::sync::OnceLock::new();
    ALL.get_or_init(build_catalogue)
}

fn build_catalogue() -> Vec<Param> {
    let mut out = Vec::with_capacity(12 * 4 + OTHERS.len());
    for pid in &PIDS {
        let source = if pid.group.ends_with("CtlPid") {
            POS
        } else {
            ATT
        };
        for (name, default) in pid.gains.iter().zip(pid.defaults) {
            out.push(p(pid.group, name, ParamType::Float, default, source));
        }
    }
    out.extend(OTHERS);
    out
}

/// The parameter `group.name`, if the catalogue has it.
pub fn lookup(group: &str, name: &str) -> Option<Param> {
    catalogue()
        .iter()
        .find(|p| p.group == group && p.name == name)
        .copied()
}

/// The second-order Butterworth low-pass of the firmware's lpf2p
/// (utils/src/filter.c, `lpf2pSetCutoffFreq`) at `sample_hz` with its
/// cutoff at `cutoff_hz`: b0, b1 = 2·b0, a1, a2 (b2 = b0).
pub fn lpf2p(sample_hz: f64, cutoff_hz: f64) -> [f64; 4] {
    let ohm = (std::f64::consts::PI / (sample_hz / cutoff_hz)).tan();
    let q = 2.0 * (std::f64::consts::PI / 4.0).cos() * ohm;
    let c = 1.0 + q + ohm * ohm;
    [
        ohm * ohm / c,
        2.0 * ohm * ohm / c,
        2.0 * (ohm * ohm - 1.0) / c,
        (1.0 - q + ohm * ohm) / c,
    ]
}

/// `[crazyflie]`: the values a user changes, by group and name (empty by
/// default: the firmware's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CrazyflieConfig {
    pub groups: BTreeMap<String, BTreeMap<String, f64>>,
}

impl CrazyflieConfig {
    pub fn is_empty(&self) -> bool {
        self.groups.values().all(|g| g.is_empty())
    }

    /// The value of `group.name`: the user's, else the firmware default.
    /// Panics on a name not in the catalogue (a programming error: the
    /// kernel and the space only ask for catalogued names).
    pub fn get(&self, group: &str, name: &str) -> f64 {
        if let Some(v) = self.groups.get(group).and_then(|g| g.get(name)) {
            return *v;
        }
        lookup(group, name)
            .unwrap_or_else(|| panic!("{group}.{name} is not a catalogued Crazyflie parameter"))
            .default
    }

    /// Sets `group.name` (checked by the next [`validate`](Self::validate)).
    pub fn set(&mut self, group: &str, name: &str, value: f64) {
        self.groups
            .entry(group.to_string())
            .or_default()
            .insert(name.to_string(), value);
    }

    /// kp, ki, kd, kff of PID `i` ([`PIDS`] order).
    pub fn gains(&self, i: usize) -> [f64; 4] {
        let pid = &PIDS[i];
        pid.gains.map(|n| self.get(pid.group, n))
    }

    /// PID `i`'s output limit, 0 for none (position_controller_pid.c: the
    /// position PIDs' xVelMax·1.1, yVelMax·1.1, max(zVelMax, 0.5)·1.1; the
    /// velocity PIDs' pLimit·1.1, rLimit·1.1 and UINT16_MAX/2/thrustScale;
    /// pid.h's DEFAULT_PID_OUTPUT_LIMIT 0 for attitude and rate).
    pub fn output_limit(&self, i: usize) -> f64 {
        let limit = |name: &str| self.get("posCtlPid", name);
        match PIDS[i].key {
            "pos.x" => limit("xVelMax") * 1.1,
            "pos.y" => limit("yVelMax") * 1.1,
            "pos.z" => limit("zVelMax").max(0.5) * 1.1,
            "vel.x" => limit("pLimit") * 1.1,
            "vel.y" => limit("rLimit") * 1.1,
            "vel.z" => 65535.0 / 2.0 / 1000.0,
            _ => 0.0,
        }
    }

    /// Every name catalogued; gains finite; limits, velocities and cutoffs
    /// positive; the 16- and 32-bit ones whole numbers in their range.
    pub(super) fn validate(&self) -> Result<()> {
        for (group, values) in &self.groups {
            let known: Vec<&Param> = catalogue().iter().filter(|p| p.group == group).collect();
            if known.is_empty() {
                let mut groups: Vec<&str> = catalogue().iter().map(|p| p.group).collect();
                groups.dedup();
                bail!(
                    "crazyflie.{group}: not a parameter group of the Crazyflie PID cascade (expected one of: {})",
                    groups.join(", ")
                );
            }
            for (name, v) in values {
                let Some(param) = known.iter().find(|p| p.name == name) else {
                    let names: Vec<&str> = known.iter().map(|p| p.name).collect();
                    bail!(
                        "crazyflie.{group}.{name}: no such parameter (expected one of: {})",
                        names.join(", ")
                    );
                };
                check(param, *v)?;
            }
        }
        Ok(())
    }
}

/// One value against its parameter's type and meaning.
fn check(p: &Param, v: f64) -> Result<()> {
    let key = format!("crazyflie.{}.{}", p.group, p.name);
    let max = match p.ty {
        ParamType::Float => {
            if !v.is_finite() {
                bail!("{key} must be a finite number, got {v}");
            }
            let positive = p.group == "build"
                || matches!(
                    p.name,
                    "rLimit" | "pLimit" | "xVelMax" | "yVelMax" | "zVelMax"
                );
            if positive && v <= 0.0 {
                bail!("{key} must be positive, got {v}");
            }
            return Ok(());
        }
        ParamType::U16 => 65535.0,
        ParamType::U32 => 65535.0,
    };
    if !(v.fract() == 0.0 && (0.0..=max).contains(&v)) {
        bail!("{key} is a whole number of the 16-bit thrust unit, 0 to {max}: got {v}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_names_each_parameter_once() {
        let all = catalogue();
        for (i, a) in all.iter().enumerate() {
            assert!(
                all[..i]
                    .iter()
                    .all(|b| (b.group, b.name) != (a.group, a.name)),
                "{}.{} twice",
                a.group,
                a.name
            );
        }
        for pid in &PIDS {
            assert!(lookup("build", pid.i_limit).is_some(), "{}", pid.key);
            if let Some(c) = pid.cutoff {
                assert!(lookup("build", c).is_some(), "{}", pid.key);
            }
        }
    }

    #[test]
    fn bad_values_and_names_are_refused_in_one_line() {
        let mut c = CrazyflieConfig::default();
        c.set("pid_rate", "roll_kp", 300.0);
        c.validate().unwrap();
        assert_eq!(c.get("pid_rate", "roll_kp"), 300.0);
        assert_eq!(c.get("pid_rate", "pitch_kp"), 250.0);
        c.set("pid_rate", "rol_kp", 1.0);
        let e = c.validate().unwrap_err().to_string();
        assert!(
            e.contains("crazyflie.pid_rate.rol_kp: no such parameter"),
            "{e}"
        );
        let mut c = CrazyflieConfig::default();
        c.set("posCtlPid", "thrustBase", 36000.5);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("whole number"), "{e}");
        let mut c = CrazyflieConfig::default();
        c.set("nope", "x", 1.0);
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("not a parameter group"));
    }
}
