//! The Crazyflie firmware's PID cascade (crazyflie-firmware 2026.08,
//! docs/design.md §20), term for term in quadtune's own code: one 1 kHz
//! stabilizer tick per step, the position and velocity PIDs on the
//! position loop's ticks (100 Hz), the attitude and rate PIDs on the
//! attitude loop's (500 Hz), the legacy power distribution and its cap
//! every tick. Units are the firmware's: m, m/s, degrees, deg/s and the
//! 16-bit thrust unit. Its parameters are `FlightParams::firmware*` (a
//! particle's gains through `ControlSource::firmware`); its state
//! `FlightState::firmware`. Shader section: `cascade: crazyflie`.
//!
//! The firmware sees quadtune's state as its state estimate would report
//! it: position and world-frame velocity, roll = φ, pitch = −θ (the legacy
//! sign), yaw = ψ in degrees, and the gyro's body rates p, q, r in deg/s —
//! the true values plus the sensor noise model, with no Kalman filter.
//!
//! A cascade is two functions the step calls: [`command`] (the tick's
//! motor commands, and the cascade's state after it) and [`update`]
//! (that state kept, in the lanes still flying).

use super::paper::CascadeOut;
use super::Tick;
use crate::kernel::controller::ControlSource;
use crate::kernel::fmath::{o, select, sincos};
use crate::kernel::lane::{c, each, Lane, Mask};
use crate::kernel::noise::motion;
use crate::kernel::params::FlightParams;
use crate::kernel::state::{FlightLanes, FIRMWARE_SLOTS as SLOTS};

/// Slots of `FlightState::firmware`: ∫e of each PID (in
/// `config::crazyflie::PIDS` order), then each PID's previous measurement,
/// then the two delay elements of each position-side PID's D filter; the
/// attitude setpoint roll, pitch, yaw (degrees) and the thrust the position
/// loop holds; the roll, pitch, yaw commands the attitude loop holds
/// (int16 values). The last slots are the cost penalties'
/// (`kernel::state::OVERSHOOT`).
pub const INTEG: usize = 0;
pub const PREV: usize = 12;
pub const LPF: usize = 24;
pub const ATT_D: usize = 36;
pub const THRUST: usize = 39;
pub const CONTROL: usize = 40;

/// The PIDs, by their place in `config::crazyflie::PIDS`.
const X: usize = 0;
const Y: usize = 1;
const Z: usize = 2;
const VX: usize = 3;
const VY: usize = 4;
const VZ: usize = 5;
const ROLL: usize = 6;
const PITCH: usize = 7;
const YAW: usize = 8;
const ROLL_RATE: usize = 9;
const PITCH_RATE: usize = 10;
const YAW_RATE: usize = 11;

/// Degrees per radian and radians per degree, rounded to f32.
pub const DEG: f32 = 57.295_78;
pub const RAD: f32 = 0.017_453_292;
/// positionController's thrustScale: the z velocity PID's output unit is
/// 1000 thrust units.
const THRUST_SCALE: f32 = 1000.0;
/// INT16_MAX and UINT16_MAX.
const INT16_TOP: f32 = 32767.0;
const UINT16_TOP: f32 = 65535.0;

/// The firmware's state estimate and gyro, as it reads them.
struct Measured<L> {
    /// x, y, z, m (world).
    pos: [L; 3],
    /// vx, vy, vz, m/s (world).
    vel: [L; 3],
    /// roll, pitch (legacy sign), yaw, degrees.
    att: [L; 3],
    /// gyro x, y, z, deg/s (body).
    gyro: [L; 3],
}

/// `a` wrapped once into [−180, 180] when the PID is the yaw angle's
/// (pidUpdate's isYawAngle; capAngle for a setpoint within ±540°).
#[inline(always)]
fn wrap<L: Lane>(a: L) -> L {
    let up = select(a, a + c(360.0), a.lt(c(-180.0)));
    select(up, a - c(360.0), c::<L>(180.0).lt(a))
}

/// C's conversion of a float to an integer type: toward zero.
#[inline(always)]
pub fn trunc<L: Lane>(a: L) -> L {
    select(a.floor(), -(-a).floor(), a.lt(c(0.0)))
}

/// lpf2pApply (utils/src/filter.c) of PID `i`'s D signal.
#[inline(always)]
fn lpf2p<L: Lane>(fp: &FlightParams, s: &mut [L; SLOTS], i: usize, sample: L) -> L {
    let [b0, b1, a1, a2] = fp.firmware_lpf[i];
    let (d1, d2) = (s[LPF + 2 * i], s[LPF + 2 * i + 1]);
    let d0 = o(sample - d1 * c(a1)) - d2 * c(a2);
    // "don't allow bad values to propagate via the filter".
    let d0 = select(d0, sample, d0.non_finite());
    let out = o(o(d0 * c(b0) + d1 * c(b1)) + d2 * c(b0));
    s[LPF + 2 * i + 1] = d1;
    s[LPF + 2 * i] = d0;
    out
}

/// pidUpdate (utils/src/pid.c) of PID `i` with its desired value set:
/// P on the error, D on the measurement (−Δmeasured/dt, low-passed where
/// the firmware filters it, 0 if NaN), ∫e·dt clamped to ±iLimit, FF on
/// the desired value; P + D + I + FF clamped to ±outputLimit (0: none).
/// `dt` is its loop's (dt, 1/dt); `bad` collects non-finite integrals and
/// outputs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pid<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    bad: &mut L::M,
    i: usize,
    desired: L,
    measured: L,
    dt: (f32, f32),
    yaw: bool,
) -> L {
    let (dt, inv_dt) = dt;
    let [kp, ki, kd, kff] = ctl.firmware(fp, i);
    let [i_limit, out_limit, filtered, _] = fp.firmware_limits[i];
    let mut error = desired - measured;
    let mut delta = s[PREV + i] - measured;
    if yaw {
        error = wrap(error);
        delta = wrap(delta);
    }
    let out_p = kp * error;
    let raw = o(delta * c(inv_dt));
    let deriv = if filtered != 0.0 {
        lpf2p(fp, s, i, raw)
    } else {
        raw
    };
    let deriv = select(deriv, c(0.0), deriv.is_nan());
    let out_d = kd * deriv;
    let mut integ = s[INTEG + i] + error * c(dt);
    *bad = *bad | integ.non_finite();
    if i_limit != 0.0 {
        integ = integ.max(c(-i_limit)).min(c(i_limit));
    }
    s[INTEG + i] = integ;
    let out_i = ki * integ;
    let out_ff = kff * desired;
    let output = o(o(out_p + out_d) + out_i) + out_ff;
    *bad = *bad | output.non_finite();
    s[PREV + i] = measured;
    if out_limit != 0.0 {
        output.max(c(-out_limit)).min(c(out_limit))
    } else {
        output
    }
}

/// controllerPidReinitialize: every PID's integral and D filter cleared,
/// its previous measurement the state's (the position PIDs' the world
/// position, as the firmware's reset passes it; velocity and rate PIDs'
/// 0), the attitude setpoint's roll and pitch the state's.
#[inline(always)]
fn reinitialize<L: Lane>(s: &[L; SLOTS], m: &Measured<L>) -> [L; SLOTS] {
    let mut out = *s;
    for v in out.iter_mut().take(ATT_D) {
        *v = c(0.0);
    }
    out[PREV + X] = m.pos[0];
    out[PREV + Y] = m.pos[1];
    out[PREV + Z] = m.pos[2];
    out[PREV + ROLL] = m.att[0];
    out[PREV + PITCH] = m.att[1];
    out[PREV + YAW] = m.att[2];
    out[ATT_D] = m.att[0];
    out[ATT_D + 1] = m.att[1];
    out
}

/// positionController then velocityController (position_controller_pid.c)
/// on a position tick: the position PIDs in the yaw-rotated frame give the
/// velocity setpoint, the velocity PIDs roll and pitch setpoints (clamped
/// to ±rLimit, ±pLimit) and the thrust thrustBase + 1000·output, at least
/// thrustMin, within [0, 65535].
#[inline(always)]
fn position_loop<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    bad: &mut L::M,
    m: &Measured<L>,
    setpoint: &[f32; 3],
) {
    let inv_dt = (fp.dt_pos, fp.firmware_misc[2]);
    let (sin_yaw, cos_yaw) = sincos(o(m.att[2] * c(RAD)));
    let (sx, sy) = (c::<L>(setpoint[0]), c::<L>(setpoint[1]));
    let body = |x: L, y: L| (x * cos_yaw + y * sin_yaw, y * cos_yaw - x * sin_yaw);
    let (set_bx, set_by) = body(sx, sy);
    let (bx, by) = body(m.pos[0], m.pos[1]);
    let vx_set = pid(fp, ctl, s, bad, X, set_bx, bx, inv_dt, false);
    let vy_set = pid(fp, ctl, s, bad, Y, set_by, by, inv_dt, false);
    let vz_set = pid(fp, ctl, s, bad, Z, c(setpoint[2]), m.pos[2], inv_dt, false);
    let (bvx, bvy) = body(m.vel[0], m.vel[1]);
    let pitch = -pid(fp, ctl, s, bad, VX, vx_set, bvx, inv_dt, false);
    let roll = -pid(fp, ctl, s, bad, VY, vy_set, bvy, inv_dt, false);
    let [r_limit, p_limit, _, _] = fp.firmware_misc;
    s[ATT_D] = roll.max(c(-r_limit)).min(c(r_limit));
    s[ATT_D + 1] = pitch.max(c(-p_limit)).min(c(p_limit));
    let raw = pid(fp, ctl, s, bad, VZ, vz_set, m.vel[2], inv_dt, false);
    let [base, thrust_min, _, _] = ctl.firmware(fp, 12);
    let thrust = o(raw * c(THRUST_SCALE)) + base;
    let thrust = select(thrust, thrust_min, thrust.lt(thrust_min));
    s[THRUST] = thrust.max(c(0.0)).min(c(UINT16_TOP));
}

/// attitudeControllerCorrectAttitudePID then …CorrectRatePID
/// (attitude_pid_controller.c) on an attitude tick: the attitude PIDs give
/// the rate setpoints (deg/s), the rate PIDs (on gyro x, −gyro y, gyro z)
/// the roll, pitch, yaw commands, each saturated to ±32767 and truncated
/// to an int16; the yaw command negated (controller_pid.c).
#[inline(always)]
fn attitude_loop<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    bad: &mut L::M,
    m: &Measured<L>,
) {
    let inv_dt = (fp.dt_att, fp.firmware_misc[3]);
    let (roll_d, pitch_d, yaw_d) = (s[ATT_D], s[ATT_D + 1], s[ATT_D + 2]);
    let roll_rate = pid(fp, ctl, s, bad, ROLL, roll_d, m.att[0], inv_dt, false);
    let pitch_rate = pid(fp, ctl, s, bad, PITCH, pitch_d, m.att[1], inv_dt, false);
    let yaw_rate = pid(fp, ctl, s, bad, YAW, yaw_d, m.att[2], inv_dt, true);
    let int16 = |v: L| trunc(v.max(c(-INT16_TOP)).min(c(INT16_TOP)));
    let roll = pid(
        fp, ctl, s, bad, ROLL_RATE, roll_rate, m.gyro[0], inv_dt, false,
    );
    let pitch = pid(
        fp, ctl, s, bad, PITCH_RATE, pitch_rate, -m.gyro[1], inv_dt, false,
    );
    let yaw = pid(
        fp, ctl, s, bad, YAW_RATE, yaw_rate, m.gyro[2], inv_dt, false,
    );
    s[CONTROL] = int16(roll);
    s[CONTROL + 1] = int16(pitch);
    s[CONTROL + 2] = -int16(yaw);
}

/// powerDistributionLegacy then powerDistributionCap
/// (power_distribution_quadrotor.c): r = roll/2 and p = pitch/2 as int16,
/// m1 = T − r + p + y, m2 = T − r − p − y, m3 = T + r − p + y,
/// m4 = T + r + p − y as int32; if the highest exceeds 65535 every motor
/// drops by the excess; each is then at least idleThrust. Also whether it
/// saturated: the cap lowered the motors, or one was raised to its floor.
#[inline(always)]
pub fn power_distribution<L: Lane>(thrust: L, control: [L; 3], idle: L) -> ([L; 4], L::M) {
    let r = trunc(o(control[0] * c(0.5)));
    let p = trunc(o(control[1] * c(0.5)));
    let y = control[2];
    let m = [
        trunc(o(o(thrust - r) + p) + y),
        trunc(o(o(thrust - r) - p) - y),
        trunc(o(o(thrust + r) - p) + y),
        trunc(o(o(thrust + r) + p) - y),
    ];
    let high = c::<L>(0.0).max(m[0]).max(m[1]).max(m[2]).max(m[3]);
    let reduction = (high - c(UINT16_TOP)).max(c(0.0));
    let capped: [L; 4] = each(|i| m[i] - reduction);
    let mut saturated = c::<L>(0.0).lt(reduction);
    for v in capped {
        saturated = saturated | v.lt(idle);
    }
    (
        each(|i| select(capped[i], idle, capped[i].lt(idle))),
        saturated,
    )
}

/// One stabilizer tick of the cascade (controllerPid, controller_pid.c) on
/// what was sensed: on the first tick every PID is reinitialised (the
/// setpoint mode changes from none to position); on an attitude tick the
/// yaw setpoint is taken; on a position tick the position loop runs; on an
/// attitude tick the attitude loop. The thrust the position loop holds and
/// the commands the attitude loop holds go to the power distribution; a
/// zero thrust zeroes the commands and reinitialises every PID.
///
/// `state` is the true state in error coordinates, `sensed` what the
/// sensors give of x̃ ỹ z̃ φ θ ψ ż, `r` the raw references x, y, z, ψ.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn command<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    st: &FlightLanes<L>,
    state: &[L; 12],
    sensed: &[L; 7],
    r: &[f32; 4],
    k: u32,
) -> (CascadeOut<L>, Tick<L>) {
    // Every unit conversion through o(): the shader's compiler would fold
    // x·DEG·RAD into one product.
    let deg = |v: L| o(v * c(DEG));
    let m = Measured {
        pos: [
            c::<L>(r[0]) + sensed[0],
            c::<L>(r[1]) + sensed[1],
            c::<L>(r[2]) + sensed[2],
        ],
        vel: [
            motion(fp, 0, state[6], k),
            motion(fp, 1, state[7], k),
            sensed[6],
        ],
        att: [deg(sensed[3]), -deg(sensed[4]), deg(sensed[5])],
        gyro: [
            deg(motion(fp, 2, state[9], k)),
            deg(motion(fp, 3, state[10], k)),
            deg(motion(fp, 4, state[11], k)),
        ],
    };
    let mut s = if k == 0 {
        reinitialize(&st.firmware, &m)
    } else {
        st.firmware
    };
    let mut bad = L::M::splat(false);
    let (pos, att) = (k % fp.every_pos == 0, k % fp.every_att == 0);
    if att {
        s[ATT_D + 2] = wrap(c(o(r[3] * DEG)));
    }
    if pos {
        position_loop(fp, ctl, &mut s, &mut bad, &m, &[r[0], r[1], r[2]]);
    }
    if att {
        attitude_loop(fp, ctl, &mut s, &mut bad, &m);
    }
    // controllerPid's zero-thrust branch.
    let off = s[THRUST].le(c(0.0));
    if off.any() {
        let mut reset = reinitialize(&s, &m);
        reset[ATT_D + 2] = m.att[2];
        for slot in CONTROL..CONTROL + 3 {
            reset[slot] = c(0.0);
        }
        s = each(|i| select(s[i], reset[i], off));
    }
    let idle = ctl.firmware(fp, 12)[2];
    let control = [s[CONTROL], s[CONTROL + 1], s[CONTROL + 2]];
    let (motors, saturated) = power_distribution(s[THRUST], control, idle);
    let phi_d = o(s[ATT_D] * c(RAD));
    let theta_d = -o(s[ATT_D + 1] * c(RAD));
    let u = [
        theta_d, phi_d, s[THRUST], control[0], control[1], control[2],
    ];
    let record = super::record(state, sensed, r[3], u);
    (
        record,
        Tick {
            motors,
            state: s,
            bad,
            saturated,
        },
    )
}
