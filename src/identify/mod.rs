//! Identification of an airframe from a flight log (docs/identify.md):
//! the log read ([`log`]) and prepared ([`track`]), cut into windows
//! ([`windows`]), the airframe's parameters as a space ([`space`]) searched
//! through the replay kernel ([`fit`]), the outputs ([`table`], [`outputs`], [`report`])
//! — the identified airframe, an ensemble from its uncertainty, a report,
//! identify.json — and synthetic logs of a known vehicle ([`synth`]).
//! Imports point down: the config, the kernel's replay, the replay
//! backends, the swarm, the report helpers.

pub mod fit;
pub mod log;
pub mod outputs;
pub mod report;
pub mod space;
pub mod synth;
pub mod table;
pub mod track;
pub mod windows;

use crate::backend::replay::Replayer;
use crate::config::identify::IdentifyConfig;
use crate::config::Config;
use anyhow::Result;
use fit::{Fit, ReplayProblem};
use log::FlightLog;
use space::IdSpace;
use track::Track;
use windows::Windows;

/// Everything an identification found.
pub struct Identification {
    pub origin: String,
    pub notes: Vec<String>,
    pub track: Track,
    pub space: IdSpace,
    pub windows: Windows,
    pub fit: Fit,
    /// Each window's cost under the base airframe as it is, and under the
    /// identified one.
    pub base_costs: Vec<f32>,
    pub fit_costs: Vec<f32>,
    pub wall_s: f64,
    pub replayer: String,
    pub inv_scale: [f32; 3],
}

impl Identification {
    /// The mean cost of the fitting or held-out windows under `costs`.
    pub fn mean(&self, costs: &[f32], held_out: bool) -> f64 {
        let idx = self.windows.indices(held_out);
        idx.iter().map(|i| costs[*i] as f64).sum::<f64>() / idx.len().max(1) as f64
    }
}

/// Identifies `base`'s airframe from `log`.
pub fn identify(
    log: &FlightLog,
    base: &Config,
    cfg: &IdentifyConfig,
    replayer: &mut dyn Replayer,
) -> Result<Identification> {
    let start = std::time::Instant::now();
    let track = track::prepare(log, cfg)?;
    let space = IdSpace::new(base, cfg, track.dt)?;
    // One sample more than the largest delay: a fractional delay blends
    // with the command before.
    let windows = windows::cut(&track, cfg, space.max_delay as usize + 1)?;
    let fitting: Vec<_> = windows
        .indices(false)
        .iter()
        .map(|i| windows.list[*i])
        .collect();
    let fit = fit::fit(&space, &track, fitting, cfg, replayer)?;
    let inv_scale = [
        (1.0 / cfg.rate_scale) as f32,
        (1.0 / cfg.attitude_scale) as f32,
        (1.0 / cfg.velocity_scale) as f32,
    ];
    let all = ReplayProblem {
        space: &space,
        track: &track,
        windows: windows.list.clone(),
        weights: vec![1.0; windows.list.len()],
        inv_scale,
        replayer,
        steps: 0,
        inner: None,
    };
    let base_point = space.decode(&space.x0);
    let best = space.decode(&fit.best);
    let params_base = space.kernel(&base_point, space.airframe.mass, inv_scale);
    let params_fit = space.kernel(&best, space.mass, inv_scale);
    let batch = crate::backend::replay::ReplayBatch {
        params: &[params_base.0, params_fit.0],
        hypotheses: &[params_base.1, params_fit.1],
        windows: &all.windows,
        samples: &track.samples,
    };
    let costs = all.replayer.replay(&batch)?;
    let nw = windows.list.len();
    let replayer_name = all.replayer.describe();
    let mut notes = log.notes.clone();
    notes.push(format!(
        "{} segments, {:.2} s airborne on a {:.0} Hz grid",
        track.segments.len(),
        track.airborne_seconds(),
        1.0 / track.dt
    ));
    Ok(Identification {
        origin: log.origin.clone(),
        notes,
        base_costs: costs[..nw].to_vec(),
        fit_costs: costs[nw..].to_vec(),
        wall_s: start.elapsed().as_secs_f64(),
        replayer: replayer_name,
        track,
        space,
        windows,
        fit,
        inv_scale,
    })
}
