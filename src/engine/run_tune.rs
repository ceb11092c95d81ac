//! The whole of `quadtune tune` as a function: the same pipeline
//! ([`crate::tune::run`]) and, when given a directory, the same output
//! ([`crate::tune::run_info::write`]: results.json, config.toml, table.md,
//! figures, controllers, run.json and the checkpoints).

use super::spec::DeviceSpec;
use crate::config::Config;
use crate::fsutil::{ensure_dir, lock_dir};
use crate::swarm::observer::{LogObserver, Observer};
use crate::swarm::state::SolverState;
use crate::tune::results::Results;
use crate::tune::{self, RunOptions};
use anyhow::Result;
use std::path::Path;
use std::time::Instant;

/// Tunes `cfg` on `device`; writes everything into `out` when given (one
/// run per directory, as the CLI locks it). `log`: the per-iteration lines
/// on stdout. Returns results.json's text.
pub fn run_tune(
    cfg: &Config,
    device: &DeviceSpec,
    out: Option<&Path>,
    log: bool,
) -> Result<String> {
    run_tune_on(cfg, device.open()?, out, log)
}

/// [`run_tune`] on a given backend (e.g. a [`super::remote::RemoteBackend`]).
pub fn run_tune_on(
    cfg: &Config,
    mut backend: Box<dyn crate::backend::Backend + Send>,
    out: Option<&Path>,
    log: bool,
) -> Result<String> {
    let start = Instant::now();
    let _lock = match out {
        Some(dir) => {
            ensure_dir(dir)?;
            Some(lock_dir(dir, "tune")?)
        }
        None => None,
    };
    let mut logger = LogObserver::new(std::io::stdout());
    let mut observers: Vec<&mut dyn Observer<dyn SolverState>> = Vec::new();
    if log {
        observers.push(&mut logger);
    }
    if let Some(dir) = out {
        crate::fsutil::outdir::folder(dir, crate::fsutil::outdir::CHECKPOINTS)?;
    }
    let opts = RunOptions {
        checkpoint: out.map(crate::fsutil::outdir::checkpoint),
        resume: false,
        stop: None,
    };
    let run = tune::run(cfg, backend.as_mut(), &opts, &mut observers)?;
    let results = match out {
        Some(dir) => tune::run_info::write(dir, cfg, &run, &backend.describe(), start)?.results,
        None => Results::new(cfg, &run),
    };
    results.to_json()
}
