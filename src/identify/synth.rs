//! A flight log of a simulated vehicle whose truth is known
//! (`quadtune synth-log`; docs/identify.md, "Trying it"): the f64 model
//! (`crate::model`) flies the airframe's firmware cascade through an
//! exciting flight — sines on x, y, z and ψ at different frequencies and
//! steps half-way — and its states and motor commands are written as a
//! logger would: motors and gyro at the log rate, attitude, position and
//! velocity slower, each with sensor noise, the gyro with a bias, the
//! motor column `delay` samples ahead of what the rotors received (an
//! input delay), jittered timestamps and one dropout.

use super::log::{FlightLog, Stream};
use super::track::quaternion;
use crate::config::{AxisReference, Config, Level};
use anyhow::{bail, Result};

#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// Flight length, s.
    pub seconds: f64,
    /// Motors and gyro, Hz.
    pub log_rate: f64,
    /// Attitude, position and velocity, Hz.
    pub state_rate: f64,
    /// Input delay, in log samples.
    pub delay: u32,
    pub gyro_bias: [f64; 3],
    /// σ of the gyro (rad/s), attitude (rad), position (m), velocity (m/s).
    pub noise: [f64; 4],
    /// A dropout (start, length), s, in every stream.
    pub dropout: Option<(f64, f64)>,
    /// Timestamp jitter, as a fraction of the interval (uniform ±).
    pub jitter: f64,
    pub seed: u64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            seconds: 16.0,
            log_rate: 250.0,
            state_rate: 50.0,
            delay: 1,
            gyro_bias: [0.01, -0.008, 0.005],
            noise: [0.005, 0.002, 0.005, 0.01],
            dropout: Some((9.0, 0.2)),
            jitter: 0.1,
            seed: 35,
        }
    }
}

fn sine(
    offset: f64,
    amplitude: f64,
    omega: f64,
    phase: f64,
    step: f64,
    step_at: f64,
) -> AxisReference {
    AxisReference {
        offset,
        step,
        step_at,
        amplitude,
        omega,
        phase,
        ..AxisReference::default()
    }
}

/// The flight the vehicle flies (exciting every axis), on `cfg`'s vehicle.
pub fn flight_config(cfg: &Config, seconds: f64) -> Config {
    let mut c = cfg.clone();
    let half = 0.5 * seconds;
    c.reference.level = Level::Position;
    c.reference.initial = [0.0, 0.0, 1.0, 0.0];
    c.reference.x = sine(0.0, 0.08, 7.0, 0.0, 0.3, half);
    c.reference.y = sine(0.0, 0.08, 9.5, 1.0, -0.3, half);
    c.reference.z = sine(1.0, 0.15, 6.0, 0.5, 0.3, half);
    c.reference.psi = sine(0.0, 0.3, 4.0, 0.0, 0.4, half);
    c.sim.horizon = seconds;
    let defaults = Config::default();
    c.impulse = defaults.impulse;
    c.noise = defaults.noise;
    c.wind = defaults.wind;
    c.payload.delta = 0.0;
    c
}

/// Gaussian-ish noise: the sum of three uniforms, scaled to σ.
fn noise(seed: u64, stream: u64, k: u64, i: u64, sigma: f64) -> f64 {
    if sigma == 0.0 {
        return 0.0;
    }
    let u: f64 = (0..3)
        .map(|j| crate::rng::uniform(seed, stream, k, i, j) - 0.5)
        .sum();
    sigma * 2.0 * u
}

/// PX4's cascade can also fly rate setpoints: the system-identification
/// manoeuvre (sines on p, q, r faster than the attitude loop's bandwidth,
/// the collective held at hover), which separates the motor lag from the
/// input delay. Flown after the position flight, with a gap between.
pub fn rate_config(cfg: &Config, seconds: f64) -> Config {
    let mut c = flight_config(cfg, seconds);
    c.reference.level = Level::Rate;
    c.reference.x = sine(0.0, 1.0, 25.0, 0.0, 0.0, 0.0);
    c.reference.y = sine(0.0, 1.0, 33.0, 1.0, 0.0, 0.0);
    c.reference.z = AxisReference::default();
    c.reference.psi = sine(0.0, 0.5, 15.0, 0.0, 0.0, 0.0);
    c
}

pub fn synthesize(cfg: &Config, opts: &SynthOptions) -> Result<FlightLog> {
    if cfg.airframe.is_none() {
        bail!("synth-log flies an airframe's firmware cascade: name one with --airframe");
    }
    let mut log = FlightLog {
        origin: format!(
            "synthetic flight of {}",
            cfg.airframe.as_ref().map_or("", |a| a.name.as_str())
        ),
        motors: Stream::named("motors"),
        gyro: Stream::named("gyro"),
        attitude: Stream::named("attitude"),
        position: Stream::named("position"),
        velocity: Stream::named("velocity"),
        notes: Vec::new(),
    };
    if cfg.controller.cascade == crate::config::Cascade::Px4 {
        let half = 0.5 * opts.seconds;
        let first = flight_config(cfg, half);
        log_flight(&first, opts, 0.0, 0, &mut log)?;
        log_flight(&rate_config(cfg, half), opts, half + 0.5, 1, &mut log)?;
    } else {
        log_flight(&flight_config(cfg, opts.seconds), opts, 0.0, 0, &mut log)?;
    }
    Ok(log)
}

/// Flies `c` in f64 and logs it from time `t_start` on.
fn log_flight(
    c: &Config,
    opts: &SynthOptions,
    t_start: f64,
    part: u64,
    log: &mut FlightLog,
) -> Result<()> {
    let flight = crate::model::fly_pid(c);
    if flight.commands.is_empty() {
        bail!("this airframe flies no firmware cascade whose motor commands could be logged");
    }
    let dt = c.sim.dt;
    let every = ((1.0 / (opts.log_rate * dt)).round() as usize).max(1);
    let state_every = ((opts.log_rate / opts.state_rate).round() as usize).max(1);
    let n = flight.commands.len();
    let log_dt = every as f64 * dt;
    let delay = opts.delay as usize * every;
    let [sg, sa, sp, sv] = opts.noise;
    let seed = opts.seed.wrapping_add(1000 * part);
    for (j, k) in (0..n.saturating_sub(delay)).step_by(every).enumerate() {
        let t0 = t_start + k as f64 * dt;
        if let Some((at, len)) = opts.dropout.filter(|_| part == 0) {
            if t0 >= at && t0 < at + len {
                continue;
            }
        }
        let jit = |s: u64| {
            (crate::rng::uniform(seed, s, j as u64, 0, 0) - 0.5) * 2.0 * opts.jitter * log_dt
        };
        let s = &flight.states[k];
        // The logged command leads what the rotors get by the delay.
        let m = flight.commands[k + delay];
        log.motors.t.push(t0 + jit(1));
        log.motors.v.push(m);
        log.gyro.t.push(t0 + jit(2));
        log.gyro.v.push(std::array::from_fn(|i| {
            s[9 + i] + opts.gyro_bias[i] + noise(seed, 3, j as u64, i as u64, sg)
        }));
        if j % state_every == 0 {
            let ts = t0 + jit(4);
            let e = [
                s[3] + noise(seed, 5, j as u64, 0, sa),
                s[4] + noise(seed, 5, j as u64, 1, sa),
                s[5] + noise(seed, 5, j as u64, 2, sa),
            ];
            log.attitude.t.push(ts);
            log.attitude.v.push(quaternion(e));
            log.position.t.push(ts);
            log.position.v.push(std::array::from_fn(|i| {
                s[i] + noise(seed, 6, j as u64, i as u64, sp)
            }));
            log.velocity.t.push(ts);
            log.velocity.v.push(std::array::from_fn(|i| {
                s[6 + i] + noise(seed, 7, j as u64, i as u64, sv)
            }));
        }
    }
    Ok(())
}

/// Writes a log as a PX4 ULog: the topics `quadtune identify` reads, in
/// PX4's frames (body FRD, earth NED), the motors as `actuator_motors`
/// (relative thrust: the thrust curve of THR_MDL_FAC `curve` applied to
/// each output u) with the parameter logged.
pub fn ulog_bytes(log: &FlightLog, curve: f64) -> Vec<u8> {
    use super::log::ulog::UlogWriter;
    let us = |t: f64| (t * 1e6).round().max(0.0) as u64;
    let mut w = UlogWriter::new(0);
    w.info("sys_name", "quadtune synth-log");
    w.param_f32("THR_MDL_FAC", curve as f32);
    w.param_i32("SDLOG_PROFILE", 8 | 1);
    let motors = w.topic("actuator_motors", &[("control", 12)]);
    let gyro = w.topic("vehicle_angular_velocity", &[("xyz", 3)]);
    let att = w.topic("vehicle_attitude", &[("q", 4)]);
    let pos = w.topic(
        "vehicle_local_position",
        &[
            ("x", 1),
            ("y", 1),
            ("z", 1),
            ("vx", 1),
            ("vy", 1),
            ("vz", 1),
        ],
    );
    // Interleave the streams in time, as a logger writes them.
    let mut events: Vec<(f64, u8, usize)> = Vec::new();
    events.extend(log.motors.t.iter().enumerate().map(|(i, t)| (*t, 0, i)));
    events.extend(log.gyro.t.iter().enumerate().map(|(i, t)| (*t, 1, i)));
    events.extend(log.attitude.t.iter().enumerate().map(|(i, t)| (*t, 2, i)));
    events.extend(log.position.t.iter().enumerate().map(|(i, t)| (*t, 3, i)));
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut last = 0.0f64;
    for (t, kind, i) in events {
        if t - last > 0.1 && last > 0.0 {
            w.dropout(((t - last) * 1e3) as u16);
        }
        last = t;
        match kind {
            0 => {
                let mut v = [f32::NAN; 12];
                for (k, u) in log.motors.v[i].iter().enumerate() {
                    v[k] = ((1.0 - curve) * u + curve * u * u) as f32;
                }
                w.data(motors, us(t), &v);
            }
            1 => {
                let g = log.gyro.v[i];
                w.data(gyro, us(t), &[g[0] as f32, -g[1] as f32, -g[2] as f32]);
            }
            2 => {
                let q = log.attitude.v[i];
                w.data(
                    att,
                    us(t),
                    &[q[0] as f32, q[1] as f32, -q[2] as f32, -q[3] as f32],
                );
            }
            _ => {
                let p = log.position.v[i];
                let v = log.velocity.v[i];
                w.data(
                    pos,
                    us(t),
                    &[
                        p[0] as f32,
                        -p[1] as f32,
                        -p[2] as f32,
                        v[0] as f32,
                        -v[1] as f32,
                        -v[2] as f32,
                    ],
                );
            }
        }
    }
    w.finish()
}
