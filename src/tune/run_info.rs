//! run.json: how a run went on this machine (device, timings, the
//! particle-steps actually flown), never part of results.json; and the one
//! function that writes a finished run's whole output directory, shared by
//! `quadtune tune` and the Python `quadtune.tune`.

use super::results::{self, Results};
use super::TuneRun;
use crate::config::Config;
use crate::fsutil::{canonical_json, write_atomic};
use anyhow::Result;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// run.json: how the run went on this machine (never part of results.json).
#[derive(Debug, Serialize)]
pub struct RunInfo {
    pub device: String,
    pub total_s: f64,
    pub training_s: f64,
    pub swarm_s: f64,
    pub comparison_s: f64,
    /// The robust swarm (0 without an ensemble).
    pub robust_swarm_s: f64,
    /// Held-out and stress flights.
    pub validation_s: f64,
    /// Flights the robust swarm flew, and its particle-steps.
    pub robust_flights: usize,
    pub robust_particle_steps: u64,
    /// Flights the swarm flew.
    pub flights: usize,
    /// Steps of a flight that reaches the horizon.
    pub steps_per_flight: u32,
    /// Particle-steps actually flown by the swarm: a diverged flight counts
    /// only the steps up to its divergence.
    pub particle_steps: u64,
    /// `particle_steps` / `swarm_s`.
    pub particle_steps_per_s: f64,
}

/// What [`write`] wrote.
pub struct Written {
    pub results: Results,
    pub run: RunInfo,
}

/// Writes `run`'s results (results.json, config.toml, table.md, the
/// figures and controllers: [`results::write_all`]) and run.json into `dir`.
/// `start` is when the run began (for `total_s`).
pub fn write(
    dir: &Path,
    cfg: &Config,
    run: &TuneRun,
    device: &str,
    start: Instant,
) -> Result<Written> {
    let results = results::write_all(dir, cfg, run)?;
    let t = &run.timings;
    let robust = run.swarm(crate::config::SpaceKind::Scaling, true);
    let info = RunInfo {
        device: device.to_string(),
        total_s: start.elapsed().as_secs_f64(),
        training_s: t.training_s,
        swarm_s: t.swarm_s,
        comparison_s: t.comparison_s,
        robust_swarm_s: t.robust_swarm_s,
        validation_s: t.validation_s,
        robust_flights: robust.map_or(0, |r| r.evaluations),
        robust_particle_steps: robust.map_or(0, |r| r.steps_flown),
        flights: run.paper().evaluations,
        steps_per_flight: cfg.steps(),
        particle_steps: run.paper().steps_flown,
        particle_steps_per_s: run.paper().steps_flown as f64 / t.swarm_s.max(1e-9),
    };
    write_atomic(&dir.join("run.json"), canonical_json(&info)?.as_bytes())?;
    Ok(Written { results, run: info })
}
