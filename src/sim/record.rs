//! One flight flown on the CPU with every step recorded, for `simulate`,
//! training data and figures.

use super::metrics::{step_metrics, StepMetrics};
use crate::channels::CHANNELS;
use crate::config::{AxisReference, Config};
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
    /// commands, not a step, so only their ITAE is given.
    pub fn metrics(&self, cfg: &Config) -> Vec<(&'static str, StepMetrics)> {
        let t: Vec<f64> = self.samples.iter().map(|s| s.t as f64).collect();
        let itae = self.itae();
        let [rx, ry, rz, rpsi] = cfg.reference.axes();
        // φ and θ have no reference of their own.
        let refs = [Some(rx), Some(ry), Some(rz), None, None, Some(rpsi)];
        let init = cfg.reference.initial;
        let y0 = [init[0], init[1], init[2], 0.0, 0.0, init[3]];
        (0..6)
            .map(|c| {
                // Channel c's response is state component c (x y z φ θ ψ).
                let y: Vec<f64> = self.samples.iter().map(|s| s.state[c] as f64).collect();
                let m = match refs[c] {
                    Some(r) if is_step(r) => {
                        step_metrics(&t, &y, y0[c], r.offset + r.step, r.step_at, itae[c])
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
