//! The optimisers `tune`, `study` and `optimize` run: one entry each, and
//! every key, name, settings section and budget rule is read here
//! (docs/design.md §12). A new solver is its file under `swarm/`, its
//! settings in [`super::Config`], its entry here and its arm in
//! `tune::search::swarm`.

use super::Config;
use crate::keyed::{keyed, Keyed};

/// Which optimiser: see [`OPTIMIZERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OptimizerKind {
    Pso,
    Cmaes,
}

/// One optimiser's entry.
pub struct Optimizer {
    pub kind: OptimizerKind,
    /// The config and command-line spelling (`tune.optimizer`, `--optimizer`).
    pub key: &'static str,
    /// The name for people (console, report, figures).
    pub name: &'static str,
    /// One line for `--help`.
    pub help: &'static str,
    /// The config section holding its settings.
    pub section: &'static str,
    /// (points per iteration, iterations) of `cfg`'s settings in a
    /// `dim`-dimensional space.
    pub shape: fn(&Config, usize) -> (usize, usize),
    /// Sets `cfg`'s length so that a `dim`-dimensional search evaluates at
    /// most `budget` points (at least one iteration).
    pub fit_budget: fn(&mut Config, usize, usize),
    /// Whether `tune.prune` prunes its flights and `[ensemble] mining`
    /// can re-score its personal bests (a swarm's; CMA-ES has none).
    pub keeps_personal_bests: bool,
}

/// The catalogue, in [`OptimizerKind`]'s order.
pub const OPTIMIZERS: [Optimizer; 2] = [
    Optimizer {
        kind: OptimizerKind::Pso,
        key: "pso",
        name: "PSO",
        help: "The particle swarm ([pso]; SPSO-2011 constants, the paper's)",
        section: "pso",
        // The swarm's size does not depend on the dimension.
        shape: |c, _| (c.pso.particles, c.pso.iterations),
        fit_budget: |c, _, budget| c.pso.iterations = (budget / c.pso.particles).max(1),
        keeps_personal_bests: true,
    },
    Optimizer {
        kind: OptimizerKind::Cmaes,
        key: "cmaes",
        name: "CMA-ES",
        help: "Hansen's (μ/μ_w, λ)-CMA-ES ([cmaes])",
        section: "cmaes",
        // λ = 4 + ⌊3 ln n⌋ by default: generations follow the dimension.
        shape: |c, dim| (c.cmaes.lambda_for(dim), c.cmaes.iterations),
        fit_budget: |c, dim, budget| {
            c.cmaes.iterations = (budget / c.cmaes.lambda_for(dim)).max(1);
            // A per-gain x0 does not fit another space: the mean then
            // starts at the box's centre.
            if c.cmaes.x0.len() > 1 && c.cmaes.x0.len() != dim {
                c.cmaes.x0.clear();
            }
        },
        keeps_personal_bests: false,
    },
];

impl Keyed for OptimizerKind {
    const WHAT: &'static str = "optimizer";
    const ALL: &'static [OptimizerKind] = &[OptimizerKind::Pso, OptimizerKind::Cmaes];

    fn key(self) -> &'static str {
        self.entry().key
    }

    fn help(self) -> &'static str {
        self.entry().help
    }
}

keyed!(OptimizerKind);

impl OptimizerKind {
    /// The paper's optimiser (results.json names any other).
    pub const PAPER: OptimizerKind = OptimizerKind::Pso;

    pub fn entry(self) -> &'static Optimizer {
        &OPTIMIZERS[self as usize]
    }

    pub fn name(self) -> &'static str {
        self.entry().name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_is_in_the_enum_s_order_and_every_budget_rule_fits() {
        let cfg = Config::default();
        for (i, o) in OPTIMIZERS.iter().enumerate() {
            assert_eq!(o.kind as usize, i, "{} out of order", o.key);
            assert_eq!(OptimizerKind::from_key(o.key), Ok(o.kind));
            for dim in [1, 12, 172] {
                let mut c = cfg.clone();
                (o.fit_budget)(&mut c, dim, 1000);
                let (per, iterations) = (o.shape)(&c, dim);
                assert!(
                    per * iterations <= 1000 && iterations >= 1,
                    "{} in {dim}-D",
                    o.key
                );
            }
        }
        assert!(OptimizerKind::from_key("adam")
            .unwrap_err()
            .contains("expected: pso, cmaes"));
    }
}
