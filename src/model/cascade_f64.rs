//! The paper's PID cascade flown on the f64 plant: a straightforward second
//! implementation of docs/design.md §2 (same discretisation as the kernel, written
//! plainly in f64), used to bound the f32 kernel's error.

use super::plant_f64::{Plant64, State64};
use crate::config::{AxisReference, Config, WindConfig};
use nalgebra::{Vector3, Vector4};

/// r(t) of one reference channel (see `config::AxisReference`).
pub fn reference64(r: &AxisReference, t: f64) -> f64 {
    let h = if t >= r.step_at { 1.0 } else { 0.0 };
    r.offset
        + r.step * h
        + r.ramp * (t - r.ramp_at).max(0.0)
        + r.amplitude * (r.omega * t + r.phase).sin()
}

/// Analytic rate ṙ(t) of one reference channel (the step's impulse excluded).
pub fn reference_rate64(r: &AxisReference, t: f64) -> f64 {
    let ramp = if t >= r.ramp_at { r.ramp } else { 0.0 };
    ramp + r.amplitude * r.omega * (r.omega * t + r.phase).cos()
}

/// The impulse's torque at time t as a U = (0, τx, τy, τz) to add (zero
/// outside its window; see `config::ImpulseConfig`).
pub fn impulse64(cfg: &Config, t: f64) -> Vector4<f64> {
    let i = &cfg.impulse;
    if i.is_on() && t >= i.at && t < i.at + i.length {
        Vector4::new(0.0, i.torque[0], i.torque[1], i.torque[2])
    } else {
        Vector4::zeros()
    }
}

/// w(t), m/s, earth frame: the mean, the 1−cos gust along its (normalised)
/// direction, and the sinusoidal components (see `config::WindConfig`).
pub fn wind64(w: &WindConfig, t: f64) -> Vector3<f64> {
    let mut v = Vector3::from(w.mean);
    let in_gust = t >= w.gust_start && t <= w.gust_start + w.gust_length;
    let dir = Vector3::from(w.gust_direction);
    if in_gust && w.gust_amplitude > 0.0 && dir.norm() > 0.0 {
        let phase = 2.0 * std::f64::consts::PI * (t - w.gust_start) / w.gust_length;
        v += dir.normalize() * (0.5 * w.gust_amplitude * (1.0 - phase.cos()));
    }
    for s in &w.sines {
        v[s.axis.index()] += s.amplitude * (s.omega * t + s.phase).sin();
    }
    v
}

/// The true plant a scenario flies (the controller's allocation inverting
/// the nominal Ma), before and after its payload.
#[derive(Debug, Clone)]
pub struct Plants64 {
    pub unloaded: Plant64,
    pub loaded: Plant64,
}

impl Plants64 {
    pub fn of(cfg: &Config) -> Plants64 {
        let unloaded = Plant64::controlled(&cfg.plant, &cfg.plant.true_plant(&cfg.truth));
        let loaded = unloaded.with_payload(cfg.payload.delta, cfg.payload.scale_inertia);
        Plants64 { unloaded, loaded }
    }

    /// The plant at time t (s): loaded from `payload.at` on, when there is a payload.
    pub fn at(&self, cfg: &Config, t: f64) -> &Plant64 {
        if cfg.payload.delta != 0.0 && t >= cfg.payload.at {
            &self.loaded
        } else {
            &self.unloaded
        }
    }
}

/// The configured start: position and ψ, attitude, velocity, body rates.
pub fn initial_state64(cfg: &Config) -> State64 {
    let r = &cfg.reference;
    let (init, att, vel, rates) = (
        r.initial,
        r.initial_attitude,
        r.initial_velocity,
        r.initial_body_rates,
    );
    State64::from_array(&[
        init[0], init[1], init[2], att[0], att[1], init[3], vel[0], vel[1], vel[2], rates[0],
        rates[1], rates[2],
    ])
}

/// One step's ITAE terms, left rule (`t_dt` = t·dt): x, y, z, ψ against
/// the raw references, φ and θ against the outer loops' commands.
pub fn add_itae(
    itae: &mut [f64; 6],
    t_dt: f64,
    raw: &[f64],
    a: &[f64; 12],
    phi_d: f64,
    theta_d: f64,
) {
    let err = [
        raw[0] - a[0],
        raw[1] - a[1],
        raw[2] - a[2],
        phi_d - a[3],
        theta_d - a[4],
        raw[3] - a[5],
    ];
    for c in 0..6 {
        itae[c] += t_dt * err[c].abs();
    }
}

/// Result of an f64 PID flight.
#[derive(Debug, Clone)]
pub struct Flight64 {
    /// State at the start of every step, and the final state.
    pub states: Vec<[f64; 12]>,
    /// ITAE per channel x y z φ θ ψ.
    pub itae: [f64; 6],
    /// The firmware's motor commands of every step, in the airframe's
    /// command units (the airframe path's cascades; empty on the paper's
    /// plant): what a flight log records.
    pub commands: Vec<[f64; 4]>,
}

/// Flies the configured scenario under the PID cascade in f64, without
/// sensor noise (for a config with noise, see [`fly_pid64_with_noise`]).
pub fn fly_pid64(cfg: &Config) -> Flight64 {
    fly_pid64_with_noise(cfg, &|_, _| 0.0)
}

/// Flies the configured scenario with sensor noise: `noise(step, channel)`
/// is the unit sample of channel x, y, z, φ, θ, ψ, ż (0–6) at that step,
/// scaled here by the config's σ. The model takes the samples from outside
/// so that it is fed the same values as the kernel without sharing its code.
pub fn fly_pid64_with_noise(cfg: &Config, noise: &dyn Fn(u32, usize) -> f64) -> Flight64 {
    let sigma = cfg.noise.sigma.as_array();
    let plants = Plants64::of(cfg);
    let dt = cfg.sim.dt;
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
    // With motor lag the rotors are states, starting at the true hover speed.
    let mut rotor = Vector4::from_element(plants.unloaded.hover_speed());
    let mut integ = [0.0f64; 6];
    let mut filt = [0.0f64; 6];
    let mut itae = [0.0f64; 6];
    let mut states = Vec::with_capacity(n + 1);
    for k in 0..n {
        let t = k as f64 * dt;
        let a = s.to_array();
        states.push(a);
        let raw: Vec<f64> = refs.iter().map(|r| reference64(r, t)).collect();
        for i in 0..4 {
            pref[i] += alpha * (raw[i] - pref[i]);
        }
        let pd = |c: usize, e: f64, de: f64, integ: &[f64; 6]| {
            g[c].kp * e + g[c].ki * integ[c] + g[c].kd * de
        };
        // The measured x y z φ θ ψ and ż.
        let at = [0, 1, 2, 3, 4, 5, 8];
        let m: Vec<f64> = (0..7)
            .map(|ch| a[at[ch]] + sigma[ch] * noise(k as u32, ch))
            .collect();
        let mut e = [0.0; 6];
        let mut de = [0.0; 6];
        e[0] = pref[0] - m[0];
        de[0] = nf * (e[0] - filt[0]);
        let theta_d = pd(0, e[0], de[0], &integ);
        e[1] = pref[1] - m[1];
        de[1] = nf * (e[1] - filt[1]);
        let phi_d = pd(1, e[1], de[1], &integ);
        e[2] = pref[2] - m[2];
        de[2] = -m[6];
        let thrust = cfg.plant.mass * cfg.plant.g + pd(2, e[2], de[2], &integ);
        e[3] = phi_d - m[3];
        de[3] = nf * (e[3] - filt[3]);
        e[4] = theta_d - m[4];
        de[4] = nf * (e[4] - filt[4]);
        e[5] = pref[3] - m[5];
        de[5] = nf * (e[5] - filt[5]);
        let u = Vector4::new(
            thrust,
            pd(3, e[3], de[3], &integ),
            pd(4, e[4], de[4], &integ),
            pd(5, e[5], de[5], &integ),
        );
        let plant = plants.at(cfg, t);
        let wind = wind64(&cfg.wind, t);
        if plant.motor_tau > 0.0 {
            let w_cmd = plant.commanded_omega_sq(&u).map(f64::sqrt);
            (s, rotor) = plant.rk4_lag(&s, &rotor, &w_cmd, &wind, &impulse64(cfg, t), dt);
        } else {
            let u = plant.actuate(&u) + impulse64(cfg, t);
            s = plant.rk4(&s, &u, &wind, dt);
        }
        for c in 0..6 {
            integ[c] += dt * e[c];
            filt[c] += dt * nf * (e[c] - filt[c]);
        }
        add_itae(&mut itae, t * dt, &raw, &a, phi_d, theta_d);
    }
    states.push(s.to_array());
    Flight64 {
        states,
        itae,
        commands: Vec::new(),
    }
}
