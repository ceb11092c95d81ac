//! `[px4]`: PX4's multicopter cascade's parameters (docs/design.md §21), by
//! the names PX4 gives them — `[px4] MC_ROLLRATE_P = 0.18` is the parameter
//! QGroundControl shows as MC_ROLLRATE_P.
//!
//! The catalogue below is the one list: every name, its MAVLink type, its
//! default, the range PX4's parameter metadata gives it and the metadata
//! file it comes from (PX4-Autopilot main, the commits design.md §21
//! names). The config holds only what a user (or an airframe file) changes;
//! everything else is PX4's default. The kernel's layout
//! (`kernel::cascades::px4`), the `px4` search space and the
//! QGroundControl export all read this catalogue.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How PX4 stores a parameter: MAV_PARAM_TYPE REAL32 (9) or INT32 (6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Real32,
    Int32,
}

impl ParamType {
    /// The MAV_PARAM_TYPE code a QGroundControl `.params` row carries.
    pub fn mav_type(self) -> u32 {
        match self {
            ParamType::Real32 => 9,
            ParamType::Int32 => 6,
        }
    }
}

/// What a parameter is to quadtune.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A gain the `px4` space tunes.
    Gain,
    /// A limit, filter or constant: fixed unless the config sets it.
    Fixed,
}

/// One PX4 parameter.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    pub name: &'static str,
    pub ty: ParamType,
    pub default: f64,
    /// PX4's metadata range (`min`, `max`; `None` where it gives none).
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// Where the `px4` space stops a gain whose metadata has no max
    /// (quadtune's choice, docs/design.md §21); `None` for the others.
    pub search_max: Option<f64>,
    pub unit: &'static str,
    pub role: Role,
    /// The metadata file (PX4-Autopilot path), a key of [`SOURCES`].
    pub source: &'static str,
}

/// PX4's loops as the `px4` space names them (`space.px4_loops`), outer
/// to inner: mc_pos_control's position P and velocity PID, mc_att_control's
/// attitude P, mc_rate_control's rate PID.
pub const LOOPS: [&str; 4] = ["position", "velocity", "attitude", "rate"];

/// The loop a gain belongs to (one of [`LOOPS`]): by its name, as PX4
/// groups them (MPC_*_P position, MPC_*_VEL_* velocity, MC_*RATE_* rate,
/// the other MC_*_P attitude).
pub fn loop_of(name: &str) -> &'static str {
    if name.starts_with("MPC_") {
        if name.contains("_VEL_") {
            "velocity"
        } else {
            "position"
        }
    } else if name.contains("RATE_") {
        "rate"
    } else {
        "attitude"
    }
}

/// The metadata files and the commits their text was read at.
pub const SOURCES: [(&str, &str); 7] = [
    (
        "src/modules/mc_pos_control/multicopter_position_control_gain_params.yaml",
        "2c9fc038b7807f31228df2b2b8235a9a3397dd54",
    ),
    (
        "src/modules/mc_pos_control/multicopter_position_control_limits_params.yaml",
        "0d67d76adabb747ccb15470e64f10e72e35726fc",
    ),
    (
        "src/modules/mc_pos_control/multicopter_position_control_params.yaml",
        "3f37953fe9dec3723a320d1ab69fe3582eecd44d",
    ),
    (
        "src/modules/mc_att_control/mc_att_control_params.yaml",
        "29b5fbefb1a9dab517de351b79fb4deb91cf2c0a",
    ),
    (
        "src/modules/mc_rate_control/mc_rate_control_params.yaml",
        "0227117ffe33d49285a9374ad09678727020bc33",
    ),
    (
        "src/modules/sensors/vehicle_angular_velocity/imu_gyro_parameters.yaml",
        "00623da7b49ebbf14e30eed060965ced798374fa",
    ),
    (
        "src/modules/mc_hover_thrust_estimator/hover_thrust_estimator_params.yaml",
        "3f37953fe9dec3723a320d1ab69fe3582eecd44d",
    ),
];

const GAIN: &str = SOURCES[0].0;
const LIM: &str = SOURCES[1].0;
const POS: &str = SOURCES[2].0;
const ATT: &str = SOURCES[3].0;
const RATE: &str = SOURCES[4].0;
const IMU: &str = SOURCES[5].0;
const HTE: &str = SOURCES[6].0;

#[allow(clippy::too_many_arguments)]
const fn p(
    name: &'static str,
    ty: ParamType,
    default: f64,
    min: Option<f64>,
    max: Option<f64>,
    search_max: Option<f64>,
    unit: &'static str,
    role: Role,
    source: &'static str,
) -> Param {
    Param {
        name,
        ty,
        default,
        min,
        max,
        search_max,
        unit,
        role,
        source,
    }
}

const fn gain(name: &'static str, default: f64, min: f64, max: f64, src: &'static str) -> Param {
    p(
        name,
        ParamType::Real32,
        default,
        Some(min),
        Some(max),
        None,
        "",
        Role::Gain,
        src,
    )
}

/// A gain PX4 bounds below only: searched up to `search_max`.
const fn open_gain(name: &'static str, default: f64, search_max: f64) -> Param {
    p(
        name,
        ParamType::Real32,
        default,
        Some(0.0),
        None,
        Some(search_max),
        "",
        Role::Gain,
        RATE,
    )
}

#[allow(clippy::too_many_arguments)]
const fn fixed(
    name: &'static str,
    default: f64,
    min: Option<f64>,
    max: Option<f64>,
    unit: &'static str,
    src: &'static str,
) -> Param {
    p(
        name,
        ParamType::Real32,
        default,
        min,
        max,
        None,
        unit,
        Role::Fixed,
        src,
    )
}

/// Every parameter the cascade reads, the [`GAINS`] first in the kernel's
/// order (a particle's gain `i` is `ParticleController::firmware[i / 4][i %
/// 4]`): position and velocity, attitude, each rate axis's P, I, D, FF,
/// the three K; then the fixed ones.
pub const PARAMS: [Param; 50] = [
    // Position P (m/s per m) and velocity PID (m/s² per m/s, per m, per m/s²).
    gain("MPC_XY_P", 0.95, 0.0, 2.0, GAIN),
    gain("MPC_Z_P", 1.0, 0.1, 1.5, GAIN),
    gain("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0, GAIN),
    gain("MPC_XY_VEL_I_ACC", 0.4, 0.0, 60.0, GAIN),
    gain("MPC_XY_VEL_D_ACC", 0.2, 0.1, 2.0, GAIN),
    gain("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0, GAIN),
    gain("MPC_Z_VEL_I_ACC", 2.0, 0.2, 3.0, GAIN),
    gain("MPC_Z_VEL_D_ACC", 0.0, 0.0, 2.0, GAIN),
    // Attitude P (rad/s per rad).
    gain("MC_ROLL_P", 4.0, 0.0, 12.0, ATT),
    gain("MC_PITCH_P", 4.0, 0.0, 12.0, ATT),
    gain("MC_YAW_P", 2.8, 0.0, 5.0, ATT),
    // Rate PID (normalised torque per rad/s, per rad, per rad/s²), FF (per
    // rad/s) and K (dimensionless, scales P, I and D, not FF).
    gain("MC_ROLLRATE_P", 0.15, 0.01, 0.5, RATE),
    open_gain("MC_ROLLRATE_I", 0.2, 1.0),
    gain("MC_ROLLRATE_D", 0.003, 0.0, 0.01, RATE),
    open_gain("MC_ROLLRATE_FF", 0.0, 0.5),
    gain("MC_PITCHRATE_P", 0.15, 0.01, 0.6, RATE),
    open_gain("MC_PITCHRATE_I", 0.2, 1.0),
    open_gain("MC_PITCHRATE_D", 0.003, 0.01),
    open_gain("MC_PITCHRATE_FF", 0.0, 0.5),
    gain("MC_YAWRATE_P", 0.2, 0.0, 0.6, RATE),
    open_gain("MC_YAWRATE_I", 0.1, 1.0),
    open_gain("MC_YAWRATE_D", 0.0, 0.01),
    open_gain("MC_YAWRATE_FF", 0.0, 0.5),
    gain("MC_ROLLRATE_K", 1.0, 0.01, 5.0, RATE),
    gain("MC_PITCHRATE_K", 1.0, 0.01, 5.0, RATE),
    gain("MC_YAWRATE_K", 1.0, 0.01, 5.0, RATE),
    // Limits and the hover thrust.
    fixed("MPC_XY_VEL_MAX", 12.0, Some(0.0), Some(20.0), "m/s", LIM),
    fixed("MPC_Z_VEL_MAX_UP", 3.0, Some(0.5), Some(8.0), "m/s", LIM),
    fixed("MPC_Z_VEL_MAX_DN", 1.5, Some(0.5), Some(4.0), "m/s", LIM),
    fixed("MPC_TILTMAX_AIR", 45.0, Some(20.0), Some(89.0), "deg", LIM),
    fixed("MPC_THR_MIN", 0.12, Some(0.05), Some(0.5), "norm", LIM),
    fixed("MPC_THR_MAX", 1.0, Some(0.0), Some(1.0), "norm", LIM),
    p(
        "MPC_ACC_DECOUPLE",
        ParamType::Int32,
        1.0,
        Some(0.0),
        Some(1.0),
        None,
        "",
        Role::Fixed,
        LIM,
    ),
    fixed("MPC_THR_HOVER", 0.5, Some(0.1), Some(0.8), "norm", POS),
    fixed("MPC_THR_XY_MARG", 0.3, Some(0.0), Some(0.5), "norm", POS),
    fixed("MPC_VELD_LP", 5.0, Some(0.0), Some(50.0), "Hz", POS),
    // The attitude loop's yaw weight, rate limits and reference model.
    fixed("MC_YAW_WEIGHT", 0.4, Some(0.0), Some(1.0), "", ATT),
    fixed(
        "MC_ROLLRATE_MAX",
        220.0,
        Some(0.0),
        Some(1800.0),
        "deg/s",
        ATT,
    ),
    fixed(
        "MC_PITCHRATE_MAX",
        220.0,
        Some(0.0),
        Some(1800.0),
        "deg/s",
        ATT,
    ),
    fixed(
        "MC_YAWRATE_MAX",
        200.0,
        Some(0.0),
        Some(1800.0),
        "deg/s",
        ATT,
    ),
    fixed("MC_REF_W_N", 50.0, Some(1.0), Some(200.0), "rad/s", ATT),
    fixed("MC_REF_FF", 1.0, Some(0.0), Some(1.0), "", ATT),
    fixed(
        "MC_REF_FF_MAX",
        100.0,
        Some(0.0),
        Some(1800.0),
        "deg/s",
        ATT,
    ),
    // The rate loop's integrator limits (normalised torque) and yaw
    // torque low-pass.
    fixed("MC_RR_INT_LIM", 0.3, Some(0.0), None, "", RATE),
    fixed("MC_PR_INT_LIM", 0.3, Some(0.0), None, "", RATE),
    fixed("MC_YR_INT_LIM", 0.3, Some(0.0), None, "", RATE),
    fixed("MC_YAW_TQ_CUTOFF", 2.0, Some(0.0), Some(10.0), "Hz", RATE),
    // The gyro's low-pass and the D term's (at the sensor rate).
    fixed("IMU_GYRO_CUTOFF", 40.0, Some(0.0), Some(1000.0), "Hz", IMU),
    fixed("IMU_DGYRO_CUTOFF", 20.0, Some(0.0), Some(1000.0), "Hz", IMU),
    // How far the hover thrust estimate may move from MPC_THR_HOVER.
    fixed("HTE_THR_RANGE", 0.2, Some(0.01), Some(0.4), "norm", HTE),
];

/// The number of gains (the first rows of [`PARAMS`]).
pub const GAINS: usize = 26;

/// Every parameter, in [`PARAMS`] order.
pub fn catalogue() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter()
}

/// The place of `name` in [`PARAMS`] (its kernel cell when it is a gain).
pub const fn index(name: &str) -> usize {
    let mut i = 0;
    while i < PARAMS.len() {
        if str_eq(PARAMS[i].name, name) {
            return i;
        }
        i += 1;
    }
    panic!("not a catalogued PX4 parameter")
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The parameter `name`, if the catalogue has it.
pub fn lookup(name: &str) -> Option<&'static Param> {
    catalogue().find(|p| p.name == name)
}

/// Roll and pitch gains tied in the `px4` space (`space.px4_tied`): each
/// pitch gain follows the roll gain before it.
pub const TIED: [(&str, &str); 6] = [
    ("MC_ROLL_P", "MC_PITCH_P"),
    ("MC_ROLLRATE_P", "MC_PITCHRATE_P"),
    ("MC_ROLLRATE_I", "MC_PITCHRATE_I"),
    ("MC_ROLLRATE_D", "MC_PITCHRATE_D"),
    ("MC_ROLLRATE_FF", "MC_PITCHRATE_FF"),
    ("MC_ROLLRATE_K", "MC_PITCHRATE_K"),
];

/// PX4's second-order Butterworth low-pass (`math::LowPassFilter2p`,
/// src/lib/mathlib/math/filter/LowPassFilter2p.hpp) at `sample_hz` with
/// its cutoff at `cutoff_hz`: b0, b1 = 2·b0, a1, a2 (b2 = b0); a pass-through
/// (1, 0, 0, 0) when the cutoff is 0 or at or above half the sample rate.
pub fn lowpass2p(sample_hz: f64, cutoff_hz: f64) -> [f64; 4] {
    if cutoff_hz <= 0.0 || cutoff_hz >= sample_hz / 2.0 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    super::crazyflie::lpf2p(sample_hz, cutoff_hz)
}

/// PX4's `AlphaFilter` share of a step, dt/(dt + 1/(2π·f)) (1: no filter,
/// f = 0).
pub fn alpha(dt: f64, cutoff_hz: f64) -> f64 {
    if cutoff_hz <= 0.0 {
        return 1.0;
    }
    dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz))
}

/// PX4's control allocation of four rotors (docs/design.md §21), in f64
/// from the airframe's nominal rotors (what PX4's CA_ROTORn_PX/PY/KM/CT
/// say): the effectiveness B (rows τx, τy, τz, Tz in FRD, normalised
/// torque and thrust per unit motor output: ActuatorEffectivenessRotors'
/// moment ct·(p × a) − ct·km·a and thrust ct·a for the axis a = (0, 0, −1)),
/// its inverse with each column scaled as
/// ControlAllocationPseudoInverse::updateControlAllocationMatrixScale does
/// for a multirotor (roll and pitch by the larger of their columns' RMS
/// over the rotors that act on them, yaw by its column's largest entry, Tz
/// by its mean |entry|), entries under 1e-3 zeroed, and the scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// B: rows τx, τy, τz, Tz; one column per motor.
    pub effect: [[f64; 4]; 4],
    /// The normalised mix: row i gives motor i's output from (τx, τy, τz, Tz).
    pub mix: [[f64; 4]; 4],
    /// The scale of each of τx, τy, τz, Tz (what a unit of normalised
    /// control is in B's units).
    pub scale: [f64; 4],
}

/// [`Allocation`] of `v`'s nominal rotors (FLU x, y and yaw sign; PX4's
/// px = x, py = −y, km = −sign·κ) with CA_ROTORn_CT = its nominal thrust at
/// full output.
pub fn allocation(v: &super::vehicle::Vehicle) -> Allocation {
    let ct = 1.0 / v.command_per_newton;
    let r = &v.nominal_rotors;
    let kappa = v.nominal_yaw_moment;
    let effect = [
        r.map(|m| m[1] * ct),
        r.map(|m| m[0] * ct),
        r.map(|m| -m[2] * kappa * ct),
        [-ct; 4],
    ];
    let inv = super::allocation::invert4(&effect).expect("validated layout");
    let col = |j: usize| inv.map(|row| row[j]);
    let rms = |j: usize| {
        let c = col(j);
        let acting = c.iter().filter(|x| x.abs() > 1e-3).count();
        if acting == 0 {
            1.0
        } else {
            (c.iter().map(|x| x * x).sum::<f64>() / (acting as f64 / 2.0)).sqrt()
        }
    };
    let rp = rms(0).max(rms(1));
    let yaw = col(2).iter().cloned().fold(f64::MIN, f64::max);
    let tz = {
        let c = col(3);
        let acting = c
            .iter()
            .filter(|x| x.abs() > f64::from(f32::EPSILON))
            .count();
        c.iter().map(|x| x.abs()).sum::<f64>() / acting as f64
    };
    let scale = [rp, rp, yaw, tz];
    let mix = inv.map(|row| {
        std::array::from_fn(|j| {
            let m = row[j] / scale[j];
            if m.abs() < 1e-3 {
                0.0
            } else {
                m
            }
        })
    });
    Allocation { effect, mix, scale }
}

/// The hover thrust PX4's position loop uses: the hover thrust
/// estimator's (MPC_USE_HTE, on by default) taken as converged before the
/// flight — the collective at which the true vehicle hovers through PX4's
/// allocation and thrust model, the mean of its motors' hover outputs over
/// the mix's mean thrust column — within MPC_THR_HOVER ± HTE_THR_RANGE, as
/// the estimator keeps it.
pub fn converged_hover_thrust(
    v: &super::vehicle::Vehicle,
    g: f64,
    px4: &Px4Config,
    alloc: &Allocation,
) -> f64 {
    let f = v.thrust_curve;
    let rotors = v.hover_rotors(g);
    let t: f64 = rotors
        .iter()
        .map(|w| {
            let u = ((w - v.rotor_min) / v.rotor_span).clamp(0.0, 1.0);
            (1.0 - f) * u + f * u * u
        })
        .sum::<f64>()
        / 4.0;
    let per_collective = alloc.mix.iter().map(|m| -m[3]).sum::<f64>() / 4.0;
    let nominal = px4.get("MPC_THR_HOVER");
    let range = px4.get("HTE_THR_RANGE");
    (t / per_collective).clamp(nominal - range, nominal + range)
}

/// `[px4]`: the values a user or airframe sets, by PX4 name (empty by
/// default: PX4's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Px4Config {
    pub values: BTreeMap<String, f64>,
}

impl Px4Config {
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The value of `name`: the config's, else PX4's default. Panics on a
    /// name not in the catalogue (a programming error: the kernel and the
    /// space only ask for catalogued names).
    pub fn get(&self, name: &str) -> f64 {
        if let Some(v) = self.values.get(name) {
            return *v;
        }
        lookup(name)
            .unwrap_or_else(|| panic!("{name} is not a catalogued PX4 parameter"))
            .default
    }

    pub fn set(&mut self, name: &str, value: f64) {
        self.values.insert(name.to_string(), value);
    }

    /// Every name catalogued, every value finite, within PX4's metadata
    /// range and whole where PX4 stores an integer.
    pub(super) fn validate(&self) -> Result<()> {
        for (name, &v) in &self.values {
            let Some(param) = lookup(name) else {
                let close: Vec<&str> = catalogue()
                    .map(|p| p.name)
                    .filter(|n| n.split('_').nth(1) == name.split('_').nth(1))
                    .collect();
                let hint = if close.is_empty() {
                    String::new()
                } else {
                    format!(" (close: {})", close.join(", "))
                };
                bail!("px4.{name}: not a parameter of PX4's multicopter cascade that quadtune models{hint}");
            };
            check(param, v)?;
        }
        Ok(())
    }
}

/// One value against its parameter's type and range.
pub fn check(p: &Param, v: f64) -> Result<()> {
    let key = format!("px4.{}", p.name);
    if !v.is_finite() {
        bail!("{key} must be a finite number, got {v}");
    }
    if p.ty == ParamType::Int32 && v.fract() != 0.0 {
        bail!("{key} is an INT32 parameter: a whole number, got {v}");
    }
    let below = p.min.is_some_and(|m| v < m);
    let above = p.max.is_some_and(|m| v > m);
    if below || above {
        let range = match (p.min, p.max) {
            (Some(a), Some(b)) => format!("[{a}, {b}]"),
            (Some(a), None) => format!("at least {a}"),
            (None, Some(b)) => format!("at most {b}"),
            (None, None) => unreachable!(),
        };
        bail!("{key} = {v} is outside PX4's range for it ({range})");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_names_each_parameter_once_gains_first() {
        let all: Vec<&Param> = catalogue().collect();
        for (i, a) in all.iter().enumerate() {
            assert!(all[..i].iter().all(|b| b.name != a.name), "{}", a.name);
            assert_eq!(a.role == Role::Gain, i < GAINS, "{}", a.name);
            check(a, a.default).unwrap();
            assert!(SOURCES.iter().any(|(s, _)| *s == a.source));
            // A gain the space searches has an upper end.
            if a.role == Role::Gain {
                assert!(a.max.is_some() != a.search_max.is_some(), "{}", a.name);
            }
        }
        for (lead, follow) in TIED {
            assert!(lookup(lead).is_some() && lookup(follow).is_some());
        }
    }

    #[test]
    fn bad_names_and_values_are_refused_in_one_line() {
        let mut c = Px4Config::default();
        c.set("MC_ROLLRATE_P", 0.2);
        c.validate().unwrap();
        assert_eq!(c.get("MC_ROLLRATE_P"), 0.2);
        assert_eq!(c.get("MC_PITCHRATE_P"), 0.15);
        c.set("MC_ROLLRATE_P", 0.7);
        let e = c.validate().unwrap_err().to_string();
        assert!(
            e.contains("px4.MC_ROLLRATE_P = 0.7 is outside PX4's range for it ([0.01, 0.5])"),
            "{e}"
        );
        let mut c = Px4Config::default();
        c.set("MC_ROLRATE_P", 0.2);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("px4.MC_ROLRATE_P: not a parameter"), "{e}");
        let mut c = Px4Config::default();
        c.set("MPC_ACC_DECOUPLE", 0.5);
        assert!(c.validate().unwrap_err().to_string().contains("INT32"));
    }
}
