//! `quadtune bench`'s workload: the default scenario's ANFIS+I flight with
//! freshly trained ANFIS, cut to a given number of steps — or an ensemble
//! batch: N scenarios drawn from `[ensemble]`, each cut the same way.

use crate::config::Config;
use crate::controllers::{flight_params, Controller, Families};
use crate::kernel::params::FlightParams;
use anyhow::Result;

/// The constants a bench flight uses: the default scenario, `steps` long.
pub fn bench_params(cfg: &Config, fam: &Families, steps: u32) -> Result<FlightParams> {
    let mut c = cfg.clone();
    c.sim.horizon = steps as f64 * c.sim.dt;
    flight_params(&c, Controller::AnfisI, Some(fam))
}

/// The first `n` training scenarios `cfg.ensemble` draws, ANFIS+I, `steps` long.
pub fn ensemble_bench_params(
    cfg: &Config,
    fam: &Families,
    n: usize,
    steps: u32,
) -> Result<Vec<FlightParams>> {
    crate::ensemble::sample::first(cfg, crate::ensemble::Split::Training, n)
        .iter()
        .map(|s| bench_params(&s.apply(cfg)?, fam, steps))
        .collect()
}
