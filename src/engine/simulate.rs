//! One recorded flight, the one implementation behind `quadtune simulate`
//! and Python's `simulate`: a catalogued controller — an untuned one from
//! the config (its ANFIS trained, or read from a directory), a tuned one
//! from a tune output, or a point of a search space — on the config's
//! flight, optionally on one ensemble scenario and with another payload.

use crate::config::{Config, SpaceKind};
use crate::controllers::{config_gains, flight_params, Controller, Families};
use crate::error::{bad, bad_input};
use crate::export::from_tune_output;
use crate::kernel::flight::Status;
use crate::kernel::params::{FlightParams, Gains};
use crate::sim::metrics::StepMetrics;
use crate::sim::record::{fly_recorded, Recorded};
use crate::tune::space::Space;
use crate::tune::swarms::fly_point;
use anyhow::Result;
use std::path::Path;

/// What to fly. Everything is optional: the default is the PID on the
/// config's nominal flight.
#[derive(Debug, Clone, Copy, Default)]
pub struct Request<'a> {
    /// The controller (default: the PID). A tuned one comes from `from`,
    /// or is the controller of `point`'s space.
    pub controller: Option<Controller>,
    /// A point of `space` (default `scaling`): its tuned controller flies.
    pub point: Option<&'a [f64]>,
    pub space: Option<SpaceKind>,
    /// A tune output directory: the controller it tuned, checked against
    /// its results, flown on the given config.
    pub from: Option<&'a Path>,
    /// From a firmware tune: its robust swarm instead of its nominal one.
    pub robust: bool,
    /// Trained ANFIS read from this directory instead of trained here.
    pub fis_dir: Option<&'a Path>,
    /// `OUT:K` of a tune output or `FILE:K` of an ensemble.json.
    pub scenario: Option<&'a str>,
    /// Relative payload mass and the time it is added, s (over the scenario's).
    pub payload: Option<f64>,
    pub payload_at: Option<f64>,
}

/// A recorded flight and its Table 6 metrics.
pub struct Simulation {
    pub controller: Controller,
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

/// The config a flight of a tune output `from` flies: `given` when the
/// caller names one, else the one it was tuned with (its config.toml).
/// Without `from`, `given` (the defaults when none).
pub fn flight_config(from: Option<&Path>, given: Option<Config>) -> Result<Config> {
    match (given, from) {
        (Some(cfg), _) => Ok(cfg),
        (None, Some(dir)) => Config::load(&dir.join("config.toml")).map_err(|e| {
            bad(format!(
                "{}: not a tune output with a config.toml ({e:#})",
                dir.display()
            ))
        }),
        (None, None) => Ok(Config::default()),
    }
}

/// Flies `req` over `cfg`.
pub fn simulate(cfg: &Config, req: &Request) -> Result<Simulation> {
    let (mut cfg, scenario) = match req.scenario {
        Some(spec) => {
            let s = crate::ensemble::Ensemble::pick(spec)?;
            (s.apply(cfg).map_err(bad_input)?, Some(s.name))
        }
        None => (cfg.clone(), None),
    };
    if let Some(d) = req.payload {
        cfg.payload.delta = d;
    }
    if let Some(t) = req.payload_at {
        cfg.payload.at = t;
    }
    // A controller flies its own cascade.
    if let Some(c) = req.controller {
        cfg.controller.cascade = c.entry().cascade;
    }
    cfg.validate().map_err(bad_input)?;
    let (controller, flight, metrics) = match (req.point, req.from) {
        (Some(_), Some(_)) => {
            return Err(bad("simulate: a point or a tune output (--from), not both"))
        }
        (Some(x), None) => fly_space_point(&cfg, req, x)?,
        (None, from) => {
            let controller = req
                .controller
                .unwrap_or(Controller::default_for(cfg.controller.cascade));
            let (params, gains) = match from {
                Some(dir) if controller.entry().cascade != crate::config::Cascade::Paper => {
                    firmware_from(&cfg, dir, controller, req.robust)?
                }
                Some(dir) => tuned_from(&cfg, dir, controller)?,
                None => untuned(&cfg, controller, req.fis_dir)?,
            };
            let flight = fly_recorded(&params, &gains);
            let metrics = flight.metrics(&cfg);
            (controller, flight, metrics)
        }
    };
    Ok(Simulation {
        controller,
        flight,
        metrics,
        scenario,
    })
}

type Flown = (Controller, Recorded, Vec<(&'static str, StepMetrics)>);

/// A point of the request's space: that space's tuned controller.
fn fly_space_point(cfg: &Config, req: &Request, x: &[f64]) -> Result<Flown> {
    let space = req.space.unwrap_or(SpaceKind::Scaling);
    let controller = Controller::tuned_in(space);
    if let Some(k) = req.controller.filter(|k| *k != controller) {
        return Err(bad(format!(
            "a point of the {space} space flies {controller}, not controller '{k}'"
        )));
    }
    let families = match req.fis_dir {
        Some(dir) => Families::load_dir(dir).map_err(bad_input)?,
        None => Families::train(cfg)?,
    };
    let sp = Space::new(space, cfg, &families)?;
    let x = super::points::check(x, sp.dim(), &sp.lower, &sp.upper, &sp.names(), false)?;
    if x.len() != 1 {
        return Err(bad(format!(
            "point: one point of dimension {} expected",
            sp.dim()
        )));
    }
    let (flight, metrics) = fly_point(cfg, Some(&families), &sp, &x[0])?;
    Ok((controller, flight, metrics))
}

/// The controller a tune wrote into `dir` (its gains, ANFIS and modes)
/// over `cfg`'s flight: the scenario, plant and nominal values are `cfg`'s.
fn tuned_from(cfg: &Config, dir: &Path, controller: Controller) -> Result<(FlightParams, Gains)> {
    let sel = from_tune_output(dir, controller, None)?;
    let mut fp = flight_params(cfg, Controller::Pid, None).map_err(bad_input)?;
    fp.pid = sel.fp.pid;
    fp.anfis = sel.fp.anfis;
    fp.mode = sel.fp.mode;
    Ok((fp, sel.gains))
}

/// A firmware tune's swarm (nominal, or `robust`) over `cfg`'s flight:
/// its best point of the cascade's space.
fn firmware_from(
    cfg: &Config,
    dir: &Path,
    controller: Controller,
    robust: bool,
) -> Result<(FlightParams, Gains)> {
    if !controller.is_tuned() {
        return Err(bad(format!(
            "{controller} is untuned: fly it without --from (the config's values)"
        )));
    }
    let (_, s) = crate::export::cflib::tuned_swarm(dir, robust)?;
    let x: Vec<f64> = s["x"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|v| v.as_f64())
        .collect();
    let space = Space::of(controller.entry().tuned_in.expect("tuned"), cfg, None)?;
    if x.len() != space.dim() {
        return Err(bad(format!(
            "{}: its point has {} coordinates, the {} space {} (another config?)",
            dir.display(),
            x.len(),
            space.kind,
            space.dim()
        )));
    }
    let (gains, own) = space.controller(&x)?;
    let fp = flight_params(cfg, controller, None).map_err(bad_input)?;
    Ok((own.map_or(fp, |c| c.apply(&fp)), gains))
}

/// An untuned controller from the config, its ANFIS read from `fis_dir`
/// or trained on the config's PID flight.
fn untuned(
    cfg: &Config,
    controller: Controller,
    fis_dir: Option<&Path>,
) -> Result<(FlightParams, Gains)> {
    if controller.is_tuned() {
        return Err(bad(format!(
            "controller {controller} is a tuned controller: name the tune output with --from OUT"
        )));
    }
    let families = match (controller.has_anfis(), fis_dir) {
        (false, _) => None,
        (true, Some(dir)) => Some(Families::load_dir(dir).map_err(bad_input)?),
        (true, None) => Some(Families::train(cfg)?),
    };
    let params = flight_params(cfg, controller, families.as_ref()).map_err(bad_input)?;
    Ok((params, config_gains(cfg, controller)))
}
