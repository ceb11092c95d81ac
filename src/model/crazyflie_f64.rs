//! The Crazyflie PID cascade in f64 (docs/design.md §20), written the way
//! the firmware is: a `PidObject` with its update and reset (pid.c,
//! filter.c), the position, velocity, attitude and rate controllers
//! calling it on their ticks, the legacy power distribution with its cap,
//! on the airframe of [`Airframe64`]. It reads the config's `[crazyflie]`
//! through its catalogue, not the kernel's parameter block, and flies
//! without sensor noise.

use super::airframe_f64::Airframe64;
use super::cascade_f64::{add_itae, initial_state64, reference64, Flight64};
use crate::config::crazyflie::{lpf2p, PIDS};
use crate::config::Config;
use nalgebra::Vector4;

/// One PID object (pid.h's PidObject): gains, limits, state.
#[derive(Debug, Clone)]
struct Pid {
    kp: f64,
    ki: f64,
    kd: f64,
    kff: f64,
    i_limit: f64,
    out_limit: f64,
    dt: f64,
    integ: f64,
    prev: f64,
    /// lpf2p's b0, b1, b2, a1, a2 and delay elements, when D is filtered.
    lpf: Option<([f64; 5], [f64; 2])>,
}

fn wrap180(a: f64) -> f64 {
    if a > 180.0 {
        a - 360.0
    } else if a < -180.0 {
        a + 360.0
    } else {
        a
    }
}

impl Pid {
    fn update(&mut self, desired: f64, measured: f64, yaw: bool) -> f64 {
        let mut error = desired - measured;
        let mut delta = -(measured - self.prev);
        if yaw {
            error = wrap180(error);
            delta = wrap180(delta);
        }
        let mut deriv = delta / self.dt;
        if let Some((b, d)) = &mut self.lpf {
            let d0 = deriv - d[0] * b[3] - d[1] * b[4];
            deriv = d0 * b[0] + d[0] * b[1] + d[1] * b[2];
            d[1] = d[0];
            d[0] = d0;
        }
        self.integ = (self.integ + error * self.dt).clamp(-self.i_limit, self.i_limit);
        let mut out = self.kp * error + self.kd * deriv + self.ki * self.integ + self.kff * desired;
        if self.out_limit != 0.0 {
            out = out.clamp(-self.out_limit, self.out_limit);
        }
        self.prev = measured;
        out
    }

    fn reset(&mut self, actual: f64) {
        self.integ = 0.0;
        self.prev = actual;
        if let Some((_, d)) = &mut self.lpf {
            *d = [0.0; 2];
        }
    }
}

/// The firmware's twelve PIDs from the config, in the catalogue's order.
fn pids(cfg: &Config) -> Vec<Pid> {
    let cf = &cfg.crazyflie;
    let every = cfg.controller.every(cfg.sim.dt);
    let (dt_pos, dt_att) = (every[0] as f64 * cfg.sim.dt, every[1] as f64 * cfg.sim.dt);
    PIDS.iter()
        .enumerate()
        .map(|(i, p)| {
            let [kp, ki, kd, kff] = cf.gains(i);
            let pos_side = i < 6;
            let lpf = p.cutoff.map(|c| {
                // lpf2pSetCutoffFreq at the position loop's rate.
                let [b0, b1, a1, a2] = lpf2p(1.0 / dt_pos, cf.get("build", c));
                ([b0, b1, b0, a1, a2], [0.0; 2])
            });
            Pid {
                kp,
                ki,
                kd,
                kff,
                i_limit: cf.get("build", p.i_limit),
                out_limit: cf.output_limit(i),
                dt: if pos_side { dt_pos } else { dt_att },
                integ: 0.0,
                prev: 0.0,
                lpf,
            }
        })
        .collect()
}

/// C's float → integer conversion.
fn to_int(v: f64) -> f64 {
    v.trunc()
}

/// Flies the configured scenario under the Crazyflie cascade in f64.
pub fn fly_crazyflie64(cfg: &Config) -> Flight64 {
    let cf = &cfg.crazyflie;
    let frame = Airframe64::of(cfg);
    let dt = cfg.sim.dt;
    let every = cfg.controller.every(dt);
    let mut pid = pids(cfg);
    let (r_limit, p_limit) = (cf.get("posCtlPid", "rLimit"), cf.get("posCtlPid", "pLimit"));
    let thrust_base = cf.get("posCtlPid", "thrustBase");
    let thrust_min = cf.get("posCtlPid", "thrustMin");
    let idle = cf.get("powerDist", "idleThrust");
    let refs = cfg.reference.axes();
    let n = cfg.steps() as usize;
    let mut s = initial_state64(cfg);
    let mut rotor = frame.hover(cfg.plant.g);
    let mut itae = [0.0f64; 6];
    let mut states = Vec::with_capacity(n + 1);
    let mut commands = Vec::with_capacity(n);
    // attitudeDesired (deg), actuatorThrust, control roll, pitch, yaw.
    let (mut att_d, mut thrust, mut control) = ([0.0f64; 3], 0.0f64, [0.0f64; 3]);
    let deg = 180.0 / std::f64::consts::PI;
    for k in 0..n {
        let t = k as f64 * dt;
        let a = s.to_array();
        states.push(a);
        let r: Vec<f64> = refs.iter().map(|x| reference64(x, t)).collect();
        let (roll, pitch, yaw) = (a[3] * deg, -a[4] * deg, a[5] * deg);
        let gyro = [a[9] * deg, a[10] * deg, a[11] * deg];
        let reinitialize = |pid: &mut Vec<Pid>, att_d: &mut [f64; 3]| {
            let actual = [
                a[0], a[1], a[2], 0.0, 0.0, 0.0, roll, pitch, yaw, 0.0, 0.0, 0.0,
            ];
            for (p, v) in pid.iter_mut().zip(actual) {
                p.reset(v);
            }
            att_d[0] = roll;
            att_d[1] = pitch;
        };
        if k == 0 {
            reinitialize(&mut pid, &mut att_d);
        }
        let (pos_tick, att_tick) = (k % every[0] as usize == 0, k % every[1] as usize == 0);
        if att_tick {
            att_d[2] = wrap180(r[3] * deg);
        }
        if pos_tick {
            let (sy, cy) = (yaw / deg).sin_cos();
            let body = |x: f64, y: f64| (x * cy + y * sy, -x * sy + y * cy);
            let (set_bx, set_by) = body(r[0], r[1]);
            let (bx, by) = body(a[0], a[1]);
            let vx_set = pid[0].update(set_bx, bx, false);
            let vy_set = pid[1].update(set_by, by, false);
            let vz_set = pid[2].update(r[2], a[2], false);
            let (bvx, bvy) = body(a[6], a[7]);
            att_d[1] = (-pid[3].update(vx_set, bvx, false)).clamp(-p_limit, p_limit);
            att_d[0] = (-pid[4].update(vy_set, bvy, false)).clamp(-r_limit, r_limit);
            let raw = pid[5].update(vz_set, a[8], false);
            thrust = (raw * 1000.0 + thrust_base)
                .max(thrust_min)
                .clamp(0.0, 65535.0);
        }
        if att_tick {
            let rate_d = [
                pid[6].update(att_d[0], roll, false),
                pid[7].update(att_d[1], pitch, false),
                pid[8].update(att_d[2], yaw, true),
            ];
            let measured = [gyro[0], -gyro[1], gyro[2]];
            let mut out = [0.0; 3];
            for i in 0..3 {
                let v = pid[9 + i].update(rate_d[i], measured[i], false);
                out[i] = to_int(v.clamp(-32767.0, 32767.0));
            }
            control = [out[0], out[1], -out[2]];
        }
        if thrust == 0.0 {
            control = [0.0; 3];
            reinitialize(&mut pid, &mut att_d);
            att_d[2] = yaw;
        }
        // powerDistributionLegacy, then powerDistributionCap.
        let (rr, pp, yy) = (
            to_int(control[0] / 2.0),
            to_int(control[1] / 2.0),
            control[2],
        );
        let m = [
            to_int(thrust - rr + pp + yy),
            to_int(thrust - rr - pp - yy),
            to_int(thrust + rr - pp + yy),
            to_int(thrust + rr + pp - yy),
        ];
        let high = m.iter().fold(0.0f64, |h, v| h.max(*v));
        let reduction = (high - 65535.0).max(0.0);
        let cmd = Vector4::from(m.map(|v| (v - reduction).max(idle)));
        commands.push([cmd[0], cmd[1], cmd[2], cmd[3]]);
        s = frame.step(cfg, &s, &mut rotor, &frame.motors.target(&cmd), t);
        let (phi_d, theta_d) = (att_d[0] / deg, -att_d[1] / deg);
        add_itae(&mut itae, t * dt, &r, &a, phi_d, theta_d);
    }
    states.push(s.to_array());
    Flight64 {
        states,
        itae,
        commands,
    }
}
