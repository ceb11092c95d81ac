//! Held-out validation and the stress set (docs/design.md §11): every controller flown
//! on scenarios the tuner never saw, one backend batch per controller.
//!
//! Per-channel ITAE comes from the same kernel: a flight's cost with the
//! weights one-hot on a channel is that channel's ITAE (its divergence does
//! not depend on the weights), so each scenario is flown once weighted and
//! once per reported channel, all in the controller's one batch.

use super::swarm_spec::results_key;
use super::swarms::SwarmRun;
use crate::backend::{Backend, Batch, FlightResult};
use crate::config::{Config, SpaceKind};
use crate::controllers::{Controller, Families};
use crate::ensemble::Scenario;
use crate::kernel::params::{FlightParams, Gains, UNIT_GAINS};
use anyhow::{bail, Result};

/// The reported channels of a held-out flight, with their kernel channel
/// index (x, y, z, ψ).
pub const HOLDOUT_CHANNELS: [(&str, usize); 4] = [("x", 0), ("y", 1), ("z", 2), ("psi", 5)];

/// Validation's controllers in report order (results.json's keys): the
/// untuned ones of Table 6, then per space its controller tuned nominally
/// and robustly ("PSO-PID (nominal)", "PSO-PID (robust)").
pub fn contender_names() -> Vec<String> {
    let untuned = untuned().map(|c| c.name().to_string());
    let tuned = SpaceKind::PAPER
        .into_iter()
        .flat_map(|space| [false, true].map(|robust| results_key(space, robust)));
    untuned.chain(tuned).collect()
}

/// Table 6's controllers that nothing tunes (PID, ANFIS, ANFIS+I).
fn untuned() -> impl Iterator<Item = Controller> {
    Controller::table6().filter(|c| !c.is_tuned())
}

/// A controller as validation flies it.
#[derive(Debug, Clone)]
pub struct Contender {
    /// results.json key: "PID", …, "PSO-ANFIS+I (nominal)", "PSO-PID (robust)".
    pub name: String,
    pub controller: Controller,
    pub gains: Gains,
    /// The PID gains and ANFIS flown in place of the scenario's (a point of
    /// the `pid` or `anfis` space).
    pub own: Option<crate::kernel::controller::ParticleController>,
}

/// Table 4's PID, the ANFIS and ANFIS+I, then every swarm's tuned
/// controller: the paper's space's first (nominal, robust), then the others'.
pub fn contenders(swarms: &[SwarmRun]) -> Vec<Contender> {
    let mut tuned: Vec<&SwarmRun> = swarms.iter().collect();
    tuned.sort_by_key(|s| s.spec.space != SpaceKind::Scaling);
    untuned()
        .map(|controller| Contender {
            name: controller.name().to_string(),
            controller,
            gains: UNIT_GAINS,
            own: None,
        })
        .chain(tuned.into_iter().map(contender))
        .collect()
}

/// A swarm's tuned controller as validation flies it.
pub fn contender(s: &SwarmRun) -> Contender {
    Contender {
        name: s.spec.results_key(),
        controller: s.space.controller,
        gains: s.gains,
        own: s.controller,
    }
}

/// One controller's flights on a set, per scenario.
#[derive(Debug, Clone)]
pub struct SetFlights {
    pub name: String,
    /// The weighted flight (cost = weighted ITAE, or the divergence penalty).
    pub weighted: Vec<FlightResult>,
    /// Per scenario, the ITAE of x, y, z, ψ (penalty when diverged); empty
    /// when not asked for.
    pub channels: Vec<[f32; 4]>,
}

impl SetFlights {
    pub fn diverged(&self) -> usize {
        self.weighted
            .iter()
            .filter(|r| r.status == crate::kernel::flight::Status::Diverged)
            .count()
    }
}

/// Flies every contender on every scenario, with per-channel ITAE when
/// `per_channel`. Returns (flights per contender, particle-steps flown).
pub fn fly_set(
    cfg: &Config,
    fam: Option<&Families>,
    backend: &mut dyn Backend,
    contenders: &[Contender],
    scenarios: &[&Scenario],
    per_channel: bool,
) -> Result<(Vec<SetFlights>, u64)> {
    let n = scenarios.len();
    let mut out = Vec::with_capacity(contenders.len());
    let mut steps = 0u64;
    if n == 0 {
        return Ok((out, 0));
    }
    for c in contenders {
        let mut weighted = super::problem::scenario_params(cfg, fam, c.controller, scenarios)?;
        if let Some(own) = &c.own {
            weighted = weighted.iter().map(|p| own.apply(p)).collect();
        }
        let mut params: Vec<FlightParams> = weighted.clone();
        if per_channel {
            for &(_, ch) in &HOLDOUT_CHANNELS {
                params.extend(weighted.iter().map(|p| one_hot(p, ch)));
            }
        }
        let batch = Batch {
            controllers: &[],
            thresholds: &[],
            scenarios: &params,
            gains: std::slice::from_ref(&c.gains),
        };
        let r = backend.run_results(&batch)?;
        if r.len() != params.len() {
            bail!(
                "backend returned {} results for {} flights",
                r.len(),
                params.len()
            );
        }
        steps += r.iter().map(|f| f.steps_flown() as u64).sum::<u64>();
        let channels = if per_channel {
            (0..n)
                .map(|k| std::array::from_fn(|i| r[(i + 1) * n + k].cost))
                .collect()
        } else {
            Vec::new()
        };
        out.push(SetFlights {
            name: c.name.clone(),
            weighted: r[..n].to_vec(),
            channels,
        });
    }
    Ok((out, steps))
}

/// `p` with the ITAE weights one-hot on channel `ch`.
fn one_hot(p: &FlightParams, ch: usize) -> FlightParams {
    let mut q = *p;
    q.weights = [0.0; 8];
    q.weights[ch] = 1.0;
    q
}
