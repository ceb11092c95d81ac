//! A PX4 ULog as a [`FlightLog`] (docs/identify.md, "PX4 logs"): which
//! topics are read, in both the old and the new layouts, and how PX4's
//! frames (body FRD, earth NED) and motor outputs become quadtune's.
//!
//! - Motor commands: `actuator_motors.control[0..3]` (PX4 ≥ 1.14: each
//!   motor's relative thrust before `THR_MDL_FAC`; the output the ESC gets
//!   is the thrust curve's inverse, src/lib/mixer_module/functions/
//!   FunctionMotors.hpp, applied here with the log's own THR_MDL_FAC), else
//!   `actuator_outputs.output[0..3]` (the PWM or normalised output, mapped
//!   to u ∈ [0, 1] with the log's `PWM_MAIN_MINn/MAXn`, or the old
//!   `PWM_MIN/PWM_MAX`). `actuator_controls_0` is a torque and thrust
//!   demand, not a motor command: it is not read.
//! - Rates: `vehicle_angular_velocity.xyz`, else `sensor_combined.gyro_rad`.
//! - `vehicle_attitude.q` and `vehicle_local_position` (x, y, z, vx, vy, vz).
//!
//! Frames: body FRD → FLU is (p, −q, −r); earth NED → quadtune's (x north,
//! y west, z up) is (x, −y, −z); a quaternion (w, x, y, z) → (w, x, −y, −z).

use super::ulog::{Topic, Ulog};
use super::{FlightLog, Stream};
use crate::config::airframe::MotorCommand;
use crate::config::AirframeConfig;
use anyhow::{bail, Result};
use std::path::Path;

/// The largest log read, bytes.
pub const MAX_LOG_BYTES: u64 = 1 << 31;

fn seconds(t: &[u64]) -> Vec<f64> {
    t.iter().map(|u| *u as f64 * 1e-6).collect()
}

/// The four motor columns of `tp`, each value mapped by `f(motor, value)`.
fn motor_stream(source: &str, tp: &Topic, f: impl Fn(usize, f64) -> f64) -> Stream<4> {
    Stream {
        source: source.into(),
        t: seconds(&tp.timestamp),
        v: tp
            .values
            .iter()
            .map(|v| std::array::from_fn(|i| f(i, v[i])))
            .collect(),
    }
}

/// The relative thrust t → the motor output u with (1 − f)·u + f·u² = t
/// (PX4's FunctionMotors; u = t for f = 0).
pub fn thrust_curve_inverse(t: f64, f: f64) -> f64 {
    if f <= 0.0 || t <= 0.0 {
        return t.max(0.0);
    }
    let b = 1.0 - f;
    -b / (2.0 * f) + (b * b / (4.0 * f * f) + t / f).sqrt()
}

pub fn read(path: &Path, airframe: &AirframeConfig) -> Result<FlightLog> {
    if airframe.motor.command != MotorCommand::Normalised {
        bail!(
            "a ULog's motor commands are PX4's normalised outputs: the base airframe ({}) must have command = \"normalised\"",
            airframe.name
        );
    }
    let log = Ulog::read(path, MAX_LOG_BYTES)?;
    from_ulog(&log, &path.display().to_string())
}

/// The streams of a parsed ULog.
pub fn from_ulog(log: &Ulog, origin: &str) -> Result<FlightLog> {
    let mut out = FlightLog {
        origin: origin.to_string(),
        ..FlightLog::default()
    };
    let motors = if log.has("actuator_motors", 0) {
        let fac = log.params.get("THR_MDL_FAC").copied().unwrap_or(0.0);
        let tp = log.topic(
            "actuator_motors",
            0,
            &["control[0]", "control[1]", "control[2]", "control[3]"],
        )?;
        out.notes.push(format!(
            "motor commands: actuator_motors through THR_MDL_FAC = {fac}"
        ));
        motor_stream("actuator_motors", &tp, |_, u| {
            if u.is_nan() {
                f64::NAN
            } else {
                thrust_curve_inverse(u, fac)
            }
        })
    } else if log.has("actuator_outputs", 0) {
        let tp = log.topic(
            "actuator_outputs",
            0,
            &["output[0]", "output[1]", "output[2]", "output[3]"],
        )?;
        let range = |i: usize| -> Result<(f64, f64)> {
            let p = &log.params;
            let lo = p
                .get(&format!("PWM_MAIN_MIN{}", i + 1))
                .or(p.get("PWM_MIN"))
                .copied();
            let hi = p
                .get(&format!("PWM_MAIN_MAX{}", i + 1))
                .or(p.get("PWM_MAX"))
                .copied();
            match (lo, hi) {
                (Some(lo), Some(hi)) if hi > lo => Ok((lo, hi)),
                _ => bail!(
                    "actuator_outputs needs the log's PWM_MAIN_MIN{0} and PWM_MAIN_MAX{0} (or PWM_MIN and PWM_MAX) to map it to a motor command",
                    i + 1
                ),
            }
        };
        let ranges = [range(0)?, range(1)?, range(2)?, range(3)?];
        out.notes
            .push("motor commands: actuator_outputs through PWM_MAIN_MIN/MAX".into());
        motor_stream("actuator_outputs", &tp, |i, pwm| {
            ((pwm - ranges[i].0) / (ranges[i].1 - ranges[i].0)).clamp(0.0, 1.0)
        })
    } else {
        bail!(
            "the log has no motor commands: neither actuator_motors nor actuator_outputs is logged"
        );
    };
    out.motors = motors;
    let (name, field) = if log.has("vehicle_angular_velocity", 0) {
        ("vehicle_angular_velocity", "xyz")
    } else if log.has("sensor_combined", 0) {
        ("sensor_combined", "gyro_rad")
    } else {
        bail!("the log has no body rates: neither vehicle_angular_velocity nor sensor_combined is logged");
    };
    let f: Vec<String> = (0..3).map(|i| format!("{field}[{i}]")).collect();
    let fr: Vec<&str> = f.iter().map(String::as_str).collect();
    let tp = log.topic(name, 0, &fr)?;
    out.gyro = Stream {
        source: name.into(),
        t: seconds(&tp.timestamp),
        v: tp.values.iter().map(|v| [v[0], -v[1], -v[2]]).collect(),
    };
    if !log.has("vehicle_attitude", 0) {
        bail!("the log has no vehicle_attitude");
    }
    let tp = log.topic("vehicle_attitude", 0, &["q[0]", "q[1]", "q[2]", "q[3]"])?;
    out.attitude = Stream {
        source: "vehicle_attitude".into(),
        t: seconds(&tp.timestamp),
        v: tp
            .values
            .iter()
            .map(|v| [v[0], v[1], -v[2], -v[3]])
            .collect(),
    };
    if !log.has("vehicle_local_position", 0) {
        bail!("the log has no vehicle_local_position");
    }
    let tp = log.topic(
        "vehicle_local_position",
        0,
        &["x", "y", "z", "vx", "vy", "vz"],
    )?;
    let t = seconds(&tp.timestamp);
    out.position = Stream {
        source: "vehicle_local_position".into(),
        t: t.clone(),
        v: tp.values.iter().map(|v| [v[0], -v[1], -v[2]]).collect(),
    };
    out.velocity = Stream {
        source: "vehicle_local_position".into(),
        t,
        v: tp.values.iter().map(|v| [v[3], -v[4], -v[5]]).collect(),
    };
    Ok(out)
}
