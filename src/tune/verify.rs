//! `quadtune verify`'s workload: the config's tuning scenarios (or drawn
//! ensemble scenarios) with freshly
//! trained ANFIS, a random swarm (extreme and diverging gains included), flown
//! on a reference backend and another one, compared bit for bit.

use super::problem::{scenario_params, tuning_scenarios_of};
use super::space::Space;
use crate::backend::compare::{compare, random_swarm, Comparison};
use crate::backend::{Backend, Batch};
use crate::config::{Config, SpaceKind};
use crate::controllers::Families;
use crate::ensemble::{Scenario, Split};
use anyhow::Result;

/// Flies `n` random particles of search space `space` on the config's
/// tuning scenarios — or, with `ensemble = Some(k)`, on the first k training
/// scenarios `[ensemble]` draws — on both backends. `pid` and `anfis`
/// particles each fly their own controller.
pub fn verify(
    cfg: &Config,
    space: SpaceKind,
    n: usize,
    seed: u64,
    ensemble: Option<usize>,
    reference: &mut dyn Backend,
    other: &mut dyn Backend,
) -> Result<Comparison> {
    // A firmware's space flies no ANFIS: nothing to train.
    let (cfg, fam, sp) = if matches!(space, SpaceKind::Crazyflie | SpaceKind::Px4) {
        let mut cfg = cfg.clone();
        cfg.controller.cascade = space.cascade();
        let sp = Space::of(space, &cfg, None)?;
        (cfg, None, sp)
    } else {
        let fam = Families::train(cfg)?;
        let sp = Space::new(space, cfg, &fam)?;
        (cfg.clone(), Some(fam), sp)
    };
    let (cfg, fam) = (&cfg, fam.as_ref());
    let scenarios = match ensemble {
        None => tuning_scenarios_of(cfg, fam, sp.controller)?,
        Some(k) => {
            let drawn = crate::ensemble::sample::first(cfg, Split::Training, k);
            let refs: Vec<&Scenario> = drawn.iter().collect();
            scenario_params(cfg, fam, sp.controller, &refs)?
        }
    };
    let (gains, controllers) = match space {
        // The paper's swarm as it always was (extremes and divergences included).
        SpaceKind::Scaling => (
            random_swarm(n, seed, cfg.tune.lower, cfg.tune.upper),
            Vec::new(),
        ),
        _ => sp.flown(&sp.random_points(n, seed))?,
    };
    let batch = Batch::new(&scenarios, &gains).with_controllers(&controllers);
    let a = reference.run(&batch)?;
    let b = other.run(&batch)?;
    Ok(compare(&a, &b, n, scenarios.len()))
}
