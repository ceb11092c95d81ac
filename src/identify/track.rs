//! A flight log made ready to replay (docs/identify.md, "Preparation"):
//! its airborne segments on one uniform grid at the motor commands' own
//! rate, starting on a command's time stamp. Commands are held from each
//! logged sample to the next (the zero-order hold the ESCs see); the gyro, position and velocity are
//! interpolated linearly between their samples, the attitude by
//! normalised linear interpolation of its quaternion and then as ZYX Euler
//! angles with ψ unwrapped. A gap longer than `max_gap` in any stream ends
//! a segment (a logger dropout); jittered timestamps are absorbed by the
//! interpolation. A NaN sample inside an airborne segment is an error.

use super::log::{FlightLog, Stream};
use crate::config::identify::IdentifyConfig;
use crate::kernel::replay::ReplaySample;
use anyhow::{bail, Result};

/// The prepared log.
#[derive(Debug, Clone)]
pub struct Track {
    /// The grid's step, s (the motor commands' median interval).
    pub dt: f64,
    /// The grid's times, s.
    pub times: Vec<f64>,
    pub samples: Vec<ReplaySample>,
    /// Airborne segments as [start, end) sample ranges.
    pub segments: Vec<(usize, usize)>,
}

impl Track {
    pub fn airborne_seconds(&self) -> f64 {
        self.segments
            .iter()
            .map(|(a, b)| (b - a) as f64 * self.dt)
            .sum()
    }
}

/// The rate advice for a PX4 log below the rates identification needs.
pub const PX4_PROFILE: &str =
    "log with SDLOG_PROFILE's system-identification bit (8) or high-rate bit (16) set";

fn check_stream<const N: usize>(s: &Stream<N>, min_rate: f64) -> Result<()> {
    if s.t.len() < 2 {
        bail!("the log has no samples of {}", s.source);
    }
    if s.t.windows(2).any(|w| w[1] < w[0]) {
        bail!("{}'s timestamps go backwards", s.source);
    }
    let rate = 1.0 / s.median_interval();
    if rate < min_rate {
        bail!(
            "{} is logged at {rate:.1} Hz; identification needs at least {min_rate} Hz here ({PX4_PROFILE}, or raise the logging rate)",
            s.source
        );
    }
    Ok(())
}

/// Index of the last sample at or before t (None before the first).
fn at_or_before(t: &[f64], x: f64, from: usize) -> Option<usize> {
    let mut i = from;
    if t.first().is_none_or(|t0| x < *t0) {
        return None;
    }
    while i + 1 < t.len() && t[i + 1] <= x {
        i += 1;
    }
    Some(i)
}

/// Linear interpolation of a stream on the grid (cursor-based: times rise).
fn lerp<const N: usize>(s: &Stream<N>, times: &[f64]) -> Vec<[f64; N]> {
    let mut i = 0usize;
    times
        .iter()
        .map(|&x| {
            i = at_or_before(&s.t, x, i).unwrap_or(0);
            let j = (i + 1).min(s.t.len() - 1);
            let (a, b) = (s.t[i], s.t[j]);
            let f = if b > a {
                ((x - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            std::array::from_fn(|k| s.v[i][k] + f * (s.v[j][k] - s.v[i][k]))
        })
        .collect()
}

/// ZYX Euler angles (φ, θ, ψ) of a unit quaternion (w, x, y, z).
pub fn euler(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
    ]
}

/// The unit quaternion of ZYX Euler angles.
pub fn quaternion(e: [f64; 3]) -> [f64; 4] {
    let (sr, cr) = (0.5 * e[0]).sin_cos();
    let (sp, cp) = (0.5 * e[1]).sin_cos();
    let (sy, cy) = (0.5 * e[2]).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Marks grid points inside a gap of `s` longer than `max_gap`.
fn mark_gaps<const N: usize>(s: &Stream<N>, times: &[f64], max_gap: f64, ok: &mut [bool]) {
    for w in s.t.windows(2) {
        if w[1] - w[0] > max_gap {
            for (k, t) in times.iter().enumerate() {
                if *t > w[0] && *t < w[1] {
                    ok[k] = false;
                }
            }
        }
    }
    for (k, t) in times.iter().enumerate() {
        if *t < s.t[0] || *t > *s.t.last().unwrap() {
            ok[k] = false;
        }
    }
}

fn nan_inside<const N: usize>(s: &Stream<N>, spans: &[(f64, f64)]) -> Result<()> {
    for (t, v) in s.t.iter().zip(&s.v) {
        if v.iter().any(|x| !x.is_finite()) && spans.iter().any(|(a, b)| t >= a && t <= b) {
            bail!(
                "{} has a NaN sample at t = {t:.3} s, inside an airborne segment",
                s.source
            );
        }
    }
    Ok(())
}

/// Prepares `log` (see the module's documentation).
pub fn prepare(log: &FlightLog, cfg: &IdentifyConfig) -> Result<Track> {
    check_stream(&log.motors, cfg.min_rate)?;
    check_stream(&log.gyro, cfg.min_rate)?;
    check_stream(&log.attitude, cfg.min_state_rate)?;
    check_stream(&log.position, cfg.min_state_rate)?;
    check_stream(&log.velocity, cfg.min_state_rate)?;
    // Every stream's time stamps: the grid spans where they all overlap.
    let stamps = [
        &log.motors.t,
        &log.gyro.t,
        &log.attitude.t,
        &log.position.t,
        &log.velocity.t,
    ];
    let dt = log.motors.median_interval();
    let common = stamps.iter().map(|t| t[0]).fold(f64::MIN, f64::max);
    // The grid starts on a motor command's time stamp, so that a log
    // without jitter has a command exactly at every grid point.
    let start = log
        .motors
        .t
        .iter()
        .copied()
        .find(|t| *t >= common)
        .unwrap_or(common);
    let end = stamps
        .iter()
        .map(|t| *t.last().unwrap())
        .fold(f64::MAX, f64::min);
    if end <= start {
        bail!("the log's streams do not overlap in time");
    }
    let n = ((end - start) / dt).floor() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| start + k as f64 * dt).collect();
    // Commands held (NaN — a stopped motor — as 0 for the airborne test).
    let mut cursor = 0usize;
    // A command stamped within 0.1 % of a step after a grid time counts
    // as at it (time stamps summed in floating point drift by an ulp).
    let slack = 1e-3 * dt;
    let cmd: Vec<[f64; 4]> = times
        .iter()
        .map(|&t| {
            cursor = at_or_before(&log.motors.t, t + slack, cursor).unwrap_or(0);
            log.motors.v[cursor]
        })
        .collect();
    let level: Vec<f64> = cmd
        .iter()
        .map(|c| {
            c.iter()
                .map(|x| if x.is_finite() { *x } else { 0.0 })
                .sum::<f64>()
                / 4.0
        })
        .collect();
    let mut sorted = level.clone();
    sorted.sort_by(f64::total_cmp);
    let p90 = sorted[(0.9 * (sorted.len() - 1) as f64) as usize];
    let mut ok: Vec<bool> = level
        .iter()
        .map(|l| *l > cfg.airborne * p90 && p90 > 0.0)
        .collect();
    mark_gaps(&log.motors, &times, cfg.max_gap, &mut ok);
    mark_gaps(&log.gyro, &times, cfg.max_gap, &mut ok);
    mark_gaps(
        &log.attitude,
        &times,
        cfg.max_gap.max(2.5 / cfg.min_state_rate),
        &mut ok,
    );
    mark_gaps(
        &log.position,
        &times,
        cfg.max_gap.max(2.5 / cfg.min_state_rate),
        &mut ok,
    );
    mark_gaps(
        &log.velocity,
        &times,
        cfg.max_gap.max(2.5 / cfg.min_state_rate),
        &mut ok,
    );
    // Runs of airborne, gap-free grid points, trimmed at both ends.
    let trim = (cfg.trim / dt).round() as usize;
    let mut segments = Vec::new();
    let mut k = 0;
    while k < n {
        if !ok[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && ok[k] {
            k += 1;
        }
        if k - a > 2 * trim + 2 {
            segments.push((a + trim, k - trim));
        }
    }
    let spans: Vec<(f64, f64)> = segments
        .iter()
        .map(|(a, b)| (times[*a] - dt, times[b - 1] + dt))
        .collect();
    nan_inside(&log.motors, &spans)?;
    nan_inside(&log.gyro, &spans)?;
    nan_inside(&log.attitude, &spans)?;
    nan_inside(&log.position, &spans)?;
    nan_inside(&log.velocity, &spans)?;
    let airborne: f64 = segments.iter().map(|(a, b)| (b - a) as f64 * dt).sum();
    if airborne < cfg.min_airborne {
        bail!(
            "the log has {airborne:.2} s of airborne flight without gaps; identification needs at least {} s (identify.min_airborne)",
            cfg.min_airborne
        );
    }
    let gyro = lerp(&log.gyro, &times);
    let pos = lerp(&log.position, &times);
    let vel = lerp(&log.velocity, &times);
    let quat = lerp(&log.attitude, &times);
    let mut prev_psi: Option<f64> = None;
    let mut samples = Vec::with_capacity(n);
    for k in 0..n {
        let mut e = euler(quat[k]);
        if let Some(p) = prev_psi {
            let two_pi = 2.0 * std::f64::consts::PI;
            e[2] -= two_pi * ((e[2] - p) / two_pi).round();
        }
        prev_psi = Some(e[2]);
        let c = cmd[k];
        let meas = [
            pos[k][0], pos[k][1], pos[k][2], e[0], e[1], e[2], vel[k][0], vel[k][1], vel[k][2],
            gyro[k][0], gyro[k][1], gyro[k][2],
        ];
        samples.push(ReplaySample {
            cmd: c.map(|x| if x.is_finite() { x as f32 } else { 0.0 }),
            meas: meas.map(|x| x as f32),
        });
    }
    Ok(Track {
        dt,
        times,
        samples,
        segments,
    })
}
