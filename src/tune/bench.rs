//! `quadtune bench`'s workload: the default scenario's ANFIS+I flight with
//! freshly trained ANFIS (on a firmware cascade, its own defaults' flight:
//! no ANFIS to train), cut to a given number of steps — or an ensemble
//! batch: N scenarios drawn from `[ensemble]`, each cut the same way.

use crate::config::{Cascade, Config};
use crate::controllers::{flight_params, Controller, Families};
use crate::kernel::params::FlightParams;
use anyhow::Result;

/// The constants a bench flight uses: the default scenario, `steps` long.
/// `fam` is the paper cascade's trained ANFIS (`None` on a firmware one).
pub fn bench_params(cfg: &Config, fam: Option<&Families>, steps: u32) -> Result<FlightParams> {
    let mut c = cfg.clone();
    c.sim.horizon = steps as f64 * c.sim.dt;
    match cfg.controller.cascade {
        Cascade::Paper => flight_params(&c, Controller::AnfisI, fam),
        own => flight_params(&c, Controller::default_for(own), None),
    }
}

/// The first `n` training scenarios `cfg.ensemble` draws, `steps` long.
pub fn ensemble_bench_params(
    cfg: &Config,
    fam: Option<&Families>,
    n: usize,
    steps: u32,
) -> Result<Vec<FlightParams>> {
    crate::ensemble::sample::first(cfg, crate::ensemble::Split::Training, n)
        .iter()
        .map(|s| bench_params(&s.apply(cfg)?, fam, steps))
        .collect()
}
