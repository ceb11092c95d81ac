//! The whole paper, end to end (docs/design.md §9): PID flight → training data → four
//! ANFIS → PSO over the 12 scaling gains (every particle × scenario flown in
//! one batch per iteration on the chosen backend) → the Table 6 comparison of
//! PID, ANFIS, ANFIS+I and PSO-ANFIS+I → the payload test (Fig. 12).
//!
//! - [`problem`]: the tuning problem the swarm minimises; [`space`]: what it searches.
//! - [`search`]: one optimiser run to the end (checkpoints, resume, signals).
//! - [`beyond`]: the `pid` and `anfis` spaces tuned beside the paper's
//!   ([`beyond_report`] reports them); [`study`]: the equal-budget study.
//! - [`results`], [`summary`]: what a run writes (typed, computed once);
//!   [`figures`]: its PNG figures; [`report_page`]: report.html;
//!   [`run_info`]: run.json, and the whole output directory written at once.
//! - [`validate`]: held-out and stress flights of every controller.
//! - [`verify`], [`bench`]: the workloads `quadtune verify` and `bench` fly.
//!
//! With `[ensemble]` on (docs/design.md §11) a second swarm tunes the same gains on
//! the training scenarios (the robust tuning), and every controller is then
//! flown on the held-out scenarios and the stress set; Table 6 and the
//! payload test stay the paper's nominal ones.

pub mod aggregate;
pub mod bench;
pub mod beyond;
pub mod beyond_report;
pub mod figures;
pub mod overrides;
pub mod problem;
pub mod prune;
pub mod report_page;
pub mod results;
pub mod run_info;
pub mod search;
pub mod space;
pub mod study;
pub mod summary;
pub mod validate;
pub mod verify;

pub use search::{fingerprint, robust_checkpoint, sibling_checkpoint, RunOptions, Tuned};
pub use summary::gains_by_family;

use crate::backend::Backend;
use crate::config::{Config, SpaceKind};
use crate::controllers::{flight_params, Controller, Families};
use crate::error::bad;
use crate::kernel::params::{Gains, UNIT_GAINS};
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::Result;
use problem::TuneProblem;
use search::swarm;
use std::time::Instant;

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
    /// The `pid` and `anfis` spaces of `tune.spaces` tuned on the same
    /// training scenarios, in `tune.spaces` order.
    pub spaces: Vec<beyond::RobustSpace>,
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
    /// The other spaces of `tune.spaces`, tuned beside the paper's (docs/design.md §12).
    pub beyond: Vec<beyond::SpaceRun>,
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

/// The pool scenarios the robust swarms mined, each once with every
/// (space, iteration) that mined it, by pool index: ensemble.json's record.
fn mined_scenarios(cfg: &Config, r: &RobustRun) -> Result<Vec<crate::ensemble::Scenario>> {
    use crate::ensemble::{sample, MinedBy, Split};
    let mut by_index: std::collections::BTreeMap<usize, Vec<MinedBy>> = Default::default();
    let swarms = r
        .state
        .iter()
        .map(|st| (SpaceKind::Scaling, st))
        .chain(r.spaces.iter().map(|x| (x.space.kind, &x.state)));
    for (kind, st) in swarms {
        for m in &st.mined {
            for &k in &m.scenarios {
                by_index.entry(k).or_default().push(MinedBy {
                    space: kind.key().to_string(),
                    iteration: m.iteration,
                });
            }
        }
    }
    Ok(by_index
        .into_iter()
        .map(|(k, mined)| {
            let mut s = sample::draw(cfg, Split::Pool, k);
            s.mined = mined;
            s
        })
        .collect())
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

    let mut extra = Vec::new();
    for &kind in cfg.tune.spaces.iter().filter(|k| **k != SpaceKind::Scaling) {
        extra.push(beyond::tune_space(
            cfg,
            &families,
            kind,
            &mut *backend,
            opts,
            observers,
        )?);
    }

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
            spaces: Vec::new(),
        };
        let training = r.ensemble.of_split(crate::ensemble::Split::Training);
        if !training.is_empty() {
            let params = problem::scenario_params(cfg, &families, Controller::AnfisI, &training)?;
            let mut p = TuneProblem::on(params, cfg, &mut *backend).with_mining(
                cfg,
                &families,
                Controller::AnfisI,
            )?;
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
            for &kind in cfg.tune.spaces.iter().filter(|k| **k != SpaceKind::Scaling) {
                r.spaces.push(beyond::tune_space_robust(
                    cfg,
                    &families,
                    kind,
                    &training,
                    &mut *backend,
                    opts,
                    observers,
                )?);
            }
            r.ensemble.scenarios.extend(mined_scenarios(cfg, &r)?);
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
        let mut who = validate::contenders(&best_gains, r.gains.as_ref());
        for x in &extra {
            who.push(x.contender(false));
        }
        for x in &r.spaces {
            who.push(x.contender());
        }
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
        beyond: extra,
    })
}
