//! `quadtune verify`'s workload: the config's tuning scenarios (or drawn
//! ensemble scenarios) with freshly
//! trained ANFIS, a random swarm (extreme and diverging gains included), flown
//! on a reference backend and another one, compared bit for bit.

use super::problem::{scenario_params, tuning_scenarios};
use crate::backend::compare::{compare, random_swarm, Comparison};
use crate::backend::{Backend, Batch};
use crate::config::Config;
use crate::controllers::Controller;
use crate::controllers::Families;
use crate::ensemble::{Scenario, Split};
use anyhow::Result;

/// Flies `n` random particles on the config's tuning scenarios — or, with
/// `ensemble = Some(k)`, on the first k training scenarios `[ensemble]`
/// draws — on both backends.
pub fn verify(
    cfg: &Config,
    n: usize,
    seed: u64,
    ensemble: Option<usize>,
    reference: &mut dyn Backend,
    other: &mut dyn Backend,
) -> Result<Comparison> {
    let fam = Families::train(cfg)?;
    let scenarios = match ensemble {
        None => tuning_scenarios(cfg, &fam)?,
        Some(k) => {
            let drawn = crate::ensemble::sample::first(cfg, Split::Training, k);
            let refs: Vec<&Scenario> = drawn.iter().collect();
            scenario_params(cfg, &fam, Controller::AnfisI, &refs)?
        }
    };
    let gains = random_swarm(n, seed, cfg.tune.lower, cfg.tune.upper);
    let batch = Batch {
        scenarios: &scenarios,
        gains: &gains,
    };
    let a = reference.run(&batch)?;
    let b = other.run(&batch)?;
    Ok(compare(&a, &b, n, scenarios.len()))
}
