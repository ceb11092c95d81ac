//! The swarms a run flies, as values (docs/design.md §12). A [`SwarmSpec`]
//! — a space, its scenarios (nominal, or robust on the ensemble's training
//! set) and an optimiser — names everything about its swarm: the checkpoint
//! id and file, the console label, the figure's title and file, the results
//! key and the controller it tunes. [`fly`] runs one spec to the end.

use super::problem::{scenario_params, tuning_scenarios_of, TuneProblem};
use super::search::{sibling_checkpoint, swarm, RunOptions, Tuned};
use super::space::Space;
use crate::backend::Backend;
use crate::config::{Config, OptimizerKind, SpaceKind};
use crate::controllers::{flight_params, Controller, Families};
use crate::ensemble::Scenario;
use crate::kernel::controller::ParticleController;
use crate::kernel::params::Gains;
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::Result;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scenarios a swarm's every point flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenarios {
    /// `[tune] scenarios` (the paper's nominal flight by default).
    Nominal,
    /// The ensemble's n training scenarios, with `cost.aggregate`.
    Robust(usize),
}

/// One swarm: what it searches, on which scenarios, with which optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SwarmSpec {
    pub space: SpaceKind,
    pub scenarios: Scenarios,
    pub optimizer: OptimizerKind,
}

impl SwarmSpec {
    /// The swarms `tune` flies on `cfg`, in flight order: the paper's
    /// space first, then the others of `tune.spaces` in their order;
    /// nominal ones, then (with `training` ensemble scenarios) robust ones.
    pub fn plan(cfg: &Config, training: usize) -> Vec<SwarmSpec> {
        let spaces = std::iter::once(SpaceKind::Scaling).chain(
            cfg.tune
                .spaces
                .iter()
                .copied()
                .filter(|s| *s != SpaceKind::Scaling),
        );
        let spaces: Vec<SpaceKind> = spaces.collect();
        let mut plan: Vec<SwarmSpec> = spaces
            .iter()
            .map(|&space| SwarmSpec {
                space,
                scenarios: Scenarios::Nominal,
                optimizer: cfg.tune.optimizer,
            })
            .collect();
        if training > 0 {
            plan.extend(spaces.iter().map(|&space| SwarmSpec {
                space,
                scenarios: Scenarios::Robust(training),
                optimizer: cfg.tune.optimizer,
            }));
        }
        plan
    }

    pub fn is_robust(&self) -> bool {
        matches!(self.scenarios, Scenarios::Robust(_))
    }

    /// The paper's swarm: the scaling gains on the nominal scenarios.
    pub fn is_paper(&self) -> bool {
        self.space == SpaceKind::Scaling && !self.is_robust()
    }

    /// The controller a point of this swarm is (PSO-ANFIS+I, PSO-PID, …).
    pub fn controller(&self) -> Controller {
        Controller::tuned_in(self.space)
    }

    /// For people, on the console and in the report: "scaling · PSO ·
    /// nominal", "pid · CMA-ES · robust on 64 scenarios".
    pub fn label(&self) -> String {
        let what = match self.scenarios {
            Scenarios::Nominal => "nominal".to_string(),
            Scenarios::Robust(n) => format!("robust on {n} scenarios"),
        };
        format!("{} · {} · {what}", self.space, self.optimizer.name())
    }

    /// The checkpoint's problem id in a `dim`-dimensional space:
    /// "scaling (12 dimensions)", "pid (12 dimensions) on 64 ensemble
    /// scenarios with cmaes" (the paper's optimiser is not named).
    pub fn checkpoint_id(&self, dim: usize) -> String {
        let mut id = format!("{} ({dim} dimensions)", self.space);
        if let Scenarios::Robust(n) = self.scenarios {
            id += &format!(" on {n} ensemble scenarios");
        }
        if self.optimizer != OptimizerKind::PAPER {
            id += &format!(" with {}", self.optimizer.key());
        }
        id
    }

    /// What its files add to a name: "" for the paper's swarm, "_pid",
    /// "_robust", "_robust_anfis" (checkpoints, convergence figures, data).
    pub fn suffix(&self) -> String {
        let robust = if self.is_robust() { "_robust" } else { "" };
        let space = if self.space == SpaceKind::Scaling {
            String::new()
        } else {
            format!("_{}", self.space)
        };
        format!("{robust}{space}")
    }

    /// Its checkpoint beside the paper swarm's `base` (`checkpoint.json` →
    /// `checkpoint_robust_pid.json`).
    pub fn checkpoint(&self, base: &Path) -> PathBuf {
        match self.suffix().strip_prefix('_') {
            Some(s) => sibling_checkpoint(base, s),
            None => base.to_path_buf(),
        }
    }

    /// Its tuned controller's key in results.json's held-out and stress
    /// tables: "PSO-ANFIS+I (nominal)", "PSO-PID (robust)".
    pub fn results_key(&self) -> String {
        let how = if self.is_robust() {
            "robust"
        } else {
            "nominal"
        };
        format!("{} ({how})", self.controller().name())
    }
}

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

impl SwarmRun {
    /// Its tuned controller as validation flies it.
    pub fn contender(&self) -> super::validate::Contender {
        super::validate::Contender {
            name: self.spec.results_key(),
            controller: self.space.controller,
            gains: self.gains,
            own: self.controller,
        }
    }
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

/// Flies `spec`'s swarm to the end on `backend` (`training`: the ensemble's
/// training scenarios, for a robust spec), its checkpoint beside
/// `opts.checkpoint`; a nominal swarm of another space then flies its best
/// like Table 6.
pub fn fly(
    cfg: &Config,
    fam: &Families,
    spec: SwarmSpec,
    training: &[&Scenario],
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<SwarmRun> {
    let t = Instant::now();
    let space = Space::new(spec.space, cfg, fam)?;
    let cfg_b = equal_budget(cfg, space.dim());
    let scenarios = match spec.scenarios {
        Scenarios::Nominal => tuning_scenarios_of(cfg, fam, space.controller)?,
        Scenarios::Robust(_) => scenario_params(cfg, fam, space.controller, training)?,
    };
    let n = scenarios.len();
    let mut problem = TuneProblem::in_space(space.clone(), scenarios, &cfg_b, backend);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_names_its_files_label_and_key_from_its_parts() {
        let cfg = Config::default();
        let plan = SwarmSpec::plan(&cfg, 64);
        let names: Vec<(String, String, String)> = plan
            .iter()
            .map(|s| (s.suffix(), s.label(), s.results_key()))
            .collect();
        assert_eq!(
            names[0],
            (
                "".into(),
                "scaling · PSO · nominal".into(),
                "PSO-ANFIS+I (nominal)".into()
            )
        );
        assert_eq!(plan.len(), 2 * cfg.tune.spaces.len());
        let robust_pid = SwarmSpec {
            space: SpaceKind::Pid,
            scenarios: Scenarios::Robust(64),
            optimizer: OptimizerKind::Cmaes,
        };
        assert_eq!(robust_pid.label(), "pid · CMA-ES · robust on 64 scenarios");
        assert_eq!(robust_pid.results_key(), "PSO-PID (robust)");
        assert_eq!(
            robust_pid.checkpoint_id(12),
            "pid (12 dimensions) on 64 ensemble scenarios with cmaes"
        );
        assert_eq!(
            robust_pid.checkpoint(Path::new("o/checkpoint.json")),
            Path::new("o/checkpoint_robust_pid.json")
        );
        assert_eq!(plan[0].checkpoint_id(12), "scaling (12 dimensions)");
        assert_eq!(
            plan[0].checkpoint(Path::new("o/checkpoint.json")),
            Path::new("o/checkpoint.json")
        );
        // No ensemble: nominal swarms only.
        assert!(SwarmSpec::plan(&cfg, 0).iter().all(|s| !s.is_robust()));
    }
}
