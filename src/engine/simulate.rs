//! One recorded flight, as `quadtune simulate` flies it: one of the paper's
//! controllers with the config's `[scaling]`, or a point of a search space
//! (its tuned controller: PSO-ANFIS+I, PSO-PID or PSO-ANFIS), on the
//! config's flight or on one scenario of an ensemble.json.

use crate::config::{Config, SpaceKind};
use crate::controllers::{config_gains, flight_params, Controller, Families};
use crate::error::{bad, bad_input};
use crate::kernel::flight::Status;
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::tune::beyond::fly_point;
use crate::tune::space::Space;
use anyhow::Result;

/// A recorded flight and its Table 6 metrics.
pub struct Simulation {
    /// The controller's name as the CLI writes it (`pid`, `anfis-i`, or the
    /// space's tuned controller for a point: `pso-anfis-i`, `pso-pid`, `pso-anfis`).
    pub controller: String,
    pub flight: Recorded,
    pub metrics: Vec<(&'static str, StepMetrics)>,
    /// The ensemble scenario flown, if any.
    pub scenario: Option<String>,
}

impl Simulation {
    pub fn status(&self) -> &'static str {
        self.flight.last.status().map_or("unknown", Status::name)
    }
}

fn controller(key: &str) -> Result<Controller> {
    [Controller::Pid, Controller::Anfis, Controller::AnfisI]
        .into_iter()
        .find(|c| c.key() == key)
        .ok_or_else(|| {
            bad(format!(
                "unknown controller '{key}' (expected: pid, anfis, anfis-i)"
            ))
        })
}

fn point_controller(space: SpaceKind) -> &'static str {
    match space {
        SpaceKind::Scaling => "pso-anfis-i",
        SpaceKind::Pid => "pso-pid",
        SpaceKind::Anfis => "pso-anfis",
    }
}

/// Flies `controller` (or, with `point`, the point of `space`) over `cfg`,
/// on scenario `scenario` (`OUT:K` of a tune output or `FILE:K` of an ensemble.json) when given.
pub fn simulate(
    cfg: &Config,
    controller_key: Option<&str>,
    point: Option<&[f64]>,
    space: SpaceKind,
    scenario: Option<&str>,
) -> Result<Simulation> {
    let (cfg, scenario) = match scenario {
        Some(spec) => {
            let s = crate::ensemble::Ensemble::pick(spec)?;
            (s.apply(cfg).map_err(bad_input)?, Some(s.name))
        }
        None => (cfg.clone(), None),
    };
    match point {
        None => {
            let c = controller(controller_key.unwrap_or("pid"))?;
            let families = match c {
                Controller::Pid => None,
                _ => Some(Families::train(&cfg)?),
            };
            let params = flight_params(&cfg, c, families.as_ref()).map_err(bad_input)?;
            let flight = fly_recorded(&params, &config_gains(&cfg, c));
            Ok(Simulation {
                controller: c.key().into(),
                metrics: flight.metrics(&cfg),
                flight,
                scenario,
            })
        }
        Some(x) => {
            let name = point_controller(space);
            if let Some(k) = controller_key.filter(|k| *k != name) {
                return Err(bad(format!(
                    "a point of the {space} space flies {name}, not controller '{k}'"
                )));
            }
            let families = Families::train(&cfg)?;
            let sp = Space::new(space, &cfg, &families)?;
            let names = sp.names();
            let x = super::points::check(x, sp.dim(), &sp.lower, &sp.upper, &names, false)?;
            if x.len() != 1 {
                return Err(bad(format!(
                    "point: one point of dimension {} expected",
                    sp.dim()
                )));
            }
            let (flight, metrics) = fly_point(&cfg, &families, &sp, &x[0])?;
            Ok(Simulation {
                controller: name.into(),
                flight,
                metrics,
                scenario,
            })
        }
    }
}
