//! Beyond the paper (docs/design.md §12): the `pid` and `anfis` search spaces tuned on
//! the paper's scenarios with the same optimiser and the same budget in
//! flights, their controllers flown like Table 6's (nominal flight, payload
//! test) and reported beside it as PSO-PID and PSO-ANFIS. results.json stays
//! the paper's; these go to beyond.json and table.md.

use super::problem::{tuning_scenarios_of, TuneProblem};
use super::search::{sibling_checkpoint, swarm, RunOptions, Tuned};
use super::space::Space;
use crate::backend::Backend;
use crate::config::{Config, OptimizerKind, SpaceKind};
use crate::controllers::{flight_params, Families};
use crate::kernel::controller::ParticleController;
use crate::kernel::params::Gains;
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One space tuned beside the paper's, and its tuned controller flown.
pub struct SpaceRun {
    pub space: Space,
    pub state: Tuned,
    pub gains: Gains,
    /// The tuned controller (always `Some` for `pid` and `anfis`).
    pub controller: Option<ParticleController>,
    /// The nominal flight and its Table 6 metrics.
    pub flight: Recorded,
    pub metrics: Vec<(&'static str, StepMetrics)>,
    /// The payload test: (δ, flight).
    pub payload: Vec<(f64, Recorded)>,
    /// Flights this process flew (a resumed run counts only its own part).
    pub evaluations: usize,
    pub steps_flown: u64,
    pub swarm_s: f64,
    /// Flights of the whole search: points evaluated × scenarios.
    pub flights: usize,
}

/// `cfg` with the optimiser's length set so a `dim`-dimensional search
/// evaluates as many points as `cfg`'s does on the paper's 12 gains: PSO's
/// swarm does not depend on the dimension; CMA-ES's λ does (4 + ⌊3 ln n⌋),
/// so its generations become ⌊budget / λ⌋ (at least 1). A CMA-ES `x0` of one
/// value per scaling gain does not fit another space: its mean then starts
/// at the box's centre.
pub fn equal_budget(cfg: &Config, dim: usize) -> Config {
    let mut c = cfg.clone();
    if cfg.tune.optimizer == OptimizerKind::Cmaes {
        let (lambda, iterations) = cfg.optimizer_shape();
        cmaes_budget(&mut c, dim, lambda * iterations);
    }
    c
}

/// CMA-ES in a `dim`-dimensional space spending at most `budget` points:
/// ⌊budget / λ_dim⌋ generations (at least 1), and a per-gain `x0` that does
/// not fit `dim` dropped (the mean then starts at the box's centre).
pub fn cmaes_budget(c: &mut Config, dim: usize, budget: usize) {
    c.cmaes.iterations = (budget / c.cmaes.lambda_for(dim)).max(1);
    if c.cmaes.x0.len() > 1 && c.cmaes.x0.len() != dim {
        c.cmaes.x0.clear();
    }
}

/// The checkpoint of space `kind` beside the paper's: `checkpoint.json` →
/// `checkpoint_pid.json`.
pub fn space_checkpoint(path: &Path, kind: SpaceKind) -> PathBuf {
    sibling_checkpoint(path, kind.key())
}

/// A point's controller flown on `cfg`'s scenario, recorded, with its Table 6 metrics.
pub fn fly_point(
    cfg: &Config,
    fam: &Families,
    space: &Space,
    x: &[f64],
) -> Result<(Recorded, Vec<(&'static str, StepMetrics)>)> {
    let (gains, ctl) = space.controller(x)?;
    let mut params = flight_params(cfg, space.controller, Some(fam))?;
    if let Some(c) = ctl {
        params = c.apply(&params);
    }
    let flight = fly_recorded(&params, &gains);
    let metrics = flight.metrics(cfg);
    Ok((flight, metrics))
}

/// Tunes space `kind` on the paper's scenarios, then flies its best point.
pub fn tune_space(
    cfg: &Config,
    fam: &Families,
    kind: SpaceKind,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<SpaceRun> {
    let t = Instant::now();
    let space = Space::new(kind, cfg, fam)?;
    let cfg_b = equal_budget(cfg, space.dim());
    let scenarios = tuning_scenarios_of(cfg, fam, space.controller)?;
    let mut problem = TuneProblem::in_space(space.clone(), scenarios, &cfg_b, backend);
    let checkpoint = opts
        .checkpoint
        .as_deref()
        .map(|p| space_checkpoint(p, kind));
    let state = swarm(
        &cfg_b,
        &mut problem,
        &space.describe(),
        checkpoint.as_deref(),
        opts,
        observers,
    )?;
    let (evaluations, steps_flown) = (problem.evaluations, problem.steps_flown);
    let flights = state.points * problem.scenarios.len();
    let swarm_s = t.elapsed().as_secs_f64();
    let (gains, controller) = space.controller(&state.best)?;
    let (flight, metrics) = fly_point(cfg, fam, &space, &state.best)?;
    let mut payload = Vec::new();
    for &delta in &cfg.tune.payload_test {
        let mut c = cfg.clone();
        c.payload.delta = delta;
        payload.push((delta, fly_point(&c, fam, &space, &state.best)?.0));
    }
    Ok(SpaceRun {
        space,
        state,
        gains,
        controller,
        flight,
        metrics,
        payload,
        evaluations,
        steps_flown,
        swarm_s,
        flights,
    })
}

impl SpaceRun {
    /// Its tuned controller as validation flies it.
    pub fn contender(&self, robust: bool) -> super::validate::Contender {
        contender(&self.space, self.gains, self.controller, robust)
    }
}

/// A tuned point of `space` as validation flies it.
fn contender(
    space: &Space,
    gains: Gains,
    own: Option<ParticleController>,
    robust: bool,
) -> super::validate::Contender {
    super::validate::Contender {
        name: super::validate::space_contender(space.kind, robust),
        controller: space.controller,
        gains,
        own,
    }
}

/// One space tuned on the robust swarm's training scenarios.
pub struct RobustSpace {
    pub space: Space,
    pub state: Tuned,
    pub gains: Gains,
    pub controller: Option<ParticleController>,
    pub scenarios: usize,
    pub evaluations: usize,
    pub steps_flown: u64,
    /// Points evaluated × scenarios.
    pub flights: usize,
}

impl RobustSpace {
    pub fn contender(&self) -> super::validate::Contender {
        contender(&self.space, self.gains, self.controller, true)
    }
}

/// The checkpoint of space `kind`'s robust swarm: `checkpoint.json` →
/// `checkpoint_robust_pid.json`.
pub fn robust_space_checkpoint(path: &Path, kind: SpaceKind) -> PathBuf {
    sibling_checkpoint(path, &format!("robust_{}", kind.key()))
}

/// Tunes space `kind` on the ensemble's `training` scenarios (the robust
/// swarm's), with the same optimiser and flights as the robust scaling swarm.
pub fn tune_space_robust(
    cfg: &Config,
    fam: &Families,
    kind: SpaceKind,
    training: &[&crate::ensemble::Scenario],
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<RobustSpace> {
    let space = Space::new(kind, cfg, fam)?;
    let cfg_b = equal_budget(cfg, space.dim());
    let params = super::problem::scenario_params(cfg, fam, space.controller, training)?;
    let mut problem = TuneProblem::in_space(space.clone(), params, &cfg_b, backend).with_mining(
        cfg,
        fam,
        space.controller,
    )?;
    let checkpoint = opts
        .checkpoint
        .as_deref()
        .map(|p| robust_space_checkpoint(p, kind));
    let state = swarm(
        &cfg_b,
        &mut problem,
        &format!(
            "{} on {} ensemble scenarios",
            space.describe(),
            training.len()
        ),
        checkpoint.as_deref(),
        opts,
        observers,
    )?;
    let (gains, controller) = space.controller(&state.best)?;
    Ok(RobustSpace {
        flights: state.points * training.len(),
        scenarios: training.len(),
        evaluations: problem.evaluations,
        steps_flown: problem.steps_flown,
        space,
        state,
        gains,
        controller,
    })
}
