//! PX4's multicopter cascade in f64 (docs/design.md §21), written the way
//! PX4's modules are: the gyro's filters (VehicleAngularVelocity), the
//! position controller (PositionControl with its BlockDerivative), the
//! attitude controller with its reference model (AttitudeControl), the
//! rate controller (RateControl, MulticopterRateControl's yaw low-pass)
//! and the sequential-desaturation allocator, on the airframe of
//! [`Airframe64`]. Quaternions are nalgebra's; it reads `[px4]` through the
//! catalogue (and its f64 allocation and hover thrust), not the kernel's
//! block, and flies without sensor noise.

use super::airframe_f64::Airframe64;
use super::cascade_f64::{add_itae, initial_state64, reference64, Flight64};
use crate::config::px4::{allocation, alpha, converged_hover_thrust, lowpass2p, Allocation};
use crate::config::{Config, Level};
use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector4};

type Q = Quaternion<f64>;

/// PX4's CONSTANTS_ONE_G.
const ONE_G: f64 = 9.80665;

/// `canonical()`: the sign making the first component above FLT_EPSILON
/// positive.
fn canonical(q: Q) -> Q {
    for v in [q.w, q.i, q.j, q.k] {
        if v.abs() > f32::EPSILON as f64 {
            return if v < 0.0 { -q } else { q };
        }
    }
    q
}

fn dcm_z(q: &Q) -> Vector3<f64> {
    UnitQuaternion::new_unchecked(*q) * Vector3::z()
}

/// The half-way quaternion from `src` to `dst` (not opposite).
fn between(src: &Vector3<f64>, dst: &Vector3<f64>) -> Q {
    let cr = src.cross(dst);
    Q::new(
        src.dot(dst) + (src.norm_squared() * dst.norm_squared()).sqrt(),
        cr.x,
        cr.y,
        cr.z,
    )
    .normalize()
}

/// A second-order Butterworth section (LowPassFilter2p).
#[derive(Clone, Copy)]
struct Lpf2 {
    b: [f64; 4],
    d: [f64; 2],
}

impl Lpf2 {
    fn reset(&mut self, x: f64) {
        let [b0, b1, _, _] = self.b;
        let v = x / (b0 + b1 + b0);
        self.d = [v, v];
    }
    fn apply(&mut self, x: f64) -> f64 {
        let [b0, b1, a1, a2] = self.b;
        let d0 = x - self.d[0] * a1 - self.d[1] * a2;
        let y = d0 * b0 + self.d[0] * b1 + self.d[1] * b0;
        self.d = [d0, self.d[0]];
        y
    }
}

/// ControlAllocationSequentialDesaturation (airmode off).
fn allocate(a: &Allocation, c: &[f64; 4]) -> ([f64; 4], [f64; 3], bool) {
    let col = |j: usize| a.mix.map(|r| r[j]);
    let gain = |v: &[f64; 4], u: &[f64; 4], top: f64| {
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for i in 0..4 {
            if v[i].abs() < f32::EPSILON as f64 {
                continue;
            }
            for bound in [0.0, top] {
                if (bound == 0.0 && u[i] < 0.0) || (bound == top && u[i] > top) {
                    let k = (bound - u[i]) / v[i];
                    lo = lo.min(k);
                    hi = hi.max(k);
                }
            }
        }
        lo + hi
    };
    let desaturate = |u: &mut [f64; 4], v: &[f64; 4], top: f64, increase_only: bool| {
        let k = gain(v, u, top);
        if increase_only && k < 0.0 {
            return;
        }
        for i in 0..4 {
            u[i] += k * v[i];
        }
        let k = 0.5 * gain(v, u, top);
        for i in 0..4 {
            u[i] += k * v[i];
        }
    };
    let mut u: [f64; 4] =
        std::array::from_fn(|i| a.mix[i][0] * c[0] + a.mix[i][1] * c[1] + a.mix[i][3] * c[3]);
    desaturate(&mut u, &col(3), 1.0, true);
    desaturate(&mut u, &col(0), 1.0, false);
    desaturate(&mut u, &col(1), 1.0, false);
    for i in 0..4 {
        u[i] += a.mix[i][2] * c[2];
    }
    desaturate(&mut u, &col(2), 1.15, false);
    desaturate(&mut u, &col(3), 1.0, true);
    let u = u.map(|x| x.clamp(0.0, 1.0));
    let miss: [f64; 4] = std::array::from_fn(|j| {
        c[j] - a.scale[j] * (0..4).map(|i| a.effect[j][i] * u[i]).sum::<f64>()
    });
    let short = miss[0] * miss[0] + miss[1] * miss[1] + miss[2] * miss[2] >= 1e-6;
    let eps = f32::EPSILON as f64;
    let flags = std::array::from_fn(|i| {
        if !short {
            0.0
        } else if miss[i] > eps {
            1.0
        } else if miss[i] < -eps {
            -1.0
        } else {
            0.0
        }
    });
    (u, flags, short)
}

/// Flies the configured scenario under PX4's cascade in f64.
pub fn fly_px4_64(cfg: &Config) -> Flight64 {
    let p = &cfg.px4;
    let get = |n: &str| p.get(n);
    let frame = Airframe64::of(cfg);
    let v = cfg.vehicle();
    let alloc = allocation(&v);
    let dt = cfg.sim.dt;
    let every = cfg.controller.every(dt);
    let (dt_pos, dt_rate) = (every[0] as f64 * dt, every[2] as f64 * dt);
    let hover = converged_hover_thrust(&v, cfg.plant.g, p, &alloc);
    let (thr_min, thr_max) = (get("MPC_THR_MIN").max(10e-4), get("MPC_THR_MAX"));
    let tilt_max = get("MPC_TILTMAX_AIR").to_radians();
    let b = 2.0 * std::f64::consts::PI * get("MPC_VELD_LP") * dt_pos;
    let veld_a = b / (1.0 + b);
    let yaw_w = get("MC_YAW_WEIGHT").clamp(0.0, 1.0);
    let mut k_att = Vector3::new(get("MC_ROLL_P"), get("MC_PITCH_P"), get("MC_YAW_P"));
    if yaw_w > 1e-4 {
        k_att.z /= yaw_w;
    }
    let rate_max = Vector3::new(
        get("MC_ROLLRATE_MAX"),
        get("MC_PITCHRATE_MAX"),
        get("MC_YAWRATE_MAX"),
    )
    .map(f64::to_radians);
    let (ff_gain, ff_max) = (
        get("MC_REF_FF").clamp(0.0, 1.0),
        get("MC_REF_FF_MAX").to_radians(),
    );
    let w_n = get("MC_REF_W_N").max(0.1);
    let axes = ["ROLL", "PITCH", "YAW"];
    let rate_gain = |what: &str| -> [f64; 3] {
        std::array::from_fn(|i| get(&format!("MC_{}RATE_{what}", axes[i])))
    };
    let (kp, ki, kd, kff, kk) = (
        rate_gain("P"),
        rate_gain("I"),
        rate_gain("D"),
        rate_gain("FF"),
        rate_gain("K"),
    );
    let int_lim = [
        get("MC_RR_INT_LIM"),
        get("MC_PR_INT_LIM"),
        get("MC_YR_INT_LIM"),
    ];
    let yaw_alpha = alpha(dt_rate, get("MC_YAW_TQ_CUTOFF"));
    let mut gyro_lpf = [Lpf2 {
        b: lowpass2p(1.0 / dt, get("IMU_GYRO_CUTOFF")),
        d: [0.0; 2],
    }; 3];
    let d_alpha = alpha(dt, get("IMU_DGYRO_CUTOFF"));

    let refs = cfg.reference.axes();
    let n = cfg.steps() as usize;
    let mut s = initial_state64(cfg);
    let mut rotor = frame.hover(cfg.plant.g);
    let mut itae = [0.0f64; 6];
    let mut states = Vec::with_capacity(n + 1);
    let mut commands = Vec::with_capacity(n);
    // Module state.
    let (mut vel_int, mut vel_prev, mut vel_dot) = (
        Vector3::<f64>::zeros(),
        Vector3::<f64>::zeros(),
        Vector3::<f64>::zeros(),
    );
    let (mut q_sp, mut thrust_sp): (Q, f64) = (Q::identity(), 0.0);
    let (mut q_ref, mut w_ref): (Q, Vector3<f64>) = (Q::identity(), Vector3::zeros());
    let (mut rate_sp, mut rate_int): (Vector3<f64>, Vector3<f64>) =
        (Vector3::zeros(), Vector3::zeros());
    let (mut yaw_tq, mut sat) = (0.0f64, [0.0f64; 3]);
    let mut motors = [0.0f64; 4];
    let (mut d_prev, mut d_state): (Vector3<f64>, Vector3<f64>) =
        (Vector3::zeros(), Vector3::zeros());
    let mut tilt_d = [0.0f64; 2];
    for k in 0..n {
        let t = k as f64 * dt;
        let a = s.to_array();
        states.push(a);
        let r: Vec<f64> = refs.iter().map(|x| reference64(x, t)).collect();
        // What PX4 reads, NED and FRD.
        let gyro = Vector3::new(a[9], -a[10], -a[11]);
        if k == 0 {
            for i in 0..3 {
                gyro_lpf[i].reset(gyro[i]);
            }
            d_prev = gyro;
        }
        let diff = (gyro - d_prev) / dt;
        d_prev = gyro;
        d_state += d_alpha * (diff - d_state);
        let rates = Vector3::from_fn(|i, _| gyro_lpf[i].apply(gyro[i]));
        let pos_tick = k % every[0] as usize == 0;
        let level = cfg.reference.level;
        if pos_tick && level == Level::Attitude {
            // An Offboard attitude setpoint with the hover thrust.
            q_sp = *UnitQuaternion::from_euler_angles(r[0], -r[1], -r[3]).quaternion();
            thrust_sp = -hover;
            tilt_d = [r[0], -r[1]];
        }
        if pos_tick && matches!(level, Level::Position | Level::Velocity) {
            let pos = Vector3::new(a[0], -a[1], -a[2]);
            let vel = Vector3::new(a[6], -a[7], -a[8]);
            let sp = Vector3::new(r[0], -r[1], -r[2]);
            if k == 0 {
                vel_dot = Vector3::zeros();
            } else {
                vel_dot = veld_a * (vel - vel_prev) / dt_pos + (1.0 - veld_a) * vel_dot;
            }
            vel_prev = vel;
            let kp_pos = Vector3::new(get("MPC_XY_P"), get("MPC_XY_P"), get("MPC_Z_P"));
            let g3 = |xy: &str, z: &str| Vector3::new(get(xy), get(xy), get(z));
            let vp = g3("MPC_XY_VEL_P_ACC", "MPC_Z_VEL_P_ACC");
            let vi = g3("MPC_XY_VEL_I_ACC", "MPC_Z_VEL_I_ACC");
            let vd = g3("MPC_XY_VEL_D_ACC", "MPC_Z_VEL_D_ACC");
            let mut vel_sp = if level == Level::Velocity {
                sp
            } else {
                (sp - pos).component_mul(&kp_pos)
            };
            let n = vel_sp.xy().norm();
            if n > get("MPC_XY_VEL_MAX") {
                let xy = vel_sp.xy() / n * get("MPC_XY_VEL_MAX");
                vel_sp.x = xy.x;
                vel_sp.y = xy.y;
            }
            vel_sp.z = vel_sp
                .z
                .clamp(-get("MPC_Z_VEL_MAX_UP"), get("MPC_Z_VEL_MAX_DN"));
            vel_int.z = vel_int.z.clamp(-ONE_G, ONE_G);
            let mut err = vel_sp - vel;
            let acc = err.component_mul(&vp) + vel_int - vel_dot.component_mul(&vd);
            let z_force = if get("MPC_ACC_DECOUPLE") != 0.0 {
                -ONE_G
            } else {
                -ONE_G + acc.z
            };
            let mut body = Vector3::new(-acc.x, -acc.y, -z_force).normalize();
            let angle = body.z.clamp(-1.0, 1.0).acos().min(tilt_max);
            let mut rej = Vector3::new(body.x, body.y, 0.0);
            if rej.norm_squared() < f32::EPSILON as f64 {
                rej.x = 1.0;
            }
            body = Vector3::z() * angle.cos() + rej.normalize() * angle.sin();
            let thr_z = acc.z * hover / ONE_G - hover;
            let mut thr = body * (thr_z / body.z).min(-thr_min);
            if (thr.z >= -thr_min && err.z >= 0.0) || (thr.z <= -thr_max && err.z <= 0.0) {
                err.z = 0.0;
            }
            let xy_norm = thr.xy().norm();
            let kept = xy_norm.min(get("MPC_THR_XY_MARG"));
            thr.z = thr.z.max(-(thr_max * thr_max - kept * kept).sqrt());
            let xy_max_sq = thr_max * thr_max - thr.z * thr.z;
            let xy_max = if xy_max_sq > 0.0 {
                xy_max_sq.sqrt()
            } else {
                0.0
            };
            if xy_norm > xy_max {
                thr.x = thr.x / xy_norm * xy_max;
                thr.y = thr.y / xy_norm * xy_max;
            }
            let produced = thr.xy() * (ONE_G / hover);
            let limited = if acc.xy().norm_squared() > produced.norm_squared() {
                produced
            } else {
                acc.xy()
            };
            let arw = 2.0 / vp.x;
            err.x -= arw * (acc.x - limited.x);
            err.y -= arw * (acc.y - limited.y);
            vel_int += err
                .map(|e| if e.is_finite() { e } else { 0.0 })
                .component_mul(&vi)
                * dt_pos;
            // thrustToAttitude.
            let yaw = -r[3];
            let bz = (-thr).normalize();
            let y_c = Vector3::new(-yaw.sin(), yaw.cos(), 0.0);
            let mut bx = y_c.cross(&bz);
            if bz.z < 0.0 {
                bx = -bx;
            }
            let bx = bx.normalize();
            let by = bz.cross(&bx);
            let rot =
                nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
                    bx, by, bz,
                ]));
            q_sp = UnitQuaternion::from_rotation_matrix(&rot)
                .into_inner()
                .normalize();
            thrust_sp = -thr.norm();
            let now = -a[5];
            let fwd = bz.x * now.cos() + bz.y * now.sin();
            let side = bz.y * now.cos() - bz.x * now.sin();
            tilt_d = [(-side).asin(), (fwd / (1.0 - side * side).sqrt()).asin()];
        }
        if level == Level::Rate {
            // An Offboard rate setpoint (FRD) with the hover thrust.
            rate_sp = Vector3::new(r[0], -r[1], -r[3]);
            thrust_sp = -hover;
            tilt_d = [a[3], -a[4]];
        } else if k % every[1] as usize == 0 {
            let q = *UnitQuaternion::from_euler_angles(a[3], -a[4], -a[5]).quaternion();
            if pos_tick {
                if k == 0 {
                    q_ref = q_sp;
                    w_ref = Vector3::zeros();
                } else {
                    let e = 2.0 * canonical(q_ref.try_inverse().unwrap() * q_sp).imag();
                    let wdt = w_n * dt_pos;
                    let emt = (-wdt).exp();
                    let a_ = (1.0 + wdt) * emt;
                    let dphi = (1.0 - a_) * e + dt_pos * emt * w_ref;
                    w_ref = w_n * w_n * dt_pos * emt * e + (1.0 - wdt) * emt * w_ref;
                    let step = UnitQuaternion::from_scaled_axis(dphi).into_inner();
                    q_ref = (q_ref * step).normalize();
                }
            }
            let qd = if ff_gain > 0.0 { q_ref } else { q_sp };
            let qd_red = between(&dcm_z(&q), &dcm_z(&qd)) * q;
            let dyaw = canonical(qd_red.try_inverse().unwrap() * qd);
            let (w, z) = (dyaw.w.clamp(-1.0, 1.0), dyaw.k.clamp(-1.0, 1.0));
            let qd = qd_red * Q::new((yaw_w * w.acos()).cos(), 0.0, 0.0, (yaw_w * z.asin()).sin());
            let eq = 2.0 * canonical(q.try_inverse().unwrap() * qd).imag();
            let mut rate = eq.component_mul(&k_att);
            if ff_gain > 0.0 {
                let in_world = UnitQuaternion::new_unchecked(q_ref) * w_ref;
                let mut ff = ff_gain * (UnitQuaternion::new_unchecked(q).inverse() * in_world);
                if ff_max > 0.0 {
                    ff = ff.map(|x| x.clamp(-ff_max, ff_max));
                }
                rate += ff;
            }
            rate_sp = Vector3::from_fn(|i, _| rate[i].clamp(-rate_max[i], rate_max[i]));
        }
        if k % every[2] as usize == 0 {
            let mut torque = [0.0f64; 3];
            for i in 0..3 {
                let err = rate_sp[i] - rates[i];
                torque[i] = kk[i] * kp[i] * err + rate_int[i] - kk[i] * kd[i] * d_state[i]
                    + kff[i] * rate_sp[i];
                let mut e = err;
                if sat[i] > 0.0 {
                    e = e.min(0.0);
                }
                if sat[i] < 0.0 {
                    e = e.max(0.0);
                }
                let f = (1.0 - (e / 400f64.to_radians()).powi(2)).max(0.0);
                let next = rate_int[i] + f * kk[i] * ki[i] * e * dt_rate;
                if next.is_finite() {
                    rate_int[i] = next.clamp(-int_lim[i], int_lim[i]);
                }
            }
            yaw_tq += yaw_alpha * (torque[2] - yaw_tq);
            torque[2] = yaw_tq;
            let (u, flags, _) = allocate(&alloc, &[torque[0], torque[1], torque[2], thrust_sp]);
            sat = flags;
            let fac = v.thrust_curve;
            motors = u.map(|t| {
                if fac == 0.0 {
                    t
                } else {
                    let a = 1.0 - fac;
                    (((a * a + 4.0 * fac * t).sqrt() - a) / (2.0 * fac)).clamp(0.0, 1.0)
                }
            });
        }
        let cmd = Vector4::from(motors);
        commands.push([cmd[0], cmd[1], cmd[2], cmd[3]]);
        s = frame.step(cfg, &s, &mut rotor, &frame.motors.target(&cmd), t);
        if level == Level::Position {
            add_itae(&mut itae, t * dt, &r, &a, tilt_d[0], -tilt_d[1]);
        } else {
            // The level's tracked errors (kernel::flight's `tracked`).
            let e = match level {
                Level::Velocity => [a[6] - r[0], a[7] - r[1], a[8] - r[2], a[5] - r[3]],
                Level::Attitude => [a[3] - r[0], a[4] - r[1], a[8], a[5] - r[3]],
                _ => [a[9] - r[0], a[10] - r[1], a[8], a[11] - r[3]],
            };
            let err = [e[0], e[1], e[2], tilt_d[0] - a[3], -tilt_d[1] - a[4], e[3]];
            for c in 0..6 {
                itae[c] += t * dt * err[c].abs();
            }
        }
    }
    states.push(s.to_array());
    Flight64 {
        states,
        itae,
        commands,
    }
}
