//! One flight flown on the CPU with every step recorded, for `simulate`,
//! training data and figures.

use super::metrics::{step_metrics, StepMetrics};
use crate::channels::CHANNELS;
use crate::config::{AxisReference, Config, Level};
use crate::kernel::flight::{advance, init_state, FlightState, Sample};
use crate::kernel::params::{FlightParams, Gains};

/// A recorded flight: one sample per step and the final kernel state.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub samples: Vec<Sample>,
    pub last: FlightState,
}

/// Flies the whole horizon with `params` and `gains`, recording every step.
pub fn fly_recorded(params: &FlightParams, gains: &Gains) -> Recorded {
    let mut st = init_state(params);
    let mut samples = Vec::with_capacity(params.n_steps as usize);
    advance(params, gains, &mut st, params.n_steps, &mut |s: &Sample| {
        samples.push(*s)
    });
    Recorded { samples, last: st }
}

/// Per channel (x, y, z, φ, θ, ψ), the state component a step on its
/// reference row moves at the flight's level and where it starts: the
/// position and ψ; the velocity; φ, θ and ψ; the body rates p, q, r
/// (none where the row is not a setpoint at that level).
pub fn tracked_state(cfg: &Config) -> [Option<(usize, f64)>; 6] {
    let r = &cfg.reference;
    let (p, a, v, w) = (
        r.initial,
        r.initial_attitude,
        r.initial_velocity,
        r.initial_body_rates,
    );
    // Per row x, y, z, ψ: the state index (NONE: not a setpoint) and start.
    const NONE: usize = usize::MAX;
    let (at, start) = match r.level {
        Level::Position => ([0, 1, 2, 5], [p[0], p[1], p[2], p[3]]),
        Level::Velocity => ([6, 7, 8, 5], [v[0], v[1], v[2], p[3]]),
        Level::Attitude => ([3, 4, NONE, 5], [a[0], a[1], 0.0, p[3]]),
        Level::Rate => ([9, 10, NONE, 11], [w[0], w[1], 0.0, w[2]]),
    };
    let row = |i: usize| (at[i] != NONE).then_some((at[i], start[i]));
    [row(0), row(1), row(2), None, None, row(3)]
}

/// The reference is a pure step (no ramp, no sine): step metrics apply.
fn is_step(r: &AxisReference) -> bool {
    r.step != 0.0 && r.ramp == 0.0 && r.amplitude == 0.0
}

impl Recorded {
    /// ITAE per channel, exactly as the kernel accumulated it.
    pub fn itae(&self) -> [f64; 6] {
        self.last.itae()
    }

    /// Table 6 metrics per channel (x, y, z, φ, θ, ψ). φ and θ follow their
    /// commands, not a step, so only their ITAE is given. Below the
    /// position level (`reference.level`) the channels x, y, z, ψ are
    /// that level's tracked quantities ([`tracked_state`]).
    pub fn metrics(&self, cfg: &Config) -> Vec<(&'static str, StepMetrics)> {
        let t: Vec<f64> = self.samples.iter().map(|s| s.t as f64).collect();
        let itae = self.itae();
        let [rx, ry, rz, rpsi] = cfg.reference.axes();
        // φ and θ have no reference of their own.
        let refs = [Some(rx), Some(ry), Some(rz), None, None, Some(rpsi)];
        let tracked = tracked_state(cfg);
        (0..6)
            .map(|c| {
                let m = match (refs[c], tracked[c]) {
                    (Some(r), Some((at, y0))) if is_step(r) => {
                        let y: Vec<f64> = self.samples.iter().map(|s| s.state[at] as f64).collect();
                        step_metrics(&t, &y, y0, r.offset + r.step, r.step_at, itae[c])
                    }
                    _ => StepMetrics {
                        overshoot_pct: None,
                        rise_time_s: None,
                        settling_time_s: None,
                        itae: itae[c],
                    },
                };
                (CHANNELS[c], m)
            })
            .collect()
    }
}
