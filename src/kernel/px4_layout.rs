//! PX4's cascade in kernel layout (docs/design.md §21): the rows of
//! `FlightParams::px4`, named once here (the shader's `PX4_*` constants are
//! generated from them), and their values from `[px4]` and the airframe,
//! computed in f64 and rounded to f32 once. Its gains sit in the
//! `firmware` block's first cells, in `config::px4::PARAMS` order (a
//! particle of the `px4` space brings its own).

use crate::config::px4::{self as cat, allocation, alpha, lowpass2p, PARAMS};
use crate::config::Config;

/// MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN (m/s),
/// MPC_TILTMAX_AIR (rad).
pub const LIMITS: usize = 0;
/// MPC_THR_MIN, MPC_THR_MAX, MPC_THR_HOVER, MPC_THR_XY_MARG.
pub const THRUST: usize = 1;
/// The velocity derivative's BlockLowPass share a = b/(1 + b), b =
/// 2π·MPC_VELD_LP·dt; 1 − a; 1/dt of the position loop; 1 when
/// MPC_ACC_DECOUPLE, else 0.
pub const VELD: usize = 2;
/// MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX (rad/s),
/// MC_YAW_WEIGHT.
pub const RATE_MAX: usize = 3;
/// The attitude reference model's exp(A·dt) for the setpoints' interval
/// dt (the position loop's): a = (1 + ωdt)e^(−ωdt), b = dt·e^(−ωdt),
/// γ = ω²dt·e^(−ωdt), δ = (1 − ωdt)e^(−ωdt), ω = max(MC_REF_W_N, 0.1).
pub const REF: usize = 4;
/// 1 − a; MC_REF_FF; MC_REF_FF_MAX (rad/s); CONSTANTS_ONE_G (m/s²).
pub const REF_FF: usize = 5;
/// MC_RR_INT_LIM, MC_PR_INT_LIM, MC_YR_INT_LIM; the yaw torque
/// AlphaFilter's share (MC_YAW_TQ_CUTOFF at the rate loop's dt).
pub const INT_LIM: usize = 6;
/// The gyro's LowPassFilter2p (IMU_GYRO_CUTOFF at the sensor rate): b0,
/// b1, a1, a2 (b2 = b0).
pub const GYRO: usize = 7;
/// The D term's AlphaFilter share (IMU_DGYRO_CUTOFF at the sensor rate);
/// the sensor rate, Hz; 1/(b0 + b1 + b2) (the gyro filter's reset); the
/// rate loop's dt, s.
pub const DGYRO: usize = 8;
/// Four rows, one per motor: its output per unit of τx, τy, τz, Tz (the
/// normalised mix, `config::px4::Allocation::mix`).
pub const MIX: usize = 9;
/// Four rows τx, τy, τz, Tz of the effectiveness, one column per motor.
pub const EFFECT: usize = 13;
/// The control allocation scale of τx, τy, τz, Tz.
pub const SCALE: usize = 17;
/// Rows in use (`FlightParams::px4` has room for 20).
pub const ROWS: usize = 18;

/// PX4's CONSTANTS_ONE_G (src/lib/geo/geo.h), m/s²: what its position
/// controller takes gravity to be, whatever the plant's is.
pub const ONE_G: f64 = 9.80665;
/// math::radians(400°/s), the rate integrator's I-term factor scale.
pub const I_FACTOR_RATE: f32 = 6.981_317;
/// FLT_EPSILON.
pub const FLT_EPSILON: f32 = f32::EPSILON;
/// ControlAllocationSequentialDesaturation's MINIMUM_YAW_MARGIN.
pub const MINIMUM_YAW_MARGIN: f32 = 0.15;

/// A flight's PX4 part: `FlightParams::px4`, the gains' cells of
/// `FlightParams::firmware` and the rate loop's period.
pub struct Px4Block {
    pub rows: [[f32; 4]; 20],
    pub firmware: [[f32; 4]; 13],
    pub every_rate: u32,
}

/// The flight's PX4 block and gains from `[px4]` and the vehicle.
pub fn block(cfg: &Config) -> Px4Block {
    let f = |x: f64| x as f32;
    let p = &cfg.px4;
    let get = |n: &str| p.get(n);
    let every = cfg.controller.every(cfg.sim.dt);
    let mut firmware = [[0.0f32; 4]; 13];
    for (i, param) in PARAMS.iter().take(cat::GAINS).enumerate() {
        firmware[i / 4][i % 4] = f(get(param.name));
    }
    let dt = cfg.sim.dt;
    let dt_pos = every[0] as f64 * dt;
    let dt_rate = every[2] as f64 * dt;
    let rad = |n: &str| get(n).to_radians();
    let mut b = [[0.0f64; 4]; 20];
    b[LIMITS] = [
        get("MPC_XY_VEL_MAX"),
        get("MPC_Z_VEL_MAX_UP"),
        get("MPC_Z_VEL_MAX_DN"),
        rad("MPC_TILTMAX_AIR"),
    ];
    let vehicle = cfg.vehicle();
    let alloc = allocation(&vehicle);
    b[THRUST] = [
        // PositionControl::setThrustLimits: at least 10e-4 of thrust, so
        // the thrust vector always has a direction.
        get("MPC_THR_MIN").max(10e-4),
        get("MPC_THR_MAX"),
        cat::converged_hover_thrust(&vehicle, cfg.plant.g, p, &alloc),
        get("MPC_THR_XY_MARG"),
    ];
    let lp = 2.0 * std::f64::consts::PI * get("MPC_VELD_LP") * dt_pos;
    let a = lp / (1.0 + lp);
    b[VELD] = [a, 1.0 - a, 1.0 / dt_pos, get("MPC_ACC_DECOUPLE")];
    b[RATE_MAX] = [
        rad("MC_ROLLRATE_MAX"),
        rad("MC_PITCHRATE_MAX"),
        rad("MC_YAWRATE_MAX"),
        get("MC_YAW_WEIGHT").clamp(0.0, 1.0),
    ];
    let w = get("MC_REF_W_N").max(0.1);
    let wdt = w * dt_pos;
    let e = (-wdt).exp();
    let ra = (1.0 + wdt) * e;
    b[REF] = [ra, dt_pos * e, w * w * dt_pos * e, (1.0 - wdt) * e];
    b[REF_FF] = [
        1.0 - ra,
        get("MC_REF_FF").clamp(0.0, 1.0),
        rad("MC_REF_FF_MAX").max(0.0),
        ONE_G,
    ];
    b[INT_LIM] = [
        get("MC_RR_INT_LIM"),
        get("MC_PR_INT_LIM"),
        get("MC_YR_INT_LIM"),
        alpha(dt_rate, get("MC_YAW_TQ_CUTOFF")),
    ];
    let fs = 1.0 / dt;
    let g = lowpass2p(fs, get("IMU_GYRO_CUTOFF"));
    b[GYRO] = g;
    b[DGYRO] = [
        alpha(dt, get("IMU_DGYRO_CUTOFF")),
        fs,
        1.0 / (g[0] + g[1] + g[0]),
        dt_rate,
    ];
    b[MIX..MIX + 4].copy_from_slice(&alloc.mix);
    b[EFFECT..EFFECT + 4].copy_from_slice(&alloc.effect);
    b[SCALE] = alloc.scale;
    Px4Block {
        rows: b.map(|r| r.map(f)),
        firmware,
        every_rate: every[2],
    }
}
