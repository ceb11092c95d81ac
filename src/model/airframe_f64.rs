//! The airframe path in f64 (docs/design.md §19): the vehicle's rotors
//! allocated with nalgebra's inverse of the firmware's allocation matrix,
//! the motor command of its type, the up/down lag solved exactly, the
//! rigid body of [`Plant64`], and the paper cascade with each loop at its
//! own rate holding its output. Written from the config's [`Vehicle`], not
//! from the kernel's lines.

use super::cascade_f64::{add_itae, impulse64, initial_state64, reference64, wind64, Flight64};
use super::plant_f64::Plant64;
use crate::config::{Config, MotorModel, Vehicle};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// B of a rotor set: (T, τφ, τθ, τψ) = B·f, thrust along +z at (x, y).
fn allocation64(rotors: &[[f64; 3]; 4], kappa: f64) -> Matrix4<f64> {
    Matrix4::from_fn(|row, i| {
        let r = rotors[i];
        match row {
            0 => 1.0,
            1 => r[1],
            2 => -r[0],
            _ => r[2] * kappa,
        }
    })
}

/// The vehicle's actuation in f64: demand → command → the output it
/// settles at, and the thrust of an output.
pub(super) struct Motors64 {
    v: Vehicle,
    mix: Matrix4<f64>,
    effect: Matrix4<f64>,
}

/// An airframe in f64: its motors, its rigid body before and after the
/// payload, and its rotors' lag shares up and down over one step.
pub(super) struct Airframe64 {
    pub motors: Motors64,
    unloaded: Plant64,
    loaded: Plant64,
    up: f64,
    down: f64,
}

impl Airframe64 {
    pub fn of(cfg: &Config) -> Airframe64 {
        let v = cfg.vehicle();
        let body = |delta: f64, scale_j: bool| {
            let j = if scale_j { 1.0 + delta } else { 1.0 };
            Plant64 {
                g: cfg.plant.g,
                mass: v.mass * (1.0 + delta),
                inertia: Matrix3::from_diagonal(&Vector3::from(v.inertia)) * j,
                ma: Matrix4::identity(),
                ma_inv: Matrix4::identity(),
                omega_max_sq: 0.0,
                drag: cfg.plant.drag_coeff_translational,
                motor_tau: 0.0,
            }
        };
        let share = |tau: f64| Vehicle::lag_share(tau, cfg.sim.dt);
        Airframe64 {
            unloaded: body(0.0, false),
            loaded: body(cfg.payload.delta, cfg.payload.scale_inertia),
            up: share(v.tau_up),
            down: share(v.tau_down),
            motors: Motors64 {
                mix: allocation64(&v.nominal_rotors, v.nominal_yaw_moment)
                    .try_inverse()
                    .expect("validated layout"),
                effect: allocation64(&v.rotors, v.yaw_moment),
                v,
            },
        }
    }

    /// The rotors where the true vehicle hovers.
    pub fn hover(&self, g: f64) -> Vector4<f64> {
        Vector4::from(self.motors.v.hover_rotors(g))
    }

    /// One step: the rotors lag toward `target` (exactly, the target held),
    /// then the rigid body flies dt with their thrusts held.
    pub fn step(
        &self,
        cfg: &Config,
        s: &super::plant_f64::State64,
        rotor: &mut Vector4<f64>,
        target: &Vector4<f64>,
        t: f64,
    ) -> super::plant_f64::State64 {
        for i in 0..4 {
            let sh = if rotor[i] < target[i] {
                self.up
            } else {
                self.down
            };
            rotor[i] += sh * (target[i] - rotor[i]);
        }
        let body = if cfg.payload.delta != 0.0 && t >= cfg.payload.at {
            &self.loaded
        } else {
            &self.unloaded
        };
        body.rk4(
            s,
            &(self.motors.applied(rotor) + impulse64(cfg, t)),
            &wind64(&cfg.wind, t),
            cfg.sim.dt,
        )
    }
}

impl Motors64 {
    fn command(&self, u: &Vector4<f64>) -> Vector4<f64> {
        let demand = self.mix * u;
        let v = &self.v;
        match v.model {
            MotorModel::OmegaSquared => {
                demand.map(|f| (f * v.command_per_newton).clamp(0.0, v.command_max))
            }
            MotorModel::ThrustLinear => {
                let raw = demand.map(|f| (f.max(0.0) * v.command_per_newton).floor());
                let excess = (raw.max() - v.command_max).max(0.0);
                raw.map(|c| (c - excess).max(0.0))
            }
            MotorModel::Normalised => demand.map(|f| {
                let t = (f * v.command_per_newton).clamp(0.0, 1.0);
                let fac = v.thrust_curve;
                if fac == 0.0 {
                    t
                } else {
                    // (1 − f)·u + f·u² = t, the positive root.
                    let a = 1.0 - fac;
                    (((a * a + 4.0 * fac * t).sqrt() - a) / (2.0 * fac)).clamp(0.0, 1.0)
                }
            }),
        }
    }

    pub fn target(&self, cmd: &Vector4<f64>) -> Vector4<f64> {
        let v = &self.v;
        match v.model {
            MotorModel::OmegaSquared => cmd.map(f64::sqrt),
            MotorModel::ThrustLinear => *cmd,
            MotorModel::Normalised => cmd.map(|u| v.rotor_min + v.rotor_span * u),
        }
    }

    fn applied(&self, rotor: &Vector4<f64>) -> Vector4<f64> {
        self.effect * rotor.map(|r| self.v.thrust(r))
    }
}

/// Flies the configured scenario on its airframe path under the PID
/// cascade in f64 (no sensor noise).
pub fn fly_pid64_airframe(cfg: &Config) -> Flight64 {
    let v = cfg.vehicle();
    let frame = Airframe64::of(cfg);
    let dt = cfg.sim.dt;
    let every = cfg.controller.every(dt);
    let (dt_pos, dt_att) = (every[0] as f64 * dt, every[1] as f64 * dt);
    let n = cfg.steps() as usize;
    let nf = cfg.pid.derivative_filter;
    let alpha = if cfg.reference.prefilter_tau > 0.0 {
        (dt / cfg.reference.prefilter_tau).min(1.0)
    } else {
        1.0
    };
    let g = cfg.pid.channels();
    let refs = cfg.reference.axes();
    let mut s = initial_state64(cfg);
    let mut pref = cfg.reference.initial;
    let mut rotor = frame.hover(cfg.plant.g);
    let (mut integ, mut filt, mut itae) = ([0.0f64; 6], [0.0f64; 6], [0.0f64; 6]);
    let mut hold = [0.0f64; 6];
    let mut states = Vec::with_capacity(n + 1);
    let mut commands = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let a = s.to_array();
        states.push(a);
        let raw: Vec<f64> = refs.iter().map(|r| reference64(r, t)).collect();
        for i in 0..4 {
            pref[i] += alpha * (raw[i] - pref[i]);
        }
        let pd = |c: usize, e: f64, de: f64| g[c].kp * e + g[c].ki * integ[c] + g[c].kd * de;
        let (pos, att) = (k % every[0] as usize == 0, k % every[1] as usize == 0);
        let mut e = [0.0; 6];
        let mut de = [0.0; 6];
        e[0] = pref[0] - a[0];
        de[0] = nf * (e[0] - filt[0]);
        e[1] = pref[1] - a[1];
        de[1] = nf * (e[1] - filt[1]);
        e[2] = pref[2] - a[2];
        de[2] = -a[8];
        if pos {
            for c in 0..3 {
                hold[c] = pd(c, e[c], de[c]);
            }
        }
        let (theta_d, phi_d) = (hold[0], hold[1]);
        e[3] = phi_d - a[3];
        e[4] = theta_d - a[4];
        e[5] = pref[3] - a[5];
        for c in 3..6 {
            de[c] = nf * (e[c] - filt[c]);
        }
        if att {
            for c in 3..6 {
                hold[c] = pd(c, e[c], de[c]);
            }
        }
        let u = Vector4::new(
            v.nominal_mass * cfg.plant.g + hold[2],
            hold[3],
            hold[4],
            hold[5],
        );
        let cmd = frame.motors.command(&u);
        commands.push([cmd[0], cmd[1], cmd[2], cmd[3]]);
        let target = frame.motors.target(&cmd);
        s = frame.step(cfg, &s, &mut rotor, &target, t);
        if pos {
            for c in 0..3 {
                integ[c] += dt_pos * e[c];
                filt[c] += dt_pos * de[c];
            }
        }
        if att {
            for c in 3..6 {
                integ[c] += dt_att * e[c];
                filt[c] += dt_att * de[c];
            }
        }
        add_itae(&mut itae, t * dt, &raw, &a, phi_d, theta_d);
    }
    states.push(s.to_array());
    Flight64 {
        states,
        itae,
        commands,
    }
}
