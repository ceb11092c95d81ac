//! The whole of `quadtune tune`, the one implementation behind the command
//! line and Python's `tune`: the paper's pipeline ([`crate::tune::run`])
//! and, into an output directory, everything it writes
//! ([`crate::tune::run_info::write`]: results.json, config.toml, table.md,
//! report.html, figures/, controllers/, data/, checkpoints/, run.json),
//! one run per directory (locked).

use crate::backend::Backend;
use crate::config::Config;
use crate::error::{bad, BadInput, Interrupted, OutOfTime};
use crate::fsutil::{ensure_dir, lock_dir, outdir};
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use crate::tune::firmware::{FirmwareResults, FirmwareRun, FirmwareRunInfo};
use crate::tune::results::Results;
use crate::tune::run_info::RunInfo;
use crate::tune::{self, RunOptions, TuneRun};
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How a tune is carried out (what it computes is the config's).
#[derive(Debug, Default)]
pub struct Job<'a> {
    /// Where everything is written (none: nothing is).
    pub out: Option<&'a Path>,
    /// The paper swarm's checkpoint (default `OUT/checkpoints/checkpoint.json`;
    /// the other swarms' beside it).
    pub checkpoint: Option<PathBuf>,
    /// Continue from the checkpoints to the result a whole run gives.
    pub resume: bool,
    /// Set to a signal number to stop after the iteration in flight.
    pub stop: Option<Arc<AtomicUsize>>,
    /// A time budget (`--max-time`), counted from when the tune starts:
    /// the run stops at the first iteration boundary past it, its
    /// checkpoints complete, with [`OutOfTime`] (exit status 3).
    pub max_time: Option<Duration>,
    /// Particle-steps actually flown, counted as the swarms fly (for a
    /// progress bar's ETA).
    pub flown: Option<Arc<std::sync::atomic::AtomicU64>>,
}

/// A finished tune.
pub struct Tuned {
    pub run: TuneRun,
    pub results: Results,
    /// run.json's content (written with the output).
    pub info: Option<RunInfo>,
}

/// Tunes `cfg` on `backend`; `observers` see every swarm after every iteration.
pub fn tune(
    cfg: &Config,
    backend: &mut dyn Backend,
    job: &Job,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<Tuned> {
    let start = Instant::now();
    let (_lock, opts) = prepare(job)?;
    let run = tune::run(cfg, backend, &opts, observers).map_err(failed)?;
    let (results, info) = match job.out {
        Some(dir) => {
            let w = tune::run_info::write(dir, cfg, &run, &backend.describe(), start)?;
            (w.results, Some(w.run))
        }
        None => (Results::new(cfg, &run), None),
    };
    Ok(Tuned { run, results, info })
}

/// A finished tune of a firmware cascade (docs/design.md §20).
pub struct FirmwareTuned {
    pub run: FirmwareRun,
    pub results: FirmwareResults,
    pub info: Option<FirmwareRunInfo>,
}

/// Tunes `cfg`'s firmware cascade on `backend` into `job.out`.
pub fn tune_firmware(
    cfg: &Config,
    backend: &mut dyn Backend,
    job: &Job,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<FirmwareTuned> {
    let start = Instant::now();
    let (_lock, opts) = prepare(job)?;
    let run = tune::firmware::run(cfg, backend, &opts, observers).map_err(failed)?;
    let (results, info) = match job.out {
        Some(dir) => {
            let (r, i) = tune::firmware::write(dir, cfg, &run, &backend.describe(), start)?;
            tune::firmware_report::write(dir, cfg, &run, &r)?;
            (r, Some(i))
        }
        None => (FirmwareResults::new(cfg, &run)?, None),
    };
    Ok(FirmwareTuned { run, results, info })
}

/// A tune's error as the caller sees it: bad input, interruptions and a
/// spent time budget as they are, anything else as a failed tuning.
fn failed(e: anyhow::Error) -> anyhow::Error {
    if e.is::<BadInput>() || e.is::<Interrupted>() || e.is::<OutOfTime>() {
        e
    } else {
        e.context("tuning failed")
    }
}

/// The output directory locked (one run per directory), the checkpoint
/// path chosen and its folder made: the run's options.
fn prepare(job: &Job) -> Result<(Option<crate::fsutil::DirLock>, RunOptions)> {
    let _lock = match job.out {
        Some(dir) => {
            ensure_dir(dir)?;
            // One run per output directory: a second one is refused, naming the first.
            Some(lock_dir(dir, "tune")?)
        }
        None => None,
    };
    let checkpoint = job
        .checkpoint
        .clone()
        .or_else(|| job.out.map(outdir::checkpoint));
    // Resuming without any checkpoint path is tune::run's refusal.
    if let Some(c) = checkpoint.as_deref().filter(|c| job.resume && !c.exists()) {
        // Only the default path can be an older output's.
        if let (None, Some(dir)) = (&job.checkpoint, job.out) {
            if let Some(old) = outdir::old_checkpoint(dir) {
                return Err(bad(old));
            }
        }
        return Err(bad(format!("--resume: no checkpoint at {}", c.display())));
    }
    if let Some(dir) = checkpoint
        .as_deref()
        .and_then(Path::parent)
        .filter(|d| !d.as_os_str().is_empty())
    {
        ensure_dir(dir)?;
    }
    let opts = RunOptions {
        checkpoint,
        resume: job.resume,
        stop: job.stop.clone(),
        deadline: job.max_time.map(tune::Deadline::after),
        flown: job.flown.clone(),
    };
    Ok((_lock, opts))
}
