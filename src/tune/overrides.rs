//! The options `quadtune tune` (and the Python `quadtune.tune`) lay over a
//! configuration: one place, so both apply them alike.

use crate::config::{Config, OptimizerKind, SpaceKind};

/// `--particles`, `--iterations`, `--seed`, `--optimizer`, `--space`,
/// `--ensemble`, `--holdout`, `--prune`.
#[derive(Debug, Clone, Default)]
pub struct TuneOverrides {
    /// pso.particles.
    pub particles: Option<usize>,
    /// pso.iterations.
    pub iterations: Option<usize>,
    /// pso.seed and cmaes.seed.
    pub seed: Option<u64>,
    pub optimizer: Option<OptimizerKind>,
    /// tune.spaces: `scaling` always runs first; empty = the config's.
    pub spaces: Vec<SpaceKind>,
    /// ensemble.training.
    pub ensemble: Option<usize>,
    /// ensemble.holdout.
    pub holdout: Option<usize>,
    /// tune.prune.
    pub prune: Option<bool>,
}

impl TuneOverrides {
    /// Writes the overrides into `cfg` (validate it afterwards).
    pub fn apply(&self, cfg: &mut Config) {
        if let Some(p) = self.particles {
            cfg.pso.particles = p;
        }
        if let Some(i) = self.iterations {
            cfg.pso.iterations = i;
        }
        if let Some(s) = self.seed {
            cfg.pso.seed = s;
            cfg.cmaes.seed = s;
        }
        if let Some(o) = self.optimizer {
            cfg.tune.optimizer = o;
        }
        if !self.spaces.is_empty() {
            let mut spaces = vec![SpaceKind::Scaling];
            for s in &self.spaces {
                if !spaces.contains(s) {
                    spaces.push(*s);
                }
            }
            cfg.tune.spaces = spaces;
        }
        if let Some(n) = self.ensemble {
            cfg.ensemble.training = n;
        }
        if let Some(m) = self.holdout {
            cfg.ensemble.holdout = m;
        }
        if let Some(p) = self.prune {
            cfg.tune.prune = p;
        }
    }
}
