//! The batch evaluator: points of a search space, each flown in every
//! scenario of one set, in one backend batch per call, and each point's
//! flights aggregated by the swarm's own [`aggregate`]. The backend (and so
//! the device, its pipelines and buffers) is opened once and owned here.

use super::points;
use super::spec::{ProblemSpec, ScenarioSet};
use crate::backend::{Backend, FlightResult};
use crate::config::{Aggregate, Config};
use crate::controllers::Families;
use crate::ensemble::{sample, stress, Scenario, Split};
use crate::error::bad;
use crate::kernel::flight::{FlightState, Status};
use crate::kernel::params::FlightParams;
use crate::tune::problem::{
    aggregate, fly_points, fly_points_full, scenario_params, tuning_scenarios_of,
};
use crate::tune::space::Space;
use anyhow::Result;

/// A search space's points → their costs, flown on an owned backend.
pub struct Problem {
    spec: ProblemSpec,
    cfg: Config,
    space: Space,
    names: Vec<String>,
    scenarios: Vec<FlightParams>,
    scenario_names: Vec<String>,
    backend: Box<dyn Backend + Send>,
}

/// Per flight of one call, in pair order (point × scenarios + scenario).
pub struct Flights {
    pub results: Vec<FlightResult>,
    /// Per flight ITAE x, y, z, φ, θ, ψ (s²·m, s²·rad), when asked for.
    pub channels: Option<Vec<[f64; 6]>>,
}

impl Problem {
    /// Builds the space and the scenario set of `spec`, trains the ANFIS
    /// (unless the spec carries them) and opens the backend.
    pub fn new(mut spec: ProblemSpec) -> Result<Problem> {
        let cfg = spec.config()?;
        let families = match &spec.fis {
            Some(fis) => {
                let fis: [crate::anfis::Fis; 4] = fis
                    .clone()
                    .try_into()
                    .map_err(|v: Vec<_>| bad(format!("{} ANFIS given, 4 needed", v.len())))?;
                Families {
                    fis,
                    reports: Vec::new(),
                    data: None,
                }
            }
            None => Families::train(&cfg)?,
        };
        spec.fis = Some(families.fis.to_vec());
        let space = Space::new(spec.space, &cfg, &families)?;
        let (scenarios, scenario_names) = scenario_set(&cfg, &families, &space, spec.scenarios)?;
        let backend = spec.device.open()?;
        Ok(Problem {
            names: space.names(),
            spec,
            cfg,
            space,
            scenarios,
            scenario_names,
            backend,
        })
    }

    /// The spec it was built from, its trained ANFIS included: rebuilding
    /// from it flies the same bits.
    pub fn spec(&self) -> &ProblemSpec {
        &self.spec
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    pub fn space(&self) -> &Space {
        &self.space
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    pub fn scenario_names(&self) -> &[String] {
        &self.scenario_names
    }

    pub fn n_scenarios(&self) -> usize {
        self.scenarios.len()
    }

    /// The backend, as the CLI prints it (`device: …`).
    pub fn device(&self) -> String {
        self.backend.describe()
    }

    /// A flag that, set to a signal number, stops a batch in flight with
    /// the library's `Interrupted` (the backend's [`Backend::set_stop`]);
    /// the caller clears it before the next batch.
    pub fn set_stop(&mut self, flag: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>) {
        self.backend.set_stop(flag);
    }

    /// Row-major `n × dim` points checked against the box (see [`points::check`]).
    pub fn points(&self, data: &[f64], clip: bool) -> Result<Vec<Vec<f64>>> {
        points::check(
            data,
            self.space.dim(),
            &self.space.lower,
            &self.space.upper,
            &self.names,
            clip,
        )
    }

    /// Every point flown in every scenario: one backend batch. With
    /// `channels` every flight's whole final state is read back for its
    /// per-channel ITAE.
    pub fn fly(&mut self, points: &[Vec<f64>], channels: bool) -> Result<Flights> {
        self.fly_scenarios(points, 0..self.scenarios.len(), channels)
    }

    /// [`Problem::fly`] on scenarios `range` only (pair order point ×
    /// range.len() + scenario): a share of a batch another machine
    /// aggregates. A flight's bits do not depend on the batch it flies in.
    pub fn fly_scenarios(
        &mut self,
        points: &[Vec<f64>],
        range: std::ops::Range<usize>,
        channels: bool,
    ) -> Result<Flights> {
        if range.start > range.end || range.end > self.scenarios.len() {
            return Err(bad(format!(
                "scenarios {}..{} is not a range of the {} scenarios",
                range.start,
                range.end,
                self.scenarios.len()
            )));
        }
        let scenarios = &self.scenarios[range];
        if points.is_empty() || scenarios.is_empty() {
            return Ok(Flights {
                results: Vec::new(),
                channels: channels.then(Vec::new),
            });
        }
        crate::limits::admit_swarm("X", points.len(), scenarios.len(), self.space.dim())
            .map_err(crate::error::bad_input)?;
        let backend = &mut *self.backend;
        if channels {
            let states: Vec<FlightState> =
                fly_points_full(backend, &self.space, scenarios, points)?;
            Ok(Flights {
                results: states.iter().map(FlightResult::from).collect(),
                channels: Some(states.iter().map(FlightState::itae).collect()),
            })
        } else {
            Ok(Flights {
                results: fly_points(backend, &self.space, scenarios, points)?,
                channels: None,
            })
        }
    }

    /// Each point's cost, aggregated as the swarm aggregates
    /// (`cost.aggregate`, failures ranked). `diverged` replaces the cost of
    /// a point that diverged in any scenario.
    pub fn costs(&self, flights: &[FlightResult], diverged: Option<f64>) -> Vec<f64> {
        costs(
            self.cfg.cost.aggregate,
            self.scenarios.len(),
            flights,
            diverged,
        )
    }

    /// Each flight's own cost (f32 widened): the weighted ITAE, or the
    /// ranked penalty (or `diverged`) for a diverged flight.
    pub fn flight_costs(&self, flights: &[FlightResult], diverged: Option<f64>) -> Vec<f64> {
        flights
            .iter()
            .map(|f| match diverged {
                Some(v) if is_diverged(f) => v,
                _ => f.cost as f64,
            })
            .collect()
    }
}

/// Each point's aggregate of its `per_point` consecutive flights (see
/// [`Problem::costs`]): also what a driver that gathered the flights of
/// several machines aggregates with.
pub fn costs(
    agg: Aggregate,
    per_point: usize,
    flights: &[FlightResult],
    diverged: Option<f64>,
) -> Vec<f64> {
    if per_point == 0 {
        return Vec::new();
    }
    flights
        .chunks(per_point)
        .map(|f| match diverged {
            Some(v) if f.iter().any(is_diverged) => v,
            _ => aggregate(agg, f),
        })
        .collect()
}

pub fn is_diverged(f: &FlightResult) -> bool {
    f.status == Status::Diverged as u32
}

/// The flight constants and names of a scenario set, built for the
/// space's controller exactly as `tune` builds them.
fn scenario_set(
    cfg: &Config,
    fam: &Families,
    space: &Space,
    set: ScenarioSet,
) -> Result<(Vec<FlightParams>, Vec<String>)> {
    let e = &cfg.ensemble;
    let drawn: Vec<Scenario> = match set {
        ScenarioSet::Training if e.training == 0 => {
            let params = tuning_scenarios_of(cfg, Some(fam), space.controller)?;
            let names = (0..params.len()).map(|i| format!("tune-{i}")).collect();
            return Ok((params, names));
        }
        ScenarioSet::Training => sample::first(cfg, Split::Training, e.training),
        ScenarioSet::Holdout if e.holdout == 0 => return Err(bad(
            "scenarios='holdout' needs held-out scenarios: set holdout=M (or [ensemble] holdout)",
        )),
        ScenarioSet::Holdout => sample::first(cfg, Split::Holdout, e.holdout),
        ScenarioSet::Stress => stress::stress_set(cfg),
    };
    let refs: Vec<&Scenario> = drawn.iter().collect();
    let params = scenario_params(cfg, Some(fam), space.controller, &refs)
        .map_err(crate::error::bad_input)?;
    Ok((params, drawn.iter().map(|s| s.name.clone()).collect()))
}
