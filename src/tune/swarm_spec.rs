//! The swarms a run flies, as values (docs/design.md §12). A [`SwarmSpec`]
//! — a space, its scenarios (nominal, or robust on the ensemble's training
//! set) and an optimiser — names everything about its swarm: the checkpoint
//! id and file, the console label, the figure's title and file, the results
//! key and the controller it tunes.

use crate::config::{Config, OptimizerKind, SpaceKind};
use crate::controllers::Controller;
use std::path::{Path, PathBuf};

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
        results_key(self.space, self.is_robust())
    }
}

/// The results key of `space`'s controller tuned nominally or robustly.
pub fn results_key(space: SpaceKind, robust: bool) -> String {
    let how = if robust { "robust" } else { "nominal" };
    format!("{} ({how})", Controller::tuned_in(space).name())
}

/// `checkpoint.json` → `checkpoint_{suffix}.json`.
fn sibling_checkpoint(path: &Path, suffix: &str) -> PathBuf {
    crate::fsutil::restemmed(path, |stem| format!("{stem}_{suffix}"))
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
