//! Tuning a firmware cascade (docs/design.md §20): there is no ANFIS to
//! train and no Table 6 — the cascade's space is swarmed on the nominal
//! flight and, with `[ensemble]` on, robustly on its training scenarios;
//! then the firmware's defaults and every tuned controller fly the
//! held-out and stress sets, and results.json records each swarm's best
//! point by firmware parameter name with the f32 values flown.

use super::results::{HoldoutSummary, StressSummary};
use super::search::RunOptions;
use super::swarm_spec::{Scenarios, SwarmSpec};
use super::swarms::{self, SwarmRun};
use super::validate::{self, Contender, SetFlights};
use crate::backend::Backend;
use crate::config::Config;
use crate::controllers::Controller;
use crate::ensemble::{Ensemble, Split};
use crate::fsutil::{canonical_json, nonfinite, outdir, write_atomic};
use crate::kernel::params::UNIT_GAINS;
use crate::sim::metrics::StepMetrics;
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// Everything a firmware tune produces.
pub struct FirmwareRun {
    /// The nominal swarm, then the robust one (with an ensemble).
    pub swarms: Vec<SwarmRun>,
    pub ensemble: Option<Ensemble>,
    /// Per contender (the firmware defaults, then each swarm's best).
    pub holdout: Vec<SetFlights>,
    pub stress: Vec<SetFlights>,
    pub swarm_s: f64,
    pub validation_s: f64,
}

/// The firmware defaults (the config's `[crazyflie]`) as validation flies them.
fn defaults(cfg: &Config) -> Contender {
    let controller = Controller::default_for(cfg.controller.cascade);
    Contender {
        name: controller.name().to_string(),
        controller,
        gains: UNIT_GAINS,
        own: None,
    }
}

/// Swarms the cascade's space (nominal, then robust on the training
/// scenarios), then flies every contender on the held-out and stress sets.
pub fn run(
    cfg: &Config,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
) -> Result<FirmwareRun> {
    let space = crate::config::SpaceKind::ALL
        .into_iter()
        .find(|s| s.cascade() == cfg.controller.cascade)
        .expect("every firmware cascade has its space");
    let ensemble = crate::ensemble::sample::ensemble_if_on(cfg)?;
    let training: Vec<&crate::ensemble::Scenario> = ensemble
        .as_ref()
        .map(|e| e.of_split(Split::Training))
        .unwrap_or_default();
    let mut plan = vec![Scenarios::Nominal];
    if !training.is_empty() {
        plan.push(Scenarios::Robust(training.len()));
    }
    let t0 = Instant::now();
    backend.set_stop(opts.stop.clone());
    let mut swarms = Vec::new();
    for scenarios in plan {
        let spec = SwarmSpec {
            space,
            scenarios,
            optimizer: cfg.tune.optimizer,
        };
        let tr = if spec.is_robust() { &training[..] } else { &[] };
        swarms.push(swarms::fly(
            cfg,
            None,
            spec,
            tr,
            &mut *backend,
            opts,
            observers,
        )?);
    }
    backend.set_stop(None);
    let swarm_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (mut holdout, mut stress) = (Vec::new(), Vec::new());
    if let Some(e) = &ensemble {
        let who: Vec<Contender> = std::iter::once(defaults(cfg))
            .chain(swarms.iter().map(validate::contender))
            .collect();
        let held = e.of_split(Split::Holdout);
        holdout = validate::fly_set(cfg, None, &mut *backend, &who, &held, true)?.0;
        let st = e.of_split(Split::Stress);
        stress = validate::fly_set(cfg, None, &mut *backend, &who, &st, false)?.0;
    }
    Ok(FirmwareRun {
        swarms,
        ensemble,
        holdout,
        stress,
        swarm_s,
        validation_s: t1.elapsed().as_secs_f64(),
    })
}

/// One swarm's outcome in results.json.
#[derive(Debug, Clone, Serialize)]
pub struct SwarmResult {
    /// The swarm's best aggregate cost over its scenarios (what it minimised).
    #[serde(serialize_with = "nonfinite::serialize")]
    pub best_cost: f64,
    /// Its best point, coordinate by coordinate (the space's names).
    pub point: BTreeMap<String, f64>,
    /// The point in space order (`simulate --point`, `--from`).
    pub x: Vec<f64>,
    /// Every firmware parameter it sets, by `group.name`, as the f32 value
    /// flown (and exported).
    pub firmware: BTreeMap<String, f32>,
    pub scenarios: usize,
    pub flights: usize,
    pub iterations: usize,
    /// Its best flown on the nominal flight: per channel step metrics.
    pub nominal: BTreeMap<&'static str, StepMetrics>,
}

/// Paired held-out comparison of a tuned controller with the defaults.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Paired {
    /// Scenarios where the tuned controller costs less, more, the same.
    pub better: usize,
    pub worse: usize,
    pub equal: usize,
}

/// results.json of a firmware tune: deterministic (no timings, no device).
#[derive(Debug, Clone, Serialize)]
pub struct FirmwareResults {
    pub cascade: String,
    pub airframe: Option<String>,
    pub space: String,
    pub dimensions: usize,
    /// The firmware defaults on the nominal flight.
    #[serde(serialize_with = "nonfinite::serialize")]
    pub defaults_cost: f64,
    pub defaults_nominal: BTreeMap<&'static str, StepMetrics>,
    /// Results key ("PSO-Crazyflie (nominal)", "… (robust)") → outcome.
    pub swarms: BTreeMap<String, SwarmResult>,
    /// Controller → held-out spread (with an ensemble).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout: Option<BTreeMap<String, HoldoutSummary>>,
    /// Tuned controller → paired against the defaults on the held-out set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paired: Option<BTreeMap<String, Paired>>,
    /// Stress case → controller → outcome.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stress: Option<BTreeMap<String, BTreeMap<String, StressSummary>>>,
}

impl FirmwareResults {
    /// The results.json text.
    pub fn to_json(&self) -> Result<String> {
        canonical_json(self)
    }

    pub fn new(cfg: &Config, run: &FirmwareRun) -> Result<FirmwareResults> {
        let fp = crate::controllers::flight_params(
            cfg,
            Controller::default_for(cfg.controller.cascade),
            None,
        )?;
        let defaults = crate::sim::record::fly_recorded(&fp, &UNIT_GAINS);
        let mut swarms = BTreeMap::new();
        for s in &run.swarms {
            let (_, metrics) = swarms::fly_point(cfg, None, &s.space, &s.state.best)?;
            swarms.insert(
                s.spec.results_key(),
                SwarmResult {
                    best_cost: s.state.best_cost,
                    point: s
                        .space
                        .names()
                        .into_iter()
                        .zip(s.state.best.clone())
                        .collect(),
                    x: s.state.best.clone(),
                    firmware: s.space.firmware_values(&s.state.best).into_iter().collect(),
                    scenarios: s.scenarios,
                    flights: s.flights,
                    iterations: s.state.iteration,
                    nominal: metrics.into_iter().collect(),
                },
            );
        }
        let (holdout, paired, stress) = match &run.ensemble {
            None => (None, None, None),
            Some(e) => {
                let held = e.of_split(Split::Holdout);
                let holdout = run
                    .holdout
                    .iter()
                    .map(|f| (f.name.clone(), HoldoutSummary::of(f, &held)))
                    .collect();
                let base = &run.holdout[0];
                let paired = run.holdout[1..]
                    .iter()
                    .map(|f| {
                        let mut p = Paired {
                            better: 0,
                            worse: 0,
                            equal: 0,
                        };
                        for (a, b) in f.weighted.iter().zip(&base.weighted) {
                            match a.cost.total_cmp(&b.cost) {
                                std::cmp::Ordering::Less => p.better += 1,
                                std::cmp::Ordering::Greater => p.worse += 1,
                                std::cmp::Ordering::Equal => p.equal += 1,
                            }
                        }
                        (f.name.clone(), p)
                    })
                    .collect();
                let cases = e.of_split(Split::Stress);
                let mut stress: BTreeMap<String, BTreeMap<String, StressSummary>> = BTreeMap::new();
                for f in &run.stress {
                    for (r, sc) in f.weighted.iter().zip(&cases) {
                        stress.entry(sc.name.clone()).or_default().insert(
                            f.name.clone(),
                            StressSummary {
                                cost: r.cost,
                                diverged: r.status == crate::kernel::flight::Status::Diverged,
                            },
                        );
                    }
                }
                (
                    Some(holdout),
                    Some(paired),
                    (!cases.is_empty()).then_some(stress),
                )
            }
        };
        let space = &run.swarms[0].space;
        Ok(FirmwareResults {
            cascade: cfg.controller.cascade.key().to_string(),
            airframe: cfg.airframe.as_ref().map(|a| a.name.clone()),
            space: space.kind.key().to_string(),
            dimensions: space.dim(),
            defaults_cost: defaults.last.cost as f64,
            defaults_nominal: defaults.metrics(cfg).into_iter().collect(),
            swarms,
            holdout,
            paired,
            stress,
        })
    }
}

/// run.json of a firmware tune: how it went on this machine.
#[derive(Debug, Serialize)]
pub struct FirmwareRunInfo {
    pub device: String,
    pub total_s: f64,
    pub swarm_s: f64,
    pub validation_s: f64,
    /// Per swarm: flights and particle-steps actually flown by this process.
    pub flights: BTreeMap<String, usize>,
    pub particle_steps: BTreeMap<String, u64>,
}

/// Writes results.json, config.toml, the ensemble (data/ensemble.json)
/// and run.json into `dir` (`firmware_report` writes the pages).
pub fn write(
    dir: &Path,
    cfg: &Config,
    run: &FirmwareRun,
    device: &str,
    start: Instant,
) -> Result<(FirmwareResults, FirmwareRunInfo)> {
    let results = FirmwareResults::new(cfg, run)?;
    write_atomic(&dir.join("results.json"), results.to_json()?.as_bytes())?;
    // The effective config: what `export --from` and `simulate --from` fly.
    write_atomic(&dir.join("config.toml"), cfg.to_toml().as_bytes())?;
    if let Some(e) = &run.ensemble {
        let data = outdir::folder(dir, outdir::DATA)?;
        write_atomic(
            &data.join(crate::ensemble::ENSEMBLE_FILE),
            e.to_json()?.as_bytes(),
        )?;
    }
    let info = FirmwareRunInfo {
        device: device.to_string(),
        total_s: start.elapsed().as_secs_f64(),
        swarm_s: run.swarm_s,
        validation_s: run.validation_s,
        flights: run
            .swarms
            .iter()
            .map(|s| (s.spec.results_key(), s.evaluations))
            .collect(),
        particle_steps: run
            .swarms
            .iter()
            .map(|s| (s.spec.results_key(), s.steps_flown))
            .collect(),
    };
    write_atomic(&dir.join("run.json"), canonical_json(&info)?.as_bytes())?;
    Ok((results, info))
}
