//! PX4's multicopter cascade (PX4-Autopilot main, docs/design.md §21 names
//! each file and commit), term for term in quadtune's own code: the gyro
//! filters every base tick (the sensor rate), then on their own ticks
//! mc_pos_control (position P, velocity PID, thrust vector and attitude
//! setpoint), mc_att_control (the reference model on each new setpoint,
//! the quaternion attitude P) and mc_rate_control with the control
//! allocator (rate PID, yaw torque low-pass, sequential desaturation, the
//! thrust model). Within a tick the loops run outer to inner, each reading
//! its outer loop's newest output; each holds its output between its ticks.
//! Frames and units are PX4's: NED world, FRD body, m, m/s, rad, rad/s,
//! normalised thrust and torque. Its parameters are `FlightParams::px4`
//! (constants, `kernel::px4_layout`) and the `firmware` block's first
//! cells (gains, `config::px4::PARAMS` order; a particle's through
//! `ControlSource::firmware`); its state `FlightState::firmware`. Shader
//! section: `cascade: px4`.
//!
//! PX4 sees quadtune's state as its estimator would report it, with no
//! EKF: position and velocity in NED (x, −y, −z), the attitude quaternion
//! of (φ, −θ, −ψ), the gyro's (p, −q, −r), each plus the sensor noise.

use super::paper::CascadeOut;
use super::Tick;
use crate::config::px4::index;
use crate::kernel::controller::ControlSource;
use crate::kernel::fmath::{acos, asin, o, select, sincos, sqrt};
use crate::kernel::lane::{c, each, Lane, Mask};
use crate::kernel::noise::motion;
use crate::kernel::params::{FlightParams, ATTITUDE, POSITION, RATE, VELOCITY};
use crate::kernel::px4_layout::{
    DGYRO, EFFECT, FLT_EPSILON, GYRO, INT_LIM, I_FACTOR_RATE, LIMITS, MINIMUM_YAW_MARGIN, MIX,
    RATE_MAX, REF, REF_FF, SCALE, THRUST, VELD,
};
use crate::kernel::quat::{self, Quat, Vec3};
use crate::kernel::state::{FlightLanes, FIRMWARE_SLOTS as SLOTS};

/// Slots of `FlightState::firmware`: the velocity integral (NED, m/s²);
/// the velocity derivative's previous input and low-pass state; the
/// attitude setpoint q_d and thrust (body z, normalised, negative up) the
/// position loop holds; the reference model's q_ref and ω_ref; the rate
/// setpoint the attitude loop holds (rad/s, FRD); the rate integral and
/// the yaw torque filter's state; the allocator's shortfall per torque
/// axis (0 when achieved: its saturation flags), the motor outputs it holds (after the thrust model);
/// the gyro filter's delays (two per axis), the D term's filter and its
/// previous raw sample; the setpoint's roll and pitch (NED, for the
/// record); whether the allocator saturated; the torque setpoint held.
pub const VEL_INT: usize = 0;
pub const VEL_PREV: usize = 3;
pub const VEL_DOT: usize = 6;
pub const Q_SP: usize = 9;
pub const THRUST_SP: usize = 13;
pub const Q_REF: usize = 14;
pub const OMEGA_REF: usize = 18;
pub const RATE_SP: usize = 21;
pub const RATE_INT: usize = 24;
pub const YAW_TQ: usize = 27;
pub const SAT: usize = 28;
pub const MOTORS: usize = 31;
pub const GYRO_LPF: usize = 35;
pub const DGYRO_LPF: usize = 41;
pub const GYRO_PREV: usize = 44;
pub const TILT_SP: usize = 47;
pub const SATURATED: usize = 49;
pub const TORQUE: usize = 50;
const _: () = assert!(TORQUE + 3 <= crate::kernel::state::OVERSHOOT);

const XY_P: usize = index("MPC_XY_P");
const Z_P: usize = index("MPC_Z_P");
const XY_VEL_P: usize = index("MPC_XY_VEL_P_ACC");
const Z_VEL_P: usize = index("MPC_Z_VEL_P_ACC");
const ROLL_P: usize = index("MC_ROLL_P");
/// MC_ROLLRATE_P; each axis's P, I, D, FF follow, pitch and yaw after.
const ROLLRATE_P: usize = index("MC_ROLLRATE_P");
const ROLLRATE_K: usize = index("MC_ROLLRATE_K");

/// Gain `i` of the particle (`config::px4::PARAMS` order).
#[inline(always)]
fn gain<L: Lane, P: ControlSource<L>>(fp: &FlightParams, ctl: &P, i: usize) -> L {
    ctl.firmware(fp, i / 4)[i % 4]
}

#[inline(always)]
fn clamp<L: Lane>(v: L, lo: L, hi: L) -> L {
    v.max(lo).min(hi)
}

/// VehicleAngularVelocity's filters on one raw gyro sample (FRD, rad/s),
/// every base tick: the D term's input, the raw sample's difference times
/// the sensor rate through IMU_DGYRO_CUTOFF's AlphaFilter; the rate,
/// the raw sample through IMU_GYRO_CUTOFF's LowPassFilter2p. On the first
/// tick the filters are reset to the sample (the derivative to 0).
#[inline(always)]
fn gyro_filters<L: Lane>(
    fp: &FlightParams,
    s: &mut [L; SLOTS],
    raw: &Vec3<L>,
    first: bool,
) -> (Vec3<L>, Vec3<L>) {
    let [b0, b1, a1, a2] = fp.px4[GYRO];
    let [share, rate_hz, inv_bsum, _] = fp.px4[DGYRO];
    let mut rate = [c(0.0); 3];
    let mut accel = [c(0.0); 3];
    for i in 0..3 {
        if first {
            let d = raw[i] * c(inv_bsum);
            s[GYRO_LPF + 2 * i] = d;
            s[GYRO_LPF + 2 * i + 1] = d;
            s[GYRO_PREV + i] = raw[i];
            s[DGYRO_LPF + i] = c(0.0);
        }
        let diff = o(raw[i] - s[GYRO_PREV + i]) * c(rate_hz);
        s[GYRO_PREV + i] = raw[i];
        let y = s[DGYRO_LPF + i];
        let y = y + c::<L>(share) * o(diff - y);
        s[DGYRO_LPF + i] = y;
        accel[i] = y;
        let (d1, d2) = (s[GYRO_LPF + 2 * i], s[GYRO_LPF + 2 * i + 1]);
        let d0 = o(raw[i] - d1 * c(a1)) - d2 * c(a2);
        rate[i] = o(d0 * c(b0) + d1 * c(b1)) + d2 * c(b0);
        s[GYRO_LPF + 2 * i + 1] = d1;
        s[GYRO_LPF + 2 * i] = d0;
    }
    (rate, accel)
}

/// BlockDerivative of the velocity (MPC_VELD_LP's BlockLowPass on its
/// difference over the loop's dt); 0 on the first call.
#[inline(always)]
fn velocity_derivative<L: Lane>(
    fp: &FlightParams,
    s: &mut [L; SLOTS],
    vel: &Vec3<L>,
    first: bool,
) -> Vec3<L> {
    let [a, keep, inv_dt, _] = fp.px4[VELD];
    each(|i| {
        let y = if first {
            c(0.0)
        } else {
            let d = o(vel[i] - s[VEL_PREV + i]) * c(inv_dt);
            c::<L>(a) * d + c::<L>(keep) * s[VEL_DOT + i]
        };
        s[VEL_PREV + i] = vel[i];
        s[VEL_DOT + i] = y;
        y
    })
}

/// ControlMath::limitTilt of a unit body z against world z (0, 0, 1).
#[inline(always)]
fn limit_tilt<L: Lane>(body: &Vec3<L>, max_angle: f32) -> Vec3<L> {
    let dot = body[2];
    let angle = acos(dot).min(c(max_angle));
    let tiny = o(body[0] * body[0] + body[1] * body[1]).lt(c(FLT_EPSILON));
    // The rejection (x, y, z − dot·1) = (x, y, 0); parallel: x set to 1.
    let rx = select(body[0], c(1.0), tiny);
    let n = sqrt(o(rx * rx + body[1] * body[1]));
    let (sin, cos) = sincos(angle);
    [sin * (rx / n), sin * (body[1] / n), cos]
}

/// ControlMath::thrustToAttitude: q_d whose body z is −thrust and whose
/// heading is `yaw` (bodyzToAttitude), and the collective −|thrust|; also
/// for the record the roll and pitch (NED) of the commanded thrust
/// direction seen from the vehicle's heading `yaw_now` (the paper
/// cascade's φ_d, θ_d are in the vehicle's heading too).
#[inline(always)]
fn thrust_to_attitude<L: Lane>(thr: &Vec3<L>, yaw: f32, yaw_now: L) -> (Quat<L>, L, [L; 2]) {
    let mut bz = [-thr[0], -thr[1], -thr[2]];
    let zero = quat::dot3(&bz, &bz).lt(c(FLT_EPSILON));
    bz[2] = select(bz[2], c(1.0), zero);
    let bz = quat::normalized3(&bz);
    let (sy, cy) = sincos(c::<L>(yaw));
    // y_C × body_z for y_C = (−sin ψ, cos ψ, 0).
    let mut bx = [cy * bz[2], sy * bz[2], -(sy * bz[1]) - cy * bz[0]];
    let inverted = bz[2].lt(c(0.0));
    bx = each(|i| select(bx[i], -bx[i], inverted));
    let level = bz[2].abs().lt(c(0.000_001));
    bx = [
        select(bx[0], c(0.0), level),
        select(bx[1], c(0.0), level),
        select(bx[2], c(1.0), level),
    ];
    let bx = quat::normalized3(&bx);
    let by = quat::cross(&bz, &bx);
    let q = quat::from_columns(&bx, &by, &bz);
    let collective = -sqrt(quat::dot3(thr, thr));
    // Body z seen from the vehicle's heading: (cos φ sin θ, −sin φ, ·).
    let (sn, cn) = sincos(yaw_now);
    let fwd = bz[0] * cn + bz[1] * sn;
    let side = bz[1] * cn - bz[0] * sn;
    let roll = asin(-side);
    let pitch = asin(fwd / sqrt(c::<L>(1.0) - side * side));
    (q, collective, [roll, pitch])
}

/// PositionControl::_positionControl, _velocityControl and
/// _accelerationControl (Offboard position setpoints: no velocity or
/// acceleration feed-forward; or, at the velocity level, a velocity
/// setpoint alone: no position, the same limits), then the attitude
/// setpoint.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn position_loop<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    bad: &mut L::M,
    pos: &Vec3<L>,
    vel: &Vec3<L>,
    setpoint: &[f32; 3],
    yaw_sp: f32,
    yaw_now: L,
    first: bool,
    velocity: bool,
) {
    let [vxy_max, vz_up, vz_dn, tilt_max] = fp.px4[LIMITS];
    let [thr_min, thr_max, hover, margin] = fp.px4[THRUST];
    let decouple = fp.px4[VELD][3] != 0.0;
    let dt = fp.dt_pos;
    let g = fp.px4[REF_FF][3];
    let vel_dot = velocity_derivative(fp, s, vel, first);
    let kp = [gain(fp, ctl, XY_P), gain(fp, ctl, XY_P), gain(fp, ctl, Z_P)];
    let vp = [
        gain(fp, ctl, XY_VEL_P),
        gain(fp, ctl, XY_VEL_P),
        gain(fp, ctl, Z_VEL_P),
    ];
    let vi = [
        gain(fp, ctl, XY_VEL_P + 1),
        gain(fp, ctl, XY_VEL_P + 1),
        gain(fp, ctl, Z_VEL_P + 1),
    ];
    let vd = [
        gain(fp, ctl, XY_VEL_P + 2),
        gain(fp, ctl, XY_VEL_P + 2),
        gain(fp, ctl, Z_VEL_P + 2),
    ];
    // Position P, the horizontal speed limited by its norm
    // (constrainXY with no feed-forward), the vertical by its limits.
    let mut vel_sp: Vec3<L> = if velocity {
        each(|i| c(setpoint[i]))
    } else {
        each(|i| (c::<L>(setpoint[i]) - pos[i]) * kp[i])
    };
    let n = sqrt(vel_sp[0] * vel_sp[0] + vel_sp[1] * vel_sp[1]);
    let over = c::<L>(vxy_max).lt(n);
    for v in vel_sp.iter_mut().take(2) {
        *v = select(*v, (*v / n) * c(vxy_max), over);
    }
    vel_sp[2] = clamp(vel_sp[2], c(-vz_up), c(vz_dn));
    // The velocity PID (D on the measured velocity's derivative).
    s[VEL_INT + 2] = clamp(s[VEL_INT + 2], c(-g), c(g));
    let mut err: Vec3<L> = each(|i| vel_sp[i] - vel[i]);
    let acc: Vec3<L> = each(|i| o(err[i] * vp[i] + s[VEL_INT + i]) - vel_dot[i] * vd[i]);
    // Acceleration to a thrust vector: the tilt from the horizontal
    // acceleration against gravity, limited; the collective from the
    // vertical through the hover thrust.
    let z_force = if decouple { c(-g) } else { c::<L>(-g) + acc[2] };
    let body = quat::normalized3(&[-acc[0], -acc[1], -z_force]);
    let body = limit_tilt(&body, tilt_max);
    let thr_ned_z = acc[2] * (c::<L>(hover) / c(g)) - c(hover);
    let collective = (thr_ned_z / body[2]).min(c(-thr_min));
    let mut thr: Vec3<L> = each(|i| body[i] * collective);
    // The vertical anti-windup.
    let low = c::<L>(-thr_min).le(thr[2]) & c::<L>(0.0).le(err[2]);
    let high = thr[2].le(c(-thr_max)) & err[2].le(c(0.0));
    err[2] = select(err[2], c(0.0), low | high);
    // Vertical priority keeping a horizontal margin, then the horizontal
    // thrust within what is left.
    let xy_norm = sqrt(thr[0] * thr[0] + thr[1] * thr[1]);
    let max_sq = c::<L>(thr_max * thr_max);
    let kept = xy_norm.min(c(margin));
    thr[2] = thr[2].max(-sqrt(max_sq - kept * kept));
    let xy_max_sq = max_sq - thr[2] * thr[2];
    let xy_max = select(c(0.0), sqrt(xy_max_sq), c::<L>(0.0).lt(xy_max_sq));
    let cut = xy_max.lt(xy_norm);
    for t in thr.iter_mut().take(2) {
        *t = select(*t, (*t / xy_norm) * xy_max, cut);
    }
    // The horizontal tracking anti-windup (gain 2/P), on the acceleration
    // the limited thrust produces.
    let to_acc = c::<L>(g) / c(hover);
    let produced = [thr[0] * to_acc, thr[1] * to_acc];
    let arw = c::<L>(2.0) / vp[0];
    let limit = (produced[0] * produced[0] + produced[1] * produced[1])
        .lt(acc[0] * acc[0] + acc[1] * acc[1]);
    for i in 0..2 {
        let limited = select(acc[i], produced[i], limit);
        err[i] = err[i] - arw * o(acc[i] - limited);
    }
    for i in 0..3 {
        let e = select(err[i], c(0.0), err[i].non_finite());
        s[VEL_INT + i] = s[VEL_INT + i] + o(e * vi[i]) * c(dt);
    }
    for t in thr {
        *bad = *bad | t.non_finite();
    }
    let (q, collective, tilt) = thrust_to_attitude(&thr, yaw_sp, yaw_now);
    let q = quat::normalized(&q);
    for (i, v) in q.iter().enumerate() {
        s[Q_SP + i] = *v;
    }
    s[THRUST_SP] = collective;
    s[TILT_SP] = tilt[0];
    s[TILT_SP + 1] = tilt[1];
}

fn read_quat<L: Lane>(s: &[L; SLOTS], at: usize) -> Quat<L> {
    [s[at], s[at + 1], s[at + 2], s[at + 3]]
}

fn write_quat<L: Lane>(s: &mut [L; SLOTS], at: usize, q: &Quat<L>) {
    s[at..at + 4].copy_from_slice(q);
}

/// AttitudeControl::setAttitudeSetpoint on a new setpoint (one per
/// position tick, dt apart): the critically damped reference model,
/// propagated exactly in the tangent space of q_ref (no yaw-rate
/// feed-forward: PositionControl's is 0 for a position setpoint), or
/// snapped to the setpoint on the first.
#[inline(always)]
fn reference_model<L: Lane>(fp: &FlightParams, s: &mut [L; SLOTS], first: bool) {
    let q_sp = read_quat(s, Q_SP);
    if first {
        write_quat(s, Q_REF, &q_sp);
        for i in 0..3 {
            s[OMEGA_REF + i] = c(0.0);
        }
        return;
    }
    let [_, b, gamma, delta] = fp.px4[REF];
    let one_minus_a = fp.px4[REF_FF][0];
    let q_ref = read_quat(s, Q_REF);
    let q_err = quat::canonical(&quat::mul(&quat::inversed(&q_ref), &q_sp));
    let omega: Vec3<L> = each(|i| s[OMEGA_REF + i]);
    let e: Vec3<L> = each(|i| c::<L>(2.0) * q_err[i + 1]);
    let dphi: Vec3<L> = each(|i| c::<L>(one_minus_a) * e[i] + c::<L>(b) * omega[i]);
    for i in 0..3 {
        s[OMEGA_REF + i] = c::<L>(gamma) * e[i] + c::<L>(delta) * omega[i];
    }
    let q = quat::normalized(&quat::mul(&q_ref, &quat::from_axis_angle(&dphi)));
    write_quat(s, Q_REF, &q);
}

/// AttitudeControl::update: the reduced (tilt-first) attitude error with
/// the yaw weight, P per axis (yaw's divided by the weight), the
/// reference model's rate feed-forward, the rate limits.
#[inline(always)]
fn attitude_loop<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    q: &Quat<L>,
) {
    let [_, ff_gain, ff_max, _] = fp.px4[REF_FF];
    let [rr_max, pr_max, yr_max, yaw_w] = fp.px4[RATE_MAX];
    let ff = ff_gain > 0.0;
    let q_ref = read_quat(s, Q_REF);
    let qd = if ff { q_ref } else { read_quat(s, Q_SP) };
    let e_z = quat::dcm_z(q);
    let e_z_d = quat::dcm_z(&qd);
    let qd_red = quat::mul(&quat::from_two_vectors(&e_z, &e_z_d), q);
    let dyaw = quat::canonical(&quat::mul(&quat::inversed(&qd_red), &qd));
    let w = clamp(dyaw[0], c(-1.0), c(1.0));
    let z = clamp(dyaw[3], c(-1.0), c(1.0));
    let (_, cw) = sincos(c::<L>(yaw_w) * acos(w));
    let (sz, _) = sincos(c::<L>(yaw_w) * asin(z));
    let qd = quat::mul_yaw(&qd_red, cw, sz);
    let qe = quat::canonical(&quat::mul(&quat::inversed(q), &qd));
    let mut k = [
        gain(fp, ctl, ROLL_P),
        gain(fp, ctl, ROLL_P + 1),
        gain(fp, ctl, ROLL_P + 2),
    ];
    if yaw_w > 1e-4 {
        k[2] = k[2] / c(yaw_w);
    }
    let mut rate: Vec3<L> = each(|i| o(c::<L>(2.0) * qe[i + 1]) * k[i]);
    if ff {
        let omega: Vec3<L> = each(|i| s[OMEGA_REF + i]);
        let w_ff = quat::rotate_inverse(q, &quat::rotate(&q_ref, &omega));
        for i in 0..3 {
            let mut v = c::<L>(ff_gain) * w_ff[i];
            if ff_max > 0.0 {
                v = clamp(v, c(-ff_max), c(ff_max));
            }
            rate[i] = rate[i] + v;
        }
    }
    let lim = [rr_max, pr_max, yr_max];
    for i in 0..3 {
        s[RATE_SP + i] = clamp(rate[i], c(-lim[i]), c(lim[i]));
    }
}

/// computeDesaturationGain: the gain along `v` that brings the outputs
/// furthest out of [0, top] back (k_min + k_max over the saturated ones).
#[inline(always)]
fn desaturation_gain<L: Lane>(v: &[f32; 4], u: &[L; 4], top: f32) -> L {
    let (mut k_min, mut k_max) = (c::<L>(0.0), c::<L>(0.0));
    for i in 0..4 {
        if v[i].abs() < FLT_EPSILON {
            continue;
        }
        let below = u[i].lt(c(0.0));
        let k = -u[i] / c(v[i]);
        k_min = select(k_min, k_min.min(k), below);
        k_max = select(k_max, k_max.max(k), below);
        let above = c::<L>(top).lt(u[i]);
        let k = (c::<L>(top) - u[i]) / c(v[i]);
        k_min = select(k_min, k_min.min(k), above);
        k_max = select(k_max, k_max.max(k), above);
    }
    k_min + k_max
}

/// desaturateActuators: twice along `v` (the second time half way), or
/// not at all when only an increase is allowed and the gain is negative.
#[inline(always)]
fn desaturate<L: Lane>(u: &mut [L; 4], v: &[f32; 4], top: f32, increase_only: bool) {
    let gain = desaturation_gain(v, u, top);
    let mut out: [L; 4] = each(|i| u[i] + gain * c(v[i]));
    let gain2 = c::<L>(0.5) * desaturation_gain(v, &out, top);
    out = each(|i| out[i] + gain2 * c(v[i]));
    let skip = if increase_only {
        gain.lt(c(0.0))
    } else {
        L::M::splat(false)
    };
    *u = each(|i| select(out[i], u[i], skip));
}

/// ControlAllocationSequentialDesaturation with airmode off (MC_AIRMODE
/// 0, the default): roll, pitch and thrust mixed; thrust only lowered,
/// then roll and pitch reduced to unsaturate; yaw added and reduced (with
/// 15 % headroom at the top), thrust lowered again; the outputs clipped to
/// [0, 1]. Then the allocator's status: the control it achieved
/// (scale ⊙ B·u) against the setpoint, each torque axis's shortfall, and
/// whether it saturated (the torque not achieved).
#[inline(always)]
fn allocate<L: Lane>(fp: &FlightParams, c_sp: &[L; 4]) -> ([L; 4], [L; 3], L::M) {
    let col = |j: usize| -> [f32; 4] { each(|i| fp.px4[MIX + i][j]) };
    let mut u: [L; 4] = each(|i| {
        let m = fp.px4[MIX + i];
        o(c::<L>(m[0]) * c_sp[0] + c::<L>(m[1]) * c_sp[1]) + c::<L>(m[3]) * c_sp[3]
    });
    desaturate(&mut u, &col(3), 1.0, true);
    desaturate(&mut u, &col(0), 1.0, false);
    desaturate(&mut u, &col(1), 1.0, false);
    u = each(|i| u[i] + c::<L>(fp.px4[MIX + i][2]) * c_sp[2]);
    desaturate(&mut u, &col(2), 1.0 + MINIMUM_YAW_MARGIN, false);
    desaturate(&mut u, &col(3), 1.0, true);
    let u: [L; 4] = each(|i| clamp(u[i], c(0.0), c(1.0)));
    let miss: [L; 4] = each(|j| {
        let b = fp.px4[EFFECT + j];
        let got = o(
            o(o(c::<L>(b[0]) * u[0] + c::<L>(b[1]) * u[1]) + c::<L>(b[2]) * u[2])
                + c::<L>(b[3]) * u[3],
        );
        c_sp[j] - got * c(fp.px4[SCALE][j])
    });
    let short = c::<L>(1e-6).le(o(miss[0] * miss[0] + miss[1] * miss[1]) + miss[2] * miss[2]);
    // Each axis's shortfall when the torque was not achieved (else 0); the
    // rate loop reads it against ±FLT_EPSILON, as MulticopterRateControl
    // turns unallocated_torque into its saturation flags.
    let flags = each(|i| select(c(0.0), miss[i], short));
    (u, flags, short)
}

/// RateControl::update on the filtered rates, then MulticopterRateControl's
/// yaw torque low-pass, the allocation and the thrust model: the motor
/// outputs held until the next rate tick.
#[inline(always)]
fn rate_loop<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    s: &mut [L; SLOTS],
    bad: &mut L::M,
    rates: &Vec3<L>,
    accel: &Vec3<L>,
) {
    let dt = fp.px4[DGYRO][3];
    let lim = fp.px4[INT_LIM];
    let mut torque = [c(0.0); 3];
    for i in 0..3 {
        let at = ROLLRATE_P + 4 * i;
        let kk = gain(fp, ctl, ROLLRATE_K + i);
        let (p, ig, d) = (
            kk * gain(fp, ctl, at),
            kk * gain(fp, ctl, at + 1),
            kk * gain(fp, ctl, at + 2),
        );
        let ff = gain(fp, ctl, at + 3);
        let sp = s[RATE_SP + i];
        let err = sp - rates[i];
        let int = s[RATE_INT + i];
        torque[i] = o(o(p * err + int) - d * accel[i]) + ff * sp;
        // The integral: not further into a saturation the allocator
        // reported, the I-term factor, kept only when finite.
        let flag = s[SAT + i];
        let e = select(err, err.min(c(0.0)), c::<L>(FLT_EPSILON).lt(flag));
        let e = select(e, e.max(c(0.0)), flag.lt(c(-FLT_EPSILON)));
        let f = e / c(I_FACTOR_RATE);
        let f = (c::<L>(1.0) - f * f).max(c(0.0));
        let next = int + o(o(f * ig) * e) * c(dt);
        let kept = clamp(next, c(-lim[i]), c(lim[i]));
        s[RATE_INT + i] = select(kept, int, next.non_finite());
    }
    let y = s[YAW_TQ];
    let y = y + c::<L>(lim[3]) * o(torque[2] - y);
    s[YAW_TQ] = y;
    torque[2] = y;
    for t in torque {
        *bad = *bad | t.non_finite();
    }
    let c_sp = [torque[0], torque[1], torque[2], s[THRUST_SP]];
    let (u, flags, short) = allocate(fp, &c_sp);
    for i in 0..3 {
        s[SAT + i] = flags[i];
        s[TORQUE + i] = torque[i];
    }
    s[SATURATED] = select(c(0.0), c(1.0), short);
    for i in 0..4 {
        s[MOTORS + i] = crate::kernel::airframe::thrust_model(fp, u[i]);
    }
}

/// An Offboard attitude setpoint (the attitude level: φ = r_x, θ = r_y,
/// ψ = r_ψ in quadtune's frames) with the hover thrust, on the position
/// loop's ticks (the setpoint stream's rate).
#[inline(always)]
fn attitude_setpoint<L: Lane>(fp: &FlightParams, s: &mut [L; SLOTS], r: &[f32; 4]) {
    let q = quat::normalized(&quat::from_euler(c::<L>(r[0]), c(-r[1]), c(-r[3])));
    write_quat(s, Q_SP, &q);
    s[THRUST_SP] = c(-fp.px4[THRUST][2]);
    s[TILT_SP] = c(r[0]);
    s[TILT_SP + 1] = c(-r[1]);
}

/// One base tick of the cascade on what was sensed: the gyro filters, then
/// the position loop on its ticks, the attitude loop on its (the
/// reference model first when the position loop gave a new setpoint), the
/// rate loop and allocation on its; the motors the rate loop holds.
/// Below the position level ([`crate::config::Level`]) the setpoint
/// enters where an Offboard setpoint of that kind would: a velocity
/// setpoint into the position controller, an attitude setpoint with the
/// hover thrust into the attitude loop's reference model, a rate
/// setpoint with the hover thrust straight into the rate loop.
///
/// `state` is the true state in error coordinates, `sensed` what the
/// sensors give of x̃ ỹ z̃ φ θ ψ ż, `r` the raw references x, y, z, ψ
/// (the level's setpoints).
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
    let mut s = st.firmware;
    let mut bad = L::M::splat(false);
    let first = k == 0;
    let gyro = [
        motion(fp, 2, state[9], k),
        -motion(fp, 3, state[10], k),
        -motion(fp, 4, state[11], k),
    ];
    let (rates, accel) = gyro_filters(fp, &mut s, &gyro, first);
    let pos_tick = k % fp.every_pos == 0;
    let level = fp.level;
    if pos_tick && level == ATTITUDE {
        attitude_setpoint(fp, &mut s, r);
    }
    if pos_tick && (level == POSITION || level == VELOCITY) {
        // Through o(): the shader's compiler would cancel r out of
        // setpoint − (r + x̃).
        let pos = [
            o(c::<L>(r[0]) + sensed[0]),
            -o(c::<L>(r[1]) + sensed[1]),
            -o(c::<L>(r[2]) + sensed[2]),
        ];
        let vel = [
            motion(fp, 0, state[6], k),
            -motion(fp, 1, state[7], k),
            -sensed[6],
        ];
        let setpoint = [r[0], -r[1], -r[2]];
        let yaw_now = -sensed[5];
        let velocity = level == VELOCITY;
        let setpoint = if velocity {
            [r[0], -r[1], -r[2]]
        } else {
            setpoint
        };
        position_loop(
            fp, ctl, &mut s, &mut bad, &pos, &vel, &setpoint, -r[3], yaw_now, first, velocity,
        );
    }
    if level == RATE {
        // An Offboard rate setpoint (p, q, r = r_x, r_y, r_ψ, FRD) and
        // the hover thrust; the record's tilt setpoint is the attitude.
        s[RATE_SP] = c(r[0]);
        s[RATE_SP + 1] = c(-r[1]);
        s[RATE_SP + 2] = c(-r[3]);
        s[THRUST_SP] = c(-fp.px4[THRUST][2]);
        s[TILT_SP] = state[3];
        s[TILT_SP + 1] = -state[4];
    } else if k % fp.every_att == 0 {
        let q = quat::from_euler(sensed[3], -sensed[4], -sensed[5]);
        if pos_tick {
            reference_model(fp, &mut s, first);
        }
        attitude_loop(fp, ctl, &mut s, &q);
    }
    if k % fp.every_rate == 0 {
        rate_loop(fp, ctl, &mut s, &mut bad, &rates, &accel);
    }
    let motors = [s[MOTORS], s[MOTORS + 1], s[MOTORS + 2], s[MOTORS + 3]];
    let phi_d = s[TILT_SP];
    let theta_d = -s[TILT_SP + 1];
    let u = [
        theta_d,
        phi_d,
        -s[THRUST_SP],
        s[TORQUE],
        s[TORQUE + 1],
        s[TORQUE + 2],
    ];
    let record = super::record(state, sensed, r[3], u);
    let saturated = c::<L>(0.0).lt(s[SATURATED]);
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
