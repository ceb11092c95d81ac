//! Held-out validation and the stress set (docs/design.md §11): every controller flown
//! on scenarios the tuner never saw, one backend batch per controller.
//!
//! Per-channel ITAE comes from the same kernel: a flight's cost with the
//! weights one-hot on a channel is that channel's ITAE (its divergence does
//! not depend on the weights), so each scenario is flown once weighted and
//! once per reported channel, all in the controller's one batch.

use crate::backend::{Backend, Batch, FlightResult};
use crate::config::Config;
use crate::controllers::{Controller, Families};
use crate::ensemble::Scenario;
use crate::kernel::params::{FlightParams, Gains, UNIT_GAINS};
use anyhow::{bail, Result};

/// The reported channels of a held-out flight, with their kernel channel
/// index (x, y, z, ψ).
pub const HOLDOUT_CHANNELS: [(&str, usize); 4] = [("x", 0), ("y", 1), ("z", 2), ("psi", 5)];

/// Validation's controllers, in report order (results.json keys). The
/// PSO-PID and PSO-ANFIS ones fly when `tune.spaces` tunes those spaces
/// (robust: with `[ensemble]` training scenarios).
pub const CONTENDERS: [&str; 9] = [
    "PID",
    "ANFIS",
    "ANFIS+I",
    "PSO-ANFIS+I (nominal)",
    "PSO-ANFIS+I (robust)",
    "PSO-PID (nominal)",
    "PSO-PID (robust)",
    "PSO-ANFIS (nominal)",
    "PSO-ANFIS (robust)",
];

/// The results.json key of space `kind`'s controller tuned nominally or robustly.
pub fn space_contender(kind: crate::config::SpaceKind, robust: bool) -> &'static str {
    use crate::config::SpaceKind::*;
    match (kind, robust) {
        (Scaling, false) => CONTENDERS[3],
        (Scaling, true) => CONTENDERS[4],
        (Pid, false) => CONTENDERS[5],
        (Pid, true) => CONTENDERS[6],
        (Anfis, false) => CONTENDERS[7],
        (Anfis, true) => CONTENDERS[8],
    }
}

/// A controller as validation flies it.
#[derive(Debug, Clone)]
pub struct Contender {
    /// results.json key: "PID", …, "PSO-ANFIS+I (nominal)", "PSO-ANFIS+I (robust)".
    pub name: &'static str,
    pub controller: Controller,
    pub gains: Gains,
    /// The PID gains and ANFIS flown in place of the scenario's (a point of
    /// the `pid` or `anfis` space).
    pub own: Option<crate::kernel::controller::ParticleController>,
}

/// Table 4's PID, the ANFIS, ANFIS+I, the nominal-tuned PSO-ANFIS+I and,
/// when a robust swarm ran, the robust-tuned one.
pub fn contenders(nominal: &Gains, robust: Option<&Gains>) -> Vec<Contender> {
    let mut v = vec![
        Contender {
            name: CONTENDERS[0],
            controller: Controller::Pid,
            gains: UNIT_GAINS,
            own: None,
        },
        Contender {
            name: CONTENDERS[1],
            controller: Controller::Anfis,
            gains: UNIT_GAINS,
            own: None,
        },
        Contender {
            name: CONTENDERS[2],
            controller: Controller::AnfisI,
            gains: UNIT_GAINS,
            own: None,
        },
        Contender {
            name: CONTENDERS[3],
            controller: Controller::PsoAnfisI,
            gains: *nominal,
            own: None,
        },
    ];
    if let Some(g) = robust {
        v.push(Contender {
            name: CONTENDERS[4],
            controller: Controller::PsoAnfisI,
            gains: *g,
            own: None,
        });
    }
    v
}

/// One controller's flights on a set, per scenario.
#[derive(Debug, Clone)]
pub struct SetFlights {
    pub name: &'static str,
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
    fam: &Families,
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
            name: c.name,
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
