//! Running one search to the end: the chosen optimiser (`tune.optimizer`)
//! on a [`TuneProblem`], with its observers, its checkpoint after every
//! iteration, `--resume`, and a stop on SIGINT/SIGTERM. `tune`, the spaces
//! beyond the paper and `study` all search through [`swarm`].

use super::problem::TuneProblem;
use super::swarm_spec::SwarmSpec;
use crate::config::{Config, OptimizerKind};
use crate::error::{bad, bad_input, Interrupted, OutOfTime};
use crate::swarm::checkpoint::{self, CheckpointId, Checkpointer};
use crate::swarm::cmaes::Cmaes;
use crate::swarm::executor::Executor;
use crate::swarm::observer::show_duration;
use crate::swarm::observer::{AnySolver, Observer};
use crate::swarm::pso::Pso;
use crate::swarm::solver::{Solver, Stop};
use crate::swarm::state::{HistoryEntry, SolverState};
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How a tuning run is carried out (not what it computes).
#[derive(Debug, Default)]
pub struct RunOptions {
    /// Written after every iteration; read back with `resume`.
    pub checkpoint: Option<PathBuf>,
    pub resume: bool,
    /// Set to a signal number (by a SIGINT/SIGTERM handler): the swarm stops
    /// after the iteration in flight, once its checkpoint is on disk.
    pub stop: Option<Arc<AtomicUsize>>,
    /// A time budget (`--max-time`): a swarm stops after the first
    /// iteration that ends past it, its checkpoint written ([`OutOfTime`],
    /// exit status 3). A swarm started past it flies one iteration first,
    /// so that every stop leaves a checkpoint to resume from.
    pub deadline: Option<Deadline>,
    /// Particle-steps actually flown, added to by every swarm as it flies
    /// (the progress bar's ETA reads it).
    pub flown: Option<Arc<std::sync::atomic::AtomicU64>>,
}

/// When a run's time budget runs out.
#[derive(Debug, Clone, Copy)]
pub struct Deadline {
    pub at: Instant,
    pub budget: Duration,
}

impl Deadline {
    /// `budget` from now.
    pub fn after(budget: Duration) -> Deadline {
        Deadline {
            at: Instant::now() + budget,
            budget,
        }
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

fn resume_hint(checkpoint: Option<&Path>) -> String {
    match checkpoint {
        Some(p) => format!(
            "the checkpoint {} is complete: run the same command with --resume to continue",
            p.display()
        ),
        None => "no checkpoint was kept".to_string(),
    }
}

/// Identifies the problem a checkpoint belongs to: the whole config (training
/// and scenarios are deterministic functions of it).
pub fn fingerprint(cfg: &Config) -> String {
    let text = cfg.to_toml();
    let mut h = 0u64;
    for chunk in text.as_bytes().chunks(8) {
        let mut w = [0u8; 8];
        w[..chunk.len()].copy_from_slice(chunk);
        h = crate::rng::mix64(h ^ u64::from_le_bytes(w));
    }
    format!("{h:016x}")
}

/// What a tuning run keeps of its optimiser's final state, whichever it was.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// Completed iterations (PSO) or generations (CMA-ES).
    pub iteration: usize,
    pub best: Vec<f64>,
    pub best_cost: f64,
    pub history: Vec<HistoryEntry>,
    /// Points the optimiser evaluated over the whole run (each flies every scenario).
    pub points: usize,
    /// Hard-scenario minings (robust PSO swarms with `[ensemble] mining`).
    pub mined: Vec<crate::swarm::problem::Mined>,
}

impl Tuned {
    pub fn of(s: &dyn SolverState) -> Tuned {
        Tuned {
            iteration: s.iteration(),
            best: s.best().to_vec(),
            best_cost: s.best_cost(),
            history: s.history().to_vec(),
            points: s.evaluations(),
            mined: s.mined().to_vec(),
        }
    }
}

/// One optimiser run to the end (`tune.optimizer`), from its checkpoint
/// when resuming and it exists.
pub fn swarm(
    cfg: &Config,
    problem: &mut TuneProblem,
    spec: &SwarmSpec,
    checkpoint: Option<&Path>,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<Tuned> {
    // One arm per catalogued optimiser (config::optimizers).
    match spec.optimizer {
        OptimizerKind::Pso => {
            let mut settings = cfg.pso.clone();
            // A firmware space's swarm starts one particle at the firmware's
            // own gains: what the vehicle flies today is always a candidate.
            if problem.space.kind.cascade() != crate::config::Cascade::Paper {
                settings.first = Some(problem.space.x0());
            }
            let solver = Pso::new(settings)?;
            solve(&solver, cfg, problem, spec, checkpoint, opts, observers)
        }
        OptimizerKind::Cmaes => {
            let solver = Cmaes::new(cfg.cmaes.clone()).map_err(bad_input)?;
            solve(&solver, cfg, problem, spec, checkpoint, opts, observers)
        }
    }
}

fn solve<S: Solver>(
    solver: &S,
    cfg: &Config,
    problem: &mut TuneProblem,
    spec: &SwarmSpec,
    checkpoint: Option<&Path>,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<Tuned>
where
    S::State: 'static,
{
    let id = CheckpointId {
        producer: format!("quadtune {}", env!("CARGO_PKG_VERSION")),
        space: spec.checkpoint_id(problem.space.dim()),
        fingerprint: fingerprint(cfg),
    };
    let resume = match checkpoint {
        Some(path) if opts.resume && path.exists() => {
            let st: S::State = checkpoint::load(path, &id, solver.settings()).map_err(bad_input)?;
            solver
                .check_state(problem, &st)
                .map_err(|e| bad(format!("checkpoint {}: {e:#}", path.display())))?;
            Some(st)
        }
        _ => None,
    };
    let mut checkpointer = checkpoint.map(|path| Checkpointer {
        path: path.to_path_buf(),
        id: id.clone(),
        settings: solver.settings().clone(),
    });
    let mut shown = AnySolver(observers);
    Observer::<S::State>::start(&mut shown, &spec.label())?;
    let mut exec = Executor::new(solver, problem).observe(&mut shown);
    if let Some(c) = checkpointer.as_mut() {
        exec = exec.observe(c);
    }
    if let Some(flag) = opts.stop.as_deref() {
        exec = exec.stop_on(flag);
    }
    if let Some(d) = opts.deadline {
        exec = exec.deadline(d.at);
    }
    let (st, why) =
        exec.run_to_stop(resume)
            .map_err(|e| match e.downcast_ref::<Interrupted>() {
                // Stopped by the backend mid-batch: the last checkpoint is the
                // previous iteration's, complete.
                Some(i) if i.message.is_empty() => Interrupted {
                    signal: i.signal,
                    message: format!(
                        "interrupted by {} during an iteration; {}",
                        signal_name(i.signal),
                        resume_hint(checkpoint)
                    ),
                }
                .into(),
                _ => e,
            })?;
    if let Stop::Signal(signal) = why {
        // Stopped between iterations: the checkpoint is this state's.
        return Err(Interrupted {
            signal,
            message: format!(
                "interrupted by {} after iteration {}; {}",
                signal_name(signal),
                st.iteration(),
                resume_hint(checkpoint)
            ),
        }
        .into());
    }
    if why == Stop::Deadline {
        return Err(OutOfTime(format!(
            "the time budget of {} was spent: stopped after iteration {} of {}; {}",
            show_duration(opts.deadline.map_or(Duration::ZERO, |d| d.budget)),
            st.iteration(),
            spec.label(),
            resume_hint(checkpoint)
        ))
        .into());
    }
    Ok(Tuned::of(&st))
}
