//! The tuning problem: 12 gains → every scenario flown with ANFIS+I scaled
//! by them → the scenarios' costs aggregated (mean or max). One backend call
//! per swarm evaluation.

use crate::backend::{Backend, Batch};
use crate::config::{Aggregate, Config};
use crate::controllers::{flight_params, Controller, Families};
use crate::kernel::params::{FlightParams, Gains, PENALTY};
use crate::swarm::problem::BatchProblem;
use anyhow::{bail, Result};

/// Dimensions of the search: (Ge, Gd, Gu) × 4 families.
pub const DIMENSIONS: usize = 12;

pub struct TuneProblem<'a> {
    pub scenarios: Vec<FlightParams>,
    pub aggregate: Aggregate,
    pub lower: f64,
    pub upper: f64,
    pub backend: &'a mut dyn Backend,
    /// Flights flown so far.
    pub evaluations: usize,
    /// Particle-steps actually flown so far (diverged flights stop early).
    pub steps_flown: u64,
}

/// The flight constants of each tuning scenario (ANFIS+I, payload per scenario).
pub fn tuning_scenarios(cfg: &Config, fam: &Families) -> Result<Vec<FlightParams>> {
    cfg.tune
        .scenarios
        .iter()
        .map(|sc| {
            let mut c = cfg.clone();
            c.payload.delta = sc.payload;
            c.payload.at = sc.at;
            flight_params(&c, Controller::AnfisI, Some(fam))
        })
        .collect()
}

impl<'a> TuneProblem<'a> {
    pub fn new(
        cfg: &Config,
        fam: &Families,
        backend: &'a mut dyn Backend,
    ) -> Result<TuneProblem<'a>> {
        Ok(TuneProblem {
            scenarios: tuning_scenarios(cfg, fam)?,
            aggregate: cfg.cost.aggregate,
            lower: cfg.tune.lower,
            upper: cfg.tune.upper,
            backend,
            evaluations: 0,
            steps_flown: 0,
        })
    }
}

impl BatchProblem for TuneProblem<'_> {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![self.lower; DIMENSIONS], vec![self.upper; DIMENSIONS])
    }

    fn evaluate(&mut self, positions: &[Vec<f64>]) -> Result<Vec<f64>> {
        let gains: Vec<Gains> = positions
            .iter()
            .map(|p| std::array::from_fn(|i| p[i] as f32))
            .collect();
        let batch = Batch {
            scenarios: &self.scenarios,
            gains: &gains,
        };
        let results = self.backend.run_results(&batch)?;
        if results.len() != batch.pairs() {
            bail!(
                "backend returned {} results for {} flights",
                results.len(),
                batch.pairs()
            );
        }
        self.evaluations += results.len();
        self.steps_flown += results.iter().map(|r| r.steps_flown() as u64).sum::<u64>();
        let n_scenarios = self.scenarios.len();
        Ok(results
            .chunks(n_scenarios)
            .map(|per_particle| {
                let costs = per_particle.iter().map(|r| r.cost as f64);
                match self.aggregate {
                    Aggregate::Mean => costs.sum::<f64>() / n_scenarios as f64,
                    Aggregate::Max => costs.fold(f64::NEG_INFINITY, f64::max),
                }
            })
            .collect())
    }

    /// A diverged flight's penalty (≥ 1e30) makes the particle a failure.
    fn is_failure(&self, cost: f64) -> bool {
        cost >= PENALTY as f64
    }
}
