//! The whole paper, end to end (docs/design.md §9): PID flight → training data → four
//! ANFIS → PSO over the 12 scaling gains (every particle × scenario flown in
//! one batch per iteration on the chosen backend) → the Table 6 comparison of
//! PID, ANFIS, ANFIS+I and PSO-ANFIS+I → the payload test (Fig. 12).
//!
//! - [`problem`]: the tuning problem the swarm minimises; [`space`]: what it searches.
//! - [`swarm_spec`]: the swarms a run flies as values ([`SwarmSpec`]: space,
//!   scenarios, optimiser), each flown by [`swarms::fly`];
//!   [`search`]: one optimiser run to the end (checkpoints, resume, signals).
//! - [`spaces_report`]: beyond.json, the spaces tuned beside the paper's;
//!   [`study`]: the equal-budget study.
//! - [`results`], [`summary`]: what a run writes (typed, computed once);
//!   [`figures`]: its PNG figures; [`report_page`]: report.html;
//!   [`run_info`]: run.json, and the whole output directory written at once.
//! - [`firmware`]: a firmware cascade's tune (its results.json);
//!   [`firmware_report`]: its table.md and report.html, the diff against
//!   the airframe's defaults.
//! - [`validate`]: held-out and stress flights of every controller.
//! - [`verify`], [`bench`]: the workloads `quadtune verify` and `bench` fly.
//!
//! With `[ensemble]` on (docs/design.md §11) a second swarm tunes the same gains on
//! the training scenarios (the robust tuning), and every controller is then
//! flown on the held-out scenarios and the stress set; Table 6 and the
//! payload test stay the paper's nominal ones.

pub mod aggregate;
pub mod bench;
pub mod budget;
pub mod figures;
pub mod firmware;
pub mod firmware_report;
pub mod overrides;
pub mod problem;
pub mod prune;
pub mod report_page;
pub mod results;
pub mod run_info;
pub mod search;
pub mod space;
pub mod spaces_report;
pub mod study;
pub mod summary;
pub mod swarm_spec;
pub mod swarms;
pub mod validate;
pub mod verify;

pub use crate::swarm::observer::show_duration;
pub use search::{fingerprint, Deadline, RunOptions, Tuned};
pub use summary::gains_by_family;
pub use swarm_spec::{Scenarios, SwarmSpec};
pub use swarms::SwarmRun;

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
use std::time::Instant;

/// Seconds spent per phase (reported, never part of results.json).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Timings {
    pub training_s: f64,
    /// The paper's swarm.
    pub swarm_s: f64,
    pub comparison_s: f64,
    /// The robust swarms (0 without an ensemble).
    pub robust_swarm_s: f64,
    /// Held-out and stress flights.
    pub validation_s: f64,
}

/// The ensemble and every controller's flights on its held-out and stress
/// scenarios (the robust swarms are among [`TuneRun::swarms`]).
pub struct RobustRun {
    /// The drawn scenarios (ensemble.json), and the mined ones.
    pub ensemble: crate::ensemble::Ensemble,
    /// Per contender, on the held-out set (with per-channel ITAE).
    pub holdout: Vec<validate::SetFlights>,
    /// Per contender, on the stress set.
    pub stress: Vec<validate::SetFlights>,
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
    /// Every swarm, in flight order ([`SwarmSpec::plan`]); the first is the paper's.
    pub swarms: Vec<SwarmRun>,
    /// Table 6's four controllers' nominal flights, in its column order.
    pub flights: Vec<ControllerFlight>,
    /// Payload test: (δ, the four controllers' flights).
    pub payload: Vec<(f64, Vec<ControllerFlight>)>,
    pub timings: Timings,
    /// With `[ensemble]` on.
    pub robust: Option<RobustRun>,
}

impl TuneRun {
    /// The paper's swarm (scaling gains, nominal scenarios).
    pub fn paper(&self) -> &SwarmRun {
        self.swarms
            .iter()
            .find(|s| s.spec.is_paper())
            .expect("every run flies the paper's swarm")
    }

    /// The paper's tuned scaling gains (PSO-ANFIS+I's).
    pub fn best_gains(&self) -> Gains {
        self.paper().gains
    }

    /// The swarm of `space`, nominal or robust, if the run flew it.
    pub fn swarm(&self, space: SpaceKind, robust: bool) -> Option<&SwarmRun> {
        self.swarms
            .iter()
            .find(|s| s.spec.space == space && s.spec.is_robust() == robust)
    }

    /// The swarms of the spaces beside the paper's, nominal or robust, in flight order.
    pub fn others(&self, robust: bool) -> Vec<&SwarmRun> {
        self.swarms
            .iter()
            .filter(|s| s.spec.space != SpaceKind::Scaling && s.spec.is_robust() == robust)
            .collect()
    }
}

/// The gains a controller flies with in the comparison.
pub fn gains_for(c: Controller, best: &Gains) -> Gains {
    if c.entry().tuned_in == Some(SpaceKind::Scaling) {
        *best
    } else {
        UNIT_GAINS
    }
}

/// Flies Table 6's four controllers on `cfg`'s scenario, recording every step.
pub fn fly_all(cfg: &Config, fam: &Families, best: &Gains) -> Result<Vec<ControllerFlight>> {
    Controller::table6()
        .map(|controller| {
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
fn mined_scenarios(cfg: &Config, swarms: &[SwarmRun]) -> Vec<crate::ensemble::Scenario> {
    use crate::ensemble::{sample, MinedBy, Split};
    let mut by_index: std::collections::BTreeMap<usize, Vec<MinedBy>> = Default::default();
    for sw in swarms.iter().filter(|s| s.spec.is_robust()) {
        for m in &sw.state.mined {
            for &k in &m.scenarios {
                by_index.entry(k).or_default().push(MinedBy {
                    space: sw.spec.space.key().to_string(),
                    iteration: m.iteration,
                });
            }
        }
    }
    by_index
        .into_iter()
        .map(|(k, mined)| {
            let mut s = sample::draw(cfg, Split::Pool, k);
            s.mined = mined;
            s
        })
        .collect()
}

/// Runs the whole paper on `backend`: the ANFIS trained, every swarm of
/// [`SwarmSpec::plan`] flown in order (observers see each after every
/// iteration; its checkpoint, if any, is written after them, beside
/// `opts.checkpoint` as [`SwarmSpec::checkpoint`] names it), Table 6 and
/// the payload test, then with `[ensemble]` on the validation flights.
pub fn run(
    cfg: &Config,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<TuneRun> {
    if opts.resume && opts.checkpoint.is_none() {
        return Err(bad("--resume needs a checkpoint file (--checkpoint)"));
    }
    if cfg.controller.cascade != crate::config::Cascade::Paper {
        return Err(bad(format!(
            "the {} cascade is tuned by engine::tune::tune_firmware (`quadtune tune`); this is the paper's pipeline",
            cfg.controller.cascade
        )));
    }
    let t0 = Instant::now();
    let families = Families::train(cfg)?;
    let training_s = t0.elapsed().as_secs_f64();

    let mut ensemble = crate::ensemble::sample::ensemble_if_on(cfg)?;
    let training: Vec<&crate::ensemble::Scenario> = ensemble
        .as_ref()
        .map(|e| e.of_split(crate::ensemble::Split::Training))
        .unwrap_or_default();
    backend.set_stop(opts.stop.clone());
    let mut swarms = Vec::new();
    for spec in SwarmSpec::plan(cfg, training.len()) {
        let sw = swarms::fly(
            cfg,
            Some(&families),
            spec,
            &training,
            &mut *backend,
            opts,
            observers,
        )?;
        swarms.push(sw);
    }
    backend.set_stop(None);
    if let Some(e) = ensemble.as_mut() {
        e.scenarios.extend(mined_scenarios(cfg, &swarms));
    }
    let paper = swarms
        .iter()
        .find(|s| s.spec.is_paper())
        .expect("every plan flies the paper's swarm");
    let (swarm_s, best_gains) = (paper.swarm_s, paper.gains);
    let robust_swarm_s = swarms
        .iter()
        .filter(|s| s.spec.is_robust())
        .map(|s| s.swarm_s)
        .sum();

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
    let robust = match ensemble {
        None => None,
        Some(ensemble) => {
            let who = validate::contenders(&swarms);
            let holdout = ensemble.of_split(crate::ensemble::Split::Holdout);
            let holdout =
                validate::fly_set(cfg, Some(&families), &mut *backend, &who, &holdout, true)?.0;
            let stress = ensemble.of_split(crate::ensemble::Split::Stress);
            let stress =
                validate::fly_set(cfg, Some(&families), &mut *backend, &who, &stress, false)?.0;
            Some(RobustRun {
                ensemble,
                holdout,
                stress,
            })
        }
    };
    let validation_s = t3.elapsed().as_secs_f64();
    Ok(TuneRun {
        families,
        swarms,
        flights,
        payload,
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
