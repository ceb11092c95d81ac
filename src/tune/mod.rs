//! The whole paper, end to end (SPEC §9): PID flight → training data → four
//! ANFIS → PSO over the 12 scaling gains (every particle × scenario flown in
//! one batch per iteration on the chosen backend) → the Table 6 comparison of
//! PID, ANFIS, ANFIS+I and PSO-ANFIS+I → the payload test (Fig. 12).
//!
//! - [`problem`]: the tuning problem the swarm minimises.
//! - [`results`]: what a run writes (typed, computed once).
//! - [`validate`]: held-out and stress flights of every controller.
//! - [`verify`], [`bench`]: the workloads `quadtune verify` and `bench` fly.
//!
//! With `[ensemble]` on (SPEC §11) a second swarm tunes the same gains on
//! the training scenarios (the robust tuning), and every controller is then
//! flown on the held-out scenarios and the stress set; Table 6 and the
//! payload test stay the paper's nominal ones.

pub mod bench;
pub mod problem;
pub mod results;
pub mod validate;
pub mod verify;

use crate::backend::Backend;
use crate::channels::FAMILIES;
use crate::config::Config;
use crate::config::OptimizerKind;
use crate::controllers::{flight_params, Controller, Families};
use crate::error::{bad, bad_input, Interrupted};
use crate::kernel::params::{Gains, UNIT_GAINS};
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::swarm::checkpoint::{self, CheckpointId, Checkpointer};
use crate::swarm::cmaes::Cmaes;
use crate::swarm::executor::Executor;
use crate::swarm::observer::AnySolver;
use crate::swarm::observer::Observer;
use crate::swarm::pso::Pso;
use crate::swarm::solver::Solver;
use crate::swarm::state::{HistoryEntry, SolverState};
use anyhow::Result;
use problem::TuneProblem;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// How a tuning run is carried out (not what it computes).
#[derive(Debug, Default)]
pub struct RunOptions {
    /// Written after every iteration; read back with `resume`.
    pub checkpoint: Option<PathBuf>,
    pub resume: bool,
    /// Set to a signal number (by a SIGINT/SIGTERM handler): the swarm stops
    /// after the iteration in flight, once its checkpoint is on disk.
    pub stop: Option<Arc<AtomicUsize>>,
}

/// Stops the run with [`Interrupted`] once a signal has been noted; runs
/// after the checkpointer, so the checkpoint of the last iteration is complete.
struct StopObserver<'a> {
    flag: &'a AtomicUsize,
    checkpoint: Option<&'a Path>,
}

impl<St: SolverState> Observer<St> for StopObserver<'_> {
    fn observe(&mut self, s: &St) -> Result<()> {
        let signal = self.flag.load(Ordering::SeqCst) as i32;
        if signal == 0 {
            return Ok(());
        }
        Err(Interrupted {
            signal,
            message: format!(
                "interrupted by {} after iteration {}; {}",
                signal_name(signal),
                s.iteration(),
                resume_hint(self.checkpoint)
            ),
        }
        .into())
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

/// Seconds spent per phase (reported, never part of results.json).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Timings {
    pub training_s: f64,
    pub swarm_s: f64,
    pub comparison_s: f64,
    /// The robust swarm (0 without an ensemble).
    pub robust_swarm_s: f64,
    /// Held-out and stress flights.
    pub validation_s: f64,
}

/// The robust swarm's outcome and the flights on held-out and stress scenarios.
pub struct RobustRun {
    /// The drawn scenarios (ensemble.json).
    pub ensemble: crate::ensemble::Ensemble,
    /// The swarm on the training scenarios (None when `ensemble.training` is 0).
    pub state: Option<Tuned>,
    pub gains: Option<Gains>,
    /// Per contender, on the held-out set (with per-channel ITAE).
    pub holdout: Vec<validate::SetFlights>,
    /// Per contender, on the stress set.
    pub stress: Vec<validate::SetFlights>,
    /// Particle-steps the robust swarm flew.
    pub steps_flown: u64,
    pub evaluations: usize,
}

/// One controller's recorded flight and its Table 6 metrics, computed once.
#[derive(Debug, Clone)]
pub struct ControllerFlight {
    pub controller: Controller,
    pub flight: Recorded,
    /// Per channel x, y, z, φ, θ, ψ.
    pub metrics: Vec<(&'static str, StepMetrics)>,
}

/// Everything a tuning run produces.
pub struct TuneRun {
    pub families: Families,
    pub state: Tuned,
    pub best_gains: Gains,
    /// The four controllers' nominal flights, in `Controller::ALL` order.
    pub flights: Vec<ControllerFlight>,
    /// Payload test: (δ, the four controllers' flights).
    pub payload: Vec<(f64, Vec<ControllerFlight>)>,
    /// Flights the swarm flew.
    pub evaluations: usize,
    /// Particle-steps the swarm actually flew (a diverged flight stops early).
    pub steps_flown: u64,
    pub timings: Timings,
    /// With `[ensemble]` on.
    pub robust: Option<RobustRun>,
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

/// The gains a controller flies with in the comparison.
pub fn gains_for(c: Controller, best: &Gains) -> Gains {
    match c {
        Controller::PsoAnfisI => *best,
        _ => UNIT_GAINS,
    }
}

/// Flies the four controllers on `cfg`'s scenario, recording every step.
pub fn fly_all(cfg: &Config, fam: &Families, best: &Gains) -> Result<Vec<ControllerFlight>> {
    Controller::ALL
        .iter()
        .map(|&controller| {
            let params = flight_params(cfg, controller, Some(fam))?;
            let flight = fly_recorded(&params, &gains_for(controller, best));
            let metrics = flight.metrics(cfg);
            Ok(ControllerFlight {
                controller,
                flight,
                metrics,
            })
        })
        .collect()
}

/// The checkpoint of the robust swarm beside the nominal one's:
/// `checkpoint.json` → `checkpoint_robust.json`.
pub fn robust_checkpoint(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}_robust{ext}"))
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
}

impl Tuned {
    fn of(s: &dyn SolverState) -> Tuned {
        Tuned {
            iteration: s.iteration(),
            best: s.best().to_vec(),
            best_cost: s.best_cost(),
            history: s.history().to_vec(),
            points: s.evaluations(),
        }
    }
}

/// One optimiser run to the end (`tune.optimizer`), from its checkpoint
/// when resuming and it exists.
fn swarm(
    cfg: &Config,
    problem: &mut TuneProblem,
    space: &str,
    checkpoint: Option<&Path>,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<Tuned> {
    match cfg.tune.optimizer {
        OptimizerKind::Pso => {
            let solver = Pso::new(cfg.pso.clone())?;
            run_solver(&solver, cfg, problem, space, checkpoint, opts, observers)
        }
        OptimizerKind::Cmaes => {
            let solver = Cmaes::new(cfg.cmaes.clone()).map_err(bad_input)?;
            let space = format!("{space} with cmaes");
            run_solver(&solver, cfg, problem, &space, checkpoint, opts, observers)
        }
    }
}

fn run_solver<S: Solver>(
    solver: &S,
    cfg: &Config,
    problem: &mut TuneProblem,
    space: &str,
    checkpoint: Option<&Path>,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<Tuned>
where
    S::State: 'static,
{
    let id = CheckpointId {
        producer: format!("quadtune {}", env!("CARGO_PKG_VERSION")),
        space: space.to_string(),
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
    let mut exec = Executor::new(solver, problem).observe(&mut shown);
    if let Some(c) = checkpointer.as_mut() {
        exec = exec.observe(c);
    }
    let mut stop = opts
        .stop
        .as_deref()
        .map(|flag| StopObserver { flag, checkpoint });
    if let Some(s) = stop.as_mut() {
        exec = exec.observe(s);
    }
    let st = exec
        .run(resume)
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
    Ok(Tuned::of(&st))
}

/// Runs the whole paper on `backend`. `observers` see the swarm after every
/// iteration; the checkpoint (if any) is written after them. With
/// `[ensemble]` on, the robust swarm follows (its checkpoint beside the
/// nominal one, see [`robust_checkpoint`]) and then the validation flights.
pub fn run(
    cfg: &Config,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<TuneRun> {
    if opts.resume && opts.checkpoint.is_none() {
        return Err(bad("--resume needs a checkpoint file (--checkpoint)"));
    }
    let t0 = Instant::now();
    let families = Families::train(cfg)?;
    let training_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    backend.set_stop(opts.stop.clone());
    let space = format!("scaling ({} dimensions)", problem::DIMENSIONS);
    let mut problem = TuneProblem::new(cfg, &families, backend)?;
    let state = swarm(
        cfg,
        &mut problem,
        &space,
        opts.checkpoint.as_deref(),
        opts,
        observers,
    )?;
    let evaluations = problem.evaluations;
    let steps_flown = problem.steps_flown;
    let swarm_s = t1.elapsed().as_secs_f64();
    let best_gains: Gains = std::array::from_fn(|i| state.best[i] as f32);

    let t_robust = Instant::now();
    let mut robust = None;
    if cfg.ensemble.is_on() {
        let ensemble = crate::ensemble::sample::ensemble(cfg)?;
        let mut r = RobustRun {
            ensemble,
            state: None,
            gains: None,
            holdout: Vec::new(),
            stress: Vec::new(),
            steps_flown: 0,
            evaluations: 0,
        };
        let training = r.ensemble.of_split(crate::ensemble::Split::Training);
        if !training.is_empty() {
            let params = problem::scenario_params(cfg, &families, Controller::AnfisI, &training)?;
            let mut p = TuneProblem::on(params, cfg, &mut *backend);
            let checkpoint = opts.checkpoint.as_deref().map(robust_checkpoint);
            let st = swarm(
                cfg,
                &mut p,
                &format!("{space} on {} ensemble scenarios", training.len()),
                checkpoint.as_deref(),
                opts,
                observers,
            )?;
            r.steps_flown = p.steps_flown;
            r.evaluations = p.evaluations;
            r.gains = Some(std::array::from_fn(|i| st.best[i] as f32));
            r.state = Some(st);
        }
        robust = Some(r);
    }
    backend.set_stop(None);
    let robust_swarm_s = t_robust.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let flights = fly_all(cfg, &families, &best_gains)?;
    let mut payload = Vec::new();
    for &delta in &cfg.tune.payload_test {
        let mut c = cfg.clone();
        c.payload.delta = delta;
        payload.push((delta, fly_all(&c, &families, &best_gains)?));
    }
    let comparison_s = t2.elapsed().as_secs_f64();

    let t3 = Instant::now();
    if let Some(r) = robust.as_mut() {
        let who = validate::contenders(&best_gains, r.gains.as_ref());
        let holdout = r.ensemble.of_split(crate::ensemble::Split::Holdout);
        r.holdout = validate::fly_set(cfg, &families, &mut *backend, &who, &holdout, true)?.0;
        let stress = r.ensemble.of_split(crate::ensemble::Split::Stress);
        r.stress = validate::fly_set(cfg, &families, &mut *backend, &who, &stress, false)?.0;
    }
    let validation_s = t3.elapsed().as_secs_f64();
    Ok(TuneRun {
        families,
        state,
        best_gains,
        flights,
        payload,
        evaluations,
        steps_flown,
        timings: Timings {
            training_s,
            swarm_s,
            comparison_s,
            robust_swarm_s,
            validation_s,
        },
        robust,
    })
}

/// Family names with their tuned (Ge, Gd, Gu).
pub fn gains_by_family(g: &Gains) -> Vec<(&'static str, [f32; 3])> {
    FAMILIES
        .iter()
        .enumerate()
        .map(|(f, n)| (*n, [g[3 * f], g[3 * f + 1], g[3 * f + 2]]))
        .collect()
}
