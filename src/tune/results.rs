//! What `tune` writes into its output directory (every file atomically):
//! results.json, table.md, the figures (`tune::figures`), the report
//! (`tune::report_page`) and the tuned controllers. Each
//! number is computed once, into [`Results`], which both results.json and
//! table.md are made from.

pub use super::summary::{tuned_gains, PayloadSummary, TunedGains};
use super::validate::SetFlights;
use super::{gains_by_family, ControllerFlight, TuneRun};
use crate::anfis::fis_file;
use crate::channels::{CHANNELS, FAMILIES};
use crate::config::{Config, OptimizerKind, SpaceKind};
use crate::controllers::{Controller, FamilyReport};
use crate::ensemble::Split;
use crate::fsutil::outdir;
use crate::fsutil::{canonical_json, nonfinite, write_atomic};
use crate::kernel::flight::Status;
use crate::report::plots::nearest_rank;
use crate::report::table::comparison_markdown;
use crate::sim::metrics::StepMetrics;
use crate::swarm::state::HistoryEntry;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Paper Table 6, for the README-style comparison (x, y, z; Mp, Tr, Ts, ITAE).
pub const PAPER_TABLE6: [(&str, [[f64; 4]; 3]); 4] = [
    (
        "PID",
        [
            [5.17, 2.9, 26.5, 1.003],
            [5.17, 2.9, 26.5, 1.49],
            [6.95, 1.68, 8.23, 0.47],
        ],
    ),
    (
        "ANFIS",
        [
            [5.05, 3.006, 26.7, 0.99],
            [5.04, 3.006, 26.79, 1.49],
            [4.04, 1.75, 8.11, 0.35],
        ],
    ),
    (
        "ANFIS+I",
        [
            [5.47, 3.02, 26.5, 1.01],
            [5.47, 3.02, 26.5, 1.5],
            [7.008, 1.68, 8.24, 0.47],
        ],
    ),
    (
        "PSO-ANFIS+I",
        [
            [4.08, 2.4, 15.24, 0.15],
            [4.08, 2.4, 15.24, 0.24],
            [0.61, 1.8, 6.05, 0.10],
        ],
    ),
];

/// One family's training, as results.json reports it.
#[derive(Debug, Clone, Serialize)]
pub struct TrainingSummary {
    pub family: &'static str,
    pub samples: usize,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub train_rmse: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub check_rmse: f64,
    pub best_epoch: usize,
}

impl From<&FamilyReport> for TrainingSummary {
    fn from(r: &FamilyReport) -> Self {
        TrainingSummary {
            family: r.family,
            samples: r.samples,
            train_rmse: r.train_rmse,
            check_rmse: r.check_rmse,
            best_epoch: r.best_epoch,
        }
    }
}

/// The swarm's size and work.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SwarmSummary {
    /// Particles (PSO) or offspring per generation λ (CMA-ES).
    pub particles: usize,
    pub iterations: usize,
    pub scenarios: usize,
    /// Flights evaluated: points evaluated × scenarios.
    pub flights: usize,
    /// "cmaes" when it tuned (absent for the paper's PSO).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<&'static str>,
}

/// results.json: deterministic (no timings, no device), so runs can be
/// compared bit for bit. Written through `canonical_json` (sorted keys).
#[derive(Debug, Clone, Serialize)]
pub struct Results {
    pub paper: &'static str,
    /// Controller name → channel → Table 6 metrics.
    pub table: BTreeMap<&'static str, BTreeMap<&'static str, StepMetrics>>,
    /// Family → tuned gains.
    pub gains: BTreeMap<&'static str, TunedGains>,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub best_cost: f64,
    pub history: Vec<HistoryEntry>,
    /// δ (as written in the config) → controller name → payload summary.
    pub payload: BTreeMap<String, BTreeMap<&'static str, PayloadSummary>>,
    /// When the payload is added, s.
    pub payload_at_s: f64,
    pub training: Vec<TrainingSummary>,
    pub swarm: SwarmSummary,
    /// The robust swarm on the ensemble's training scenarios (docs/design.md §11).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustSummary>,
    /// Controller → held-out spread (docs/design.md §11).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout: Option<BTreeMap<String, HoldoutSummary>>,
    /// Stress case → controller → outcome (docs/design.md §11).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stress: Option<BTreeMap<String, BTreeMap<String, StressSummary>>>,
}

/// Median, 90th percentile (both nearest rank) and maximum of a cost over
/// the held-out scenarios; a diverged flight counts with its penalty
/// (≥ 10³⁰), so a p90 at that scale says more than 10 % diverged.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    #[serde(serialize_with = "nonfinite::serialize")]
    pub median: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub p90: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub max: f64,
}

impl Spread {
    pub fn of(values: impl Iterator<Item = f64>) -> Spread {
        let mut v: Vec<f64> = values.collect();
        if v.is_empty() {
            return Spread {
                median: f64::NAN,
                p90: f64::NAN,
                max: f64::NAN,
            };
        }
        v.sort_by(f64::total_cmp);
        Spread {
            median: nearest_rank(&v, 0.5),
            p90: nearest_rank(&v, 0.9),
            max: v[v.len() - 1],
        }
    }
}

/// One controller on the held-out set: ITAE per channel, the weighted cost,
/// and how many of the flights diverged.
#[derive(Debug, Clone, Serialize)]
pub struct HoldoutSummary {
    pub x: Spread,
    pub y: Spread,
    pub z: Spread,
    pub psi: Spread,
    pub cost: Spread,
    pub diverged: usize,
    /// Names of the held-out scenarios it diverged in (replay one with
    /// `simulate --scenario OUT:K`).
    pub diverged_in: Vec<String>,
    pub scenarios: usize,
}

impl HoldoutSummary {
    pub fn of(f: &SetFlights, scenarios: &[&crate::ensemble::Scenario]) -> HoldoutSummary {
        let ch = |i: usize| Spread::of(f.channels.iter().map(|c| c[i] as f64));
        HoldoutSummary {
            x: ch(0),
            y: ch(1),
            z: ch(2),
            psi: ch(3),
            cost: Spread::of(f.weighted.iter().map(|r| r.cost as f64)),
            diverged: f.diverged(),
            diverged_in: f
                .weighted
                .iter()
                .zip(scenarios)
                .filter(|(r, _)| r.status == Status::Diverged)
                .map(|(_, s)| s.name.clone())
                .collect(),
            scenarios: f.weighted.len(),
        }
    }
}

/// One controller in one stress case.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StressSummary {
    /// Weighted ITAE, or the divergence penalty.
    #[serde(serialize_with = "nonfinite::f32::serialize")]
    pub cost: f32,
    pub diverged: bool,
}

/// The robust swarm, reported beside the nominal one.
#[derive(Debug, Clone, Serialize)]
pub struct RobustSummary {
    pub gains: BTreeMap<&'static str, TunedGains>,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub best_cost: f64,
    pub history: Vec<HistoryEntry>,
    /// Training scenarios every particle flew.
    pub scenarios: usize,
    /// `cost.aggregate` over them.
    pub aggregate: String,
    pub flights: usize,
    /// Hard-scenario minings: before which iteration, which pool scenarios
    /// (`pool-K` in ensemble.json) joined the training set.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub mined: Vec<crate::swarm::problem::Mined>,
}

fn metrics_table(
    flights: &[ControllerFlight],
) -> BTreeMap<&'static str, BTreeMap<&'static str, StepMetrics>> {
    flights
        .iter()
        .map(|f| (f.controller.name(), f.metrics.iter().cloned().collect()))
        .collect()
}

impl Results {
    /// Computes every reported number of a run once.
    pub fn new(cfg: &Config, run: &TuneRun) -> Results {
        let payload = run
            .payload
            .iter()
            .map(|(delta, flights)| {
                let per = flights
                    .iter()
                    .map(|f| {
                        (
                            f.controller.name(),
                            PayloadSummary::of(&f.flight, cfg.payload.at),
                        )
                    })
                    .collect();
                (format!("{delta}"), per)
            })
            .collect();
        Results {
            paper: "Housny, Chater & El Fadil, ASTESJ 5(5):526-535, 2020",
            table: metrics_table(&run.flights),
            gains: tuned_gains(&run.best_gains()),
            best_cost: run.paper().state.best_cost,
            history: paper_history(&run.paper().state.history),
            payload,
            payload_at_s: cfg.payload.at,
            training: run.families.reports.iter().map(Into::into).collect(),
            swarm: SwarmSummary {
                particles: cfg.optimizer_shape().0,
                iterations: cfg.optimizer_shape().1,
                scenarios: cfg.tune.scenarios.len(),
                flights: run.paper().flights,
                optimizer: (cfg.tune.optimizer != OptimizerKind::PAPER)
                    .then_some(cfg.tune.optimizer.key()),
            },
            robust: run.swarm(SpaceKind::Scaling, true).map(|r| RobustSummary {
                gains: tuned_gains(&r.gains),
                best_cost: r.state.best_cost,
                history: paper_history(&r.state.history),
                scenarios: r.scenarios,
                aggregate: cfg.cost.aggregate.to_string(),
                flights: r.flights,
                mined: r.state.mined.clone(),
            }),
            holdout: run
                .robust
                .as_ref()
                .filter(|r| !r.holdout.is_empty())
                .map(|r| {
                    let held = r.ensemble.of_split(Split::Holdout);
                    r.holdout
                        .iter()
                        .map(|f| (f.name.clone(), HoldoutSummary::of(f, &held)))
                        .collect()
                }),
            stress: run
                .robust
                .as_ref()
                .filter(|r| !r.stress.is_empty())
                .map(|r| {
                    let cases = r.ensemble.of_split(Split::Stress);
                    cases
                        .iter()
                        .enumerate()
                        .map(|(k, case)| {
                            let per = r
                                .stress
                                .iter()
                                .map(|f| {
                                    (
                                        f.name.clone(),
                                        StressSummary {
                                            cost: f.weighted[k].cost,
                                            diverged: f.weighted[k].status == Status::Diverged,
                                        },
                                    )
                                })
                                .collect();
                            (case.name.clone(), per)
                        })
                        .collect()
                }),
        }
    }

    /// The results.json text.
    pub fn to_json(&self) -> Result<String> {
        canonical_json(self)
    }

    fn payload_summary(&self, delta: f64, c: Controller) -> Option<&PayloadSummary> {
        self.payload.get(&format!("{delta}"))?.get(c.name())
    }
}

/// table.md: Table 6 (ours, and the paper's), Table 5's analogue, the payload test.
pub fn table_markdown(cfg: &Config, run: &TuneRun, results: &Results) -> String {
    let names: Vec<&str> = Controller::table6().map(Controller::name).collect();
    // Table 6 compares the position channels.
    let xyz = &CHANNELS[..3];
    let mut s = String::from("# quadtune: the paper's Table 6, reproduced\n\n## Ours\n\n");
    s += &comparison_markdown(&names, xyz, |k, ch| run.flights[k].metrics[ch].1);
    s += "\n## Paper (Table 6)\n\n";
    s += &comparison_markdown(&names, xyz, |k, ch| {
        let v = PAPER_TABLE6[k].1[ch];
        StepMetrics {
            overshoot_pct: Some(v[0]),
            rise_time_s: Some(v[1]),
            settling_time_s: Some(v[2]),
            itae: v[3],
        }
    });
    s += "\n## Tuned scaling gains (Table 5's analogue)\n\n| family | Ge | Gd | Gu |\n|---|---|---|---|\n";
    for (fam, g) in gains_by_family(&run.best_gains()) {
        s += &format!("| {fam} | {:.4} | {:.4} | {:.4} |\n", g[0], g[1], g[2]);
    }
    s += &format!("\nBest cost (weighted ITAE): {:.6}\n", results.best_cost);
    if !run.payload.is_empty() {
        s += &format!("\n## Payload test (z, mass added at {} s)\n\n| δ | controller | ITAE z | max z deviation after (m) |\n|---|---|---|---|\n", cfg.payload.at);
        for (delta, flights) in &run.payload {
            for f in flights {
                let c = f.controller;
                if let Some(v) = results.payload_summary(*delta, c) {
                    s += &format!(
                        "| {:.0} % | {} | {:.4} | {:.4} |\n",
                        delta * 100.0,
                        c.name(),
                        v.itae_z,
                        v.max_dev_after_payload_m
                    );
                }
            }
        }
    }
    s += &super::spaces_report::markdown(&run.others(false), &run.others(true), &run.flights);
    s += &robust_markdown(results);
    s
}

use super::summary::sci;

/// table.md's robust-tuning sections: the robust gains, the held-out
/// spread, the stress set.
fn robust_markdown(results: &Results) -> String {
    let mut s = String::new();
    if let Some(r) = &results.robust {
        s += &format!(
            "\n## Robust tuning ({} training scenarios, cost.aggregate = {})\n\n| family | Ge | Gd | Gu |\n|---|---|---|---|\n",
            r.scenarios, r.aggregate
        );
        for (fam, g) in &r.gains {
            s += &format!("| {fam} | {:.4} | {:.4} | {:.4} |\n", g.ge, g.gd, g.gu);
        }
        s += &format!("\nBest robust cost: {}\n", sci(r.best_cost));
    }
    if let Some(h) = &results.holdout {
        let m = h.values().next().map(|v| v.scenarios).unwrap_or(0);
        s += &format!("\n## Held-out validation ({m} scenarios never seen by the tuner)\n\nWeighted ITAE (a diverged flight counts as its penalty, shown as \"diverged\"); per channel the p90 ITAE.\n\n| controller | median | p90 | max | diverged | x p90 | y p90 | z p90 | ψ p90 |\n|---|---|---|---|---|---|---|---|---|\n");
        for (name, v) in sorted_contenders(h) {
            s += &format!(
                "| {name} | {} | {} | {} | {} / {} | {} | {} | {} | {} |\n",
                sci(v.cost.median),
                sci(v.cost.p90),
                sci(v.cost.max),
                v.diverged,
                v.scenarios,
                sci(v.x.p90),
                sci(v.y.p90),
                sci(v.z.p90),
                sci(v.psi.p90)
            );
        }
        s += "\nDiverged in (replay with `simulate --scenario OUT:K`; K is the scenario's place in data/ensemble.json):\n\n";
        for (name, v) in sorted_contenders(h) {
            let shown: Vec<&str> = v.diverged_in.iter().take(12).map(|n| n.as_str()).collect();
            let more = v.diverged_in.len().saturating_sub(shown.len());
            s += &format!(
                "- {name}: {}{}\n",
                if shown.is_empty() {
                    "none".to_string()
                } else {
                    shown.join(", ")
                },
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            );
        }
    }
    if let Some(st) = &results.stress {
        let names: Vec<&str> = st
            .values()
            .next()
            .map(|per| sorted_contenders(per).into_iter().map(|(n, _)| n).collect())
            .unwrap_or_default();
        s += &format!(
            "\n## Stress set (weighted ITAE)\n\n| case | {} |\n|---|{}\n",
            names.join(" | "),
            "---|".repeat(names.len())
        );
        for case in crate::ensemble::stress::stress_names() {
            if let Some(per) = st.get(case) {
                let cells: Vec<String> = names
                    .iter()
                    .map(|n| per.get(*n).map(|v| sci(v.cost as f64)).unwrap_or_default())
                    .collect();
                s += &format!("| {case} | {} |\n", cells.join(" | "));
            }
        }
    }
    s
}

/// A swarm's history in results.json's fixed format: without the per-iteration
/// median (kept in the checkpoints and drawn in the convergence figures), so
/// the paper's default run writes the same results.json as before it was kept.
fn paper_history(h: &[HistoryEntry]) -> Vec<HistoryEntry> {
    h.iter()
        .map(|e| HistoryEntry {
            median_cost: None,
            ..e.clone()
        })
        .collect()
}

/// Contenders in report order ([`super::validate::contender_names`]; the map sorts by name).
fn sorted_contenders<V>(m: &BTreeMap<String, V>) -> Vec<(&str, &V)> {
    super::validate::contender_names()
        .into_iter()
        .filter_map(|n| m.get_key_value(&n).map(|(k, v)| (k.as_str(), v)))
        .collect()
}

/// Writes everything into `dir` (the folders of [`crate::fsutil::outdir`]); returns
/// the results it wrote.
pub fn write_all(dir: &Path, cfg: &Config, o: &TuneRun) -> Result<Results> {
    let results = Results::new(cfg, o);
    write_atomic(&dir.join("results.json"), results.to_json()?.as_bytes())?;
    // The effective config: what `quadtune export --from` rebuilds the
    // tuned controller with.
    write_atomic(&dir.join("config.toml"), cfg.to_toml().as_bytes())?;
    let table = table_markdown(cfg, o, &results);
    write_atomic(&dir.join("table.md"), table.as_bytes())?;
    // Every swarm of the run, once: its figure and its place in the report.
    let swarms = super::figures::swarms(o);
    super::figures::write(dir, cfg, o, &swarms)?;
    if let Some(r) = &o.robust {
        let data = outdir::folder(dir, outdir::DATA)?;
        write_atomic(
            &data.join(crate::ensemble::ENSEMBLE_FILE),
            r.ensemble.to_json()?.as_bytes(),
        )?;
    }
    super::spaces_report::write(dir, cfg, &o.others(false), &o.others(true))?;
    super::report_page::write(dir, cfg, &table, &swarms)?;
    o.families.write_dir(dir)?;
    let controllers = outdir::folder(dir, outdir::CONTROLLERS)?;
    for (f, fis) in o.families.fis.iter().enumerate() {
        let g = &o.best_gains()[3 * f..3 * f + 3];
        let tuned = fis.scaled(&[g[0] as f64, g[1] as f64], g[2] as f64)?;
        let name = FAMILIES[f];
        fis_file::save(&tuned, &controllers.join(format!("tuned_{name}.fis")))?;
        write_atomic(
            &controllers.join(format!("tuned_{name}.json")),
            serde_json::to_string_pretty(&tuned)?.as_bytes(),
        )?;
    }
    Ok(results)
}
