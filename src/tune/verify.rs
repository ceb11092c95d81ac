//! `quadtune verify`'s workload: the config's tuning scenarios with freshly
//! trained ANFIS, a random swarm (extreme and diverging gains included), flown
//! on a reference backend and another one, compared bit for bit.

use super::problem::tuning_scenarios;
use crate::backend::compare::{compare, random_swarm, Comparison};
use crate::backend::{Backend, Batch};
use crate::config::Config;
use crate::controllers::Families;
use anyhow::Result;

/// Flies `n` random particles on the config's tuning scenarios on both backends.
pub fn verify(
    cfg: &Config,
    n: usize,
    seed: u64,
    reference: &mut dyn Backend,
    other: &mut dyn Backend,
) -> Result<Comparison> {
    let fam = Families::train(cfg)?;
    let scenarios = tuning_scenarios(cfg, &fam)?;
    let gains = random_swarm(n, seed, cfg.tune.lower, cfg.tune.upper);
    let batch = Batch {
        scenarios: &scenarios,
        gains: &gains,
    };
    let a = reference.run(&batch)?;
    let b = other.run(&batch)?;
    Ok(compare(&a, &b, n, scenarios.len()))
}
