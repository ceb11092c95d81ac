//! Flying one [`SwarmSpec`] to the end ([`fly`]): its space, scenarios and
//! equal budget, the search, and its best flown like Table 6's (docs/design.md §12).

use super::problem::{scenario_params, tuning_scenarios_of, TuneProblem};
use super::search::{swarm, RunOptions, Tuned};
use super::space::Space;
use super::swarm_spec::{Scenarios, SwarmSpec};
use crate::backend::Backend;
use crate::config::Config;
use crate::controllers::{flight_params, Families};
use crate::ensemble::Scenario;
use crate::kernel::controller::ParticleController;
use crate::kernel::params::Gains;
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::Result;
use std::time::Instant;

/// A tuned point flown as Table 6 flies its controllers: the nominal
/// flight, its metrics and the payload test.
pub struct Flown {
    pub flight: Recorded,
    pub metrics: Vec<(&'static str, StepMetrics)>,
    /// (δ, flight).
    pub payload: Vec<(f64, Recorded)>,
}

/// One swarm flown to the end.
pub struct SwarmRun {
    pub spec: SwarmSpec,
    pub space: Space,
    pub state: Tuned,
    /// The best point's scaling gains and (for `pid`, `anfis`) controller.
    pub gains: Gains,
    pub controller: Option<ParticleController>,
    /// Scenarios every point flew.
    pub scenarios: usize,
    /// Flights this process flew (a resumed run counts only its own part).
    pub evaluations: usize,
    /// Particle-steps this process actually flew.
    pub steps_flown: u64,
    /// Flights of the whole search: points evaluated × scenarios.
    pub flights: usize,
    pub swarm_s: f64,
    /// The nominal swarms of the other spaces: their best flown like
    /// Table 6's (the paper's swarm's is Table 6's PSO-ANFIS+I).
    pub flown: Option<Flown>,
}

/// `cfg` with the optimiser's length set so a `dim`-dimensional search
/// evaluates as many points as `cfg`'s does on the paper's 12 gains (the
/// optimiser's budget rule).
pub fn equal_budget(cfg: &Config, dim: usize) -> Config {
    let mut c = cfg.clone();
    let (per, iterations) = cfg.optimizer_shape();
    (cfg.tune.optimizer.entry().fit_budget)(&mut c, dim, per * iterations);
    c
}

/// A point's controller flown on `cfg`'s scenario, recorded, with its Table 6 metrics.
pub fn fly_point(
    cfg: &Config,
    fam: Option<&Families>,
    space: &Space,
    x: &[f64],
) -> Result<(Recorded, Vec<(&'static str, StepMetrics)>)> {
    let (gains, ctl) = space.controller(x)?;
    let mut params = flight_params(cfg, space.controller, fam)?;
    if let Some(c) = ctl {
        params = c.apply(&params);
    }
    let flight = fly_recorded(&params, &gains);
    let metrics = flight.metrics(cfg);
    Ok((flight, metrics))
}

/// Flies `spec`'s swarm to the end on `backend` (`training`: the ensemble's
/// training scenarios, for a robust spec), its checkpoint beside
/// `opts.checkpoint`; a nominal swarm of another space then flies its best
/// like Table 6.
pub fn fly(
    cfg: &Config,
    fam: Option<&Families>,
    spec: SwarmSpec,
    training: &[&Scenario],
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<SwarmRun> {
    let t = Instant::now();
    let space = Space::of(spec.space, cfg, fam)?;
    let cfg_b = equal_budget(cfg, space.dim());
    let scenarios = match spec.scenarios {
        Scenarios::Nominal => tuning_scenarios_of(cfg, fam, space.controller)?,
        Scenarios::Robust(_) => scenario_params(cfg, fam, space.controller, training)?,
    };
    let n = scenarios.len();
    let mut problem = TuneProblem::in_space(space.clone(), scenarios, &cfg_b, backend);
    problem.flown = opts.flown.clone();
    if spec.is_robust() {
        problem = problem.with_mining(cfg, fam, space.controller)?;
    }
    let checkpoint = opts.checkpoint.as_deref().map(|p| spec.checkpoint(p));
    let state = swarm(
        &cfg_b,
        &mut problem,
        &spec,
        checkpoint.as_deref(),
        opts,
        observers,
    )?;
    let (evaluations, steps_flown) = (problem.evaluations, problem.steps_flown);
    let swarm_s = t.elapsed().as_secs_f64();
    let (gains, controller) = space.controller(&state.best)?;
    let flown = if spec.is_robust() || spec.is_paper() {
        None
    } else {
        let (flight, metrics) = fly_point(cfg, fam, &space, &state.best)?;
        let mut payload = Vec::new();
        for &delta in &cfg.tune.payload_test {
            let mut c = cfg.clone();
            c.payload.delta = delta;
            payload.push((delta, fly_point(&c, fam, &space, &state.best)?.0));
        }
        Some(Flown {
            flight,
            metrics,
            payload,
        })
    };
    Ok(SwarmRun {
        flights: state.points * n,
        spec,
        space,
        state,
        gains,
        controller,
        scenarios: n,
        evaluations,
        steps_flown,
        swarm_s,
        flown,
    })
}
