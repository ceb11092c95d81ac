//! What a tune can cost, known before it flies: every swarm's most
//! particle-steps — each point it evaluates flown on its largest training
//! set (the mined scenarios at their cap) to the horizon. Pruning and
//! divergence only take away from it, so it bounds the time a run takes at
//! a given rate (`tune` and `study` print it; the progress bar's ETA
//! counts down from it with the steps actually flown).

use super::swarm_spec::{Scenarios, SwarmSpec};
use crate::config::{Cascade, Config};

/// One swarm's share.
#[derive(Debug, Clone, PartialEq)]
pub struct SwarmBudget {
    pub label: String,
    /// Points it evaluates (the optimiser's budget rule gives every space
    /// the paper's number: population × iterations).
    pub points: u64,
    /// Scenarios a point flies at most.
    pub scenarios: u64,
    /// Particle-steps: points × scenarios × steps per flight.
    pub steps: u64,
}

/// The most mined scenarios a robust PSO swarm's training set holds.
fn mined_cap(cfg: &Config) -> u64 {
    if cfg.ensemble.mining.pool > 0 {
        cfg.ensemble.mining.cap as u64
    } else {
        0
    }
}

/// Every swarm of a tune of a config.
#[derive(Debug, Clone, PartialEq)]
pub struct Budget {
    pub swarms: Vec<SwarmBudget>,
}

impl Budget {
    /// The swarms `tune` flies for `cfg` (the paper's pipeline's plan, or a
    /// firmware cascade's nominal and robust swarm).
    pub fn of(cfg: &Config) -> Budget {
        let training = cfg.ensemble.training;
        let specs: Vec<SwarmSpec> = if cfg.controller.cascade == Cascade::Paper {
            SwarmSpec::plan(cfg, training)
        } else {
            let space = crate::config::SpaceKind::ALL
                .into_iter()
                .find(|s| s.cascade() == cfg.controller.cascade)
                .expect("every firmware cascade has its space");
            std::iter::once(Scenarios::Nominal)
                .chain((training > 0).then_some(Scenarios::Robust(training)))
                .map(|scenarios| SwarmSpec {
                    space,
                    scenarios,
                    optimizer: cfg.tune.optimizer,
                })
                .collect()
        };
        Budget::of_specs(cfg, &specs)
    }

    /// `specs` flown on `cfg`.
    pub fn of_specs(cfg: &Config, specs: &[SwarmSpec]) -> Budget {
        let (per, iterations) = cfg.optimizer_shape();
        let points = (per * iterations) as u64;
        let mined = mined_cap(cfg);
        let swarms = specs
            .iter()
            .map(|s| {
                let scenarios = match s.scenarios {
                    Scenarios::Nominal => cfg.tune.scenarios.len() as u64,
                    Scenarios::Robust(n) => n as u64 + mined,
                };
                SwarmBudget {
                    label: s.label(),
                    points,
                    scenarios,
                    steps: points * scenarios * cfg.steps() as u64,
                }
            })
            .collect();
        Budget { swarms }
    }

    /// The most particle-steps of all swarms.
    pub fn steps(&self) -> u64 {
        self.swarms.iter().map(|s| s.steps).sum()
    }

    /// A `study`'s runs: every space × optimiser × seed, each
    /// `study.flights` points on the training scenarios (or the nominal
    /// flight), mined scenarios at their cap for PSO.
    pub fn of_study(cfg: &Config) -> Budget {
        let st = &cfg.study;
        let training = cfg.ensemble.training as u64;
        let mut swarms = Vec::new();
        for space in &st.spaces {
            for opt in &st.optimizers {
                // Mining is PSO's.
                let mined = if *opt == crate::config::OptimizerKind::Pso {
                    mined_cap(cfg)
                } else {
                    0
                };
                let scenarios = if training > 0 {
                    training + mined
                } else {
                    cfg.tune.scenarios.len() as u64
                };
                for seed in 0..st.seeds {
                    swarms.push(SwarmBudget {
                        label: format!("{space} · {} · seed {seed}", opt.name()),
                        points: st.flights as u64,
                        scenarios,
                        steps: st.flights as u64 * scenarios * cfg.steps() as u64,
                    });
                }
            }
        }
        Budget { swarms }
    }

    /// The plan as one line: "at most 1.23e10 particle-steps in 6 swarms
    /// (scaling · PSO · nominal 7.50e7, …)" — each swarm named when there
    /// are few.
    pub fn describe(&self) -> String {
        let n = self.swarms.len();
        let each = if n <= 8 {
            let e: Vec<String> = self
                .swarms
                .iter()
                .map(|s| format!("{} {:.2e}", s.label, s.steps as f64))
                .collect();
            format!(" ({})", e.join(", "))
        } else {
            String::new()
        };
        format!(
            "at most {:.2e} particle-steps in {n} swarm{}{each}",
            self.steps() as f64,
            if n == 1 { "" } else { "s" },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_s_swarm_flies_at_most_its_points_on_its_one_flight() {
        let cfg = Config::default();
        let b = Budget::of(&cfg);
        let (per, it) = cfg.optimizer_shape();
        let paper = &b.swarms[0];
        assert_eq!(paper.points, (per * it) as u64);
        assert_eq!(
            paper.steps,
            paper.points * cfg.tune.scenarios.len() as u64 * cfg.steps() as u64
        );
        assert_eq!(b.swarms.len(), SwarmSpec::plan(&cfg, 0).len());
        assert!(b.describe().starts_with("at most "), "{}", b.describe());
    }

    #[test]
    fn a_robust_swarm_counts_its_mined_scenarios_at_their_cap() {
        let mut cfg = Config::default();
        cfg.ensemble.training = 64;
        cfg.ensemble.mining.pool = 256;
        cfg.ensemble.mining.cap = 24;
        let b = Budget::of(&cfg);
        let robust: Vec<_> = b.swarms.iter().filter(|s| s.scenarios == 88).collect();
        assert_eq!(robust.len(), b.swarms.len() / 2, "{b:?}");
    }
}
