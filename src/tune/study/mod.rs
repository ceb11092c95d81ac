//! `quadtune study` (docs/design.md §12): is the fuzzy part worth it? Every (search
//! space × optimiser) of `[study]`, `seeds` seeds each, the same budget in
//! flights for all, on the paper's scenarios — or, with `[ensemble]` on, on
//! its training scenarios with every best controller then flown on the
//! held-out ones. Medians and inter-quartile ranges over seeds, not one
//! lucky run.
//!
//! Each run is a whole tuning search through the same path as `tune`
//! (`swarm()`, checkpoints every iteration). A finished run is kept as
//! `runs/{space}-{optimizer}-{seed}.json`, so `--resume` skips it and
//! continues the interrupted one from its checkpoint: a resumed study writes
//! the same study.json as an uninterrupted one. Nothing in study.json
//! depends on the machine (timings go to study_timing.json).
//!
//! Equal budget: PSO keeps `pso.particles` and flies ⌊flights/particles⌋
//! iterations; CMA-ES keeps its λ for the space's dimension and flies
//! ⌊flights/λ⌋ generations, without IPOP restarts (a restart doubles λ,
//! which would break the budget). Both then evaluate at most `flights`
//! points; the flights each actually flew are reported.

use super::problem::{scenario_params, tuning_scenarios_of, TuneProblem};
use super::search::{swarm, RunOptions};
use super::space::Space;
use super::swarm_spec::{Scenarios, SwarmSpec};
use crate::backend::{Backend, Batch};
use crate::config::{Config, OptimizerKind, SpaceKind};
use crate::controllers::Families;
use crate::ensemble::{Scenario, Split};
use crate::fsutil::{canonical_json, nonfinite, write_atomic};
use crate::kernel::flight::Status;
use crate::report::plots::nearest_rank;
use crate::swarm::observer::Observer;
use crate::swarm::state::SolverState;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

mod report;
mod shard;
pub use report::{markdown, write};
pub use shard::Shard;

/// How one run did on the held-out scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeldOut {
    /// Weighted ITAE over the held-out scenarios (a diverged flight counts
    /// as its penalty ≥ 10³⁰), nearest rank.
    #[serde(with = "nonfinite")]
    pub median: f64,
    #[serde(with = "nonfinite")]
    pub p90: f64,
    pub diverged: usize,
    pub scenarios: usize,
}

/// One (space, optimiser, seed) run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRun {
    pub space: SpaceKind,
    pub optimizer: OptimizerKind,
    pub seed: u64,
    #[serde(with = "nonfinite")]
    pub best_cost: f64,
    /// Points evaluated × tuning scenarios.
    pub flights: usize,
    /// Particle-steps actually flown while tuning (diverged and, with
    /// `tune.prune`, pruned flights stop early), mining included.
    #[serde(default)]
    pub steps_flown: u64,
    /// Points evaluated per iteration (PSO particles, CMA-ES λ).
    pub points_per_iteration: usize,
    /// Best cost so far after each iteration.
    #[serde(with = "nonfinite::vec")]
    pub convergence: Vec<f64>,
    pub best: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub holdout: Option<HeldOut>,
    /// The best point on the stress set (`ensemble.stress`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub stress: Option<HeldOut>,
}

/// Median and inter-quartile range (nearest rank) over seeds.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OverSeeds {
    #[serde(serialize_with = "nonfinite::serialize")]
    pub median: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub q1: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub q3: f64,
    #[serde(serialize_with = "nonfinite::serialize")]
    pub iqr: f64,
}

impl OverSeeds {
    pub fn of(values: impl Iterator<Item = f64>) -> OverSeeds {
        let mut v: Vec<f64> = values.collect();
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            return OverSeeds {
                median: f64::NAN,
                q1: f64::NAN,
                q3: f64::NAN,
                iqr: f64::NAN,
            };
        }
        let (q1, q3) = (nearest_rank(&v, 0.25), nearest_rank(&v, 0.75));
        OverSeeds {
            median: nearest_rank(&v, 0.5),
            q1,
            q3,
            iqr: q3 - q1,
        }
    }
}

/// One combination over its seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Combination {
    pub space: SpaceKind,
    pub optimizer: OptimizerKind,
    pub dimensions: usize,
    /// The tuned controller's name (PSO-PID, …), whatever the optimiser.
    pub controller: &'static str,
    pub runs: Vec<StudyRun>,
    pub best_cost: OverSeeds,
    /// Median held-out cost of each seed, over seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout_median: Option<OverSeeds>,
    /// 90th percentile held-out cost of each seed, over seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout_p90: Option<OverSeeds>,
    /// Held-out flights diverged, summed over seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout_diverged: Option<usize>,
    /// Held-out flights diverged per seed, over seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout_diverged_per_seed: Option<OverSeeds>,
    /// Stress-set flights diverged, summed over seeds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stress_diverged: Option<usize>,
    /// Particle-steps flown per run, over seeds.
    pub steps_flown: OverSeeds,
}

/// study.json.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    pub note: &'static str,
    /// Budget per run, in points (× scenarios = flights).
    pub budget_points: usize,
    /// Scenarios every point flies: the paper's, or the ensemble's training set.
    pub scenarios: usize,
    pub robust: bool,
    pub combinations: Vec<Combination>,
}

/// Where a study writes its runs.
fn run_file(dir: &Path, space: SpaceKind, opt: OptimizerKind, seed: u64) -> PathBuf {
    dir.join("runs")
        .join(format!("{space}-{}-{seed}.json", opt.key()))
}

/// `cfg` for one run: the optimiser, the seed, and the length that spends
/// `budget` points in a `dim`-dimensional space.
pub fn run_config(
    cfg: &Config,
    opt: OptimizerKind,
    seed: u64,
    dim: usize,
    budget: usize,
) -> Config {
    let mut c = cfg.clone();
    c.tune.optimizer = opt;
    c.pso.seed = seed;
    c.cmaes.seed = seed;
    (opt.entry().fit_budget)(&mut c, dim, budget);
    // A study's run is one search: CMA-ES without restarts.
    c.cmaes.restarts = 0;
    c
}

/// Seconds per run (study_timing.json; never part of study.json).
#[derive(Debug, Default, Serialize)]
pub struct Timing {
    pub runs: Vec<(String, f64)>,
    pub total_s: f64,
}

/// One run of the study, in its fixed order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunKey {
    pub order: usize,
    pub space: SpaceKind,
    pub optimizer: OptimizerKind,
    pub seed: u64,
}

impl RunKey {
    pub fn name(&self) -> String {
        format!(
            "{} × {} seed {}",
            self.space,
            self.optimizer.key(),
            self.seed
        )
    }

    /// `runs/{space}-{optimizer}-{seed}.json` under `dir`.
    pub fn file(&self, dir: &Path) -> PathBuf {
        run_file(dir, self.space, self.optimizer, self.seed)
    }
}

/// Every run of `cfg`'s study, in the fixed order shards count in.
pub fn plan(cfg: &Config) -> Vec<RunKey> {
    let st = &cfg.study;
    let mut out = Vec::new();
    for &space in &st.spaces {
        for &optimizer in &st.optimizers {
            for k in 0..st.seeds {
                out.push(RunKey {
                    order: out.len(),
                    space,
                    optimizer,
                    seed: st.seed + k as u64,
                });
            }
        }
    }
    out
}

/// A run as kept in `runs/`: the run, and which quadtune and which
/// configuration made it, so that `--resume` and `--merge` take only runs
/// of this study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    /// "quadtune 0.1.0".
    pub producer: String,
    /// The study's configuration fingerprint (`tune::fingerprint`).
    pub fingerprint: String,
    /// The study's whole configuration (`Config::to_toml`), so that the
    /// runs of one study merge from their directories alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<String>,
    pub run: StudyRun,
}

fn producer() -> String {
    format!("quadtune {}", env!("CARGO_PKG_VERSION"))
}

/// `file` as a run file, or a one-line refusal.
fn read_run_file(file: &Path) -> Result<RunFile> {
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("reading {}", file.display()))
        .map_err(crate::error::bad_input)?;
    serde_json::from_str(&text).map_err(|e| {
        crate::error::bad(format!(
            "{} is not a run file of this quadtune ({e}); remove it to fly the run again",
            file.display()
        ))
    })
}

/// Reads `file` as run `key` of the study whose fingerprint is `fingerprint`;
/// a file of another version, configuration or run is a one-line error.
pub fn read_run(file: &Path, key: &RunKey, fingerprint: &str) -> Result<StudyRun> {
    let f = read_run_file(file)?;
    if f.producer != producer() {
        return Err(crate::error::bad(format!(
            "{} was written by {}, not {}: remove it, or merge with that version",
            file.display(),
            f.producer,
            producer()
        )));
    }
    if f.fingerprint != fingerprint {
        return Err(crate::error::bad(format!(
            "{} belongs to another study configuration (fingerprint {}, this study's {fingerprint}): use the same --config for every shard and the merge",
            file.display(),
            f.fingerprint
        )));
    }
    let r = &f.run;
    if (r.space, r.optimizer, r.seed) != (key.space, key.optimizer, key.seed) {
        return Err(crate::error::bad(format!(
            "{} holds run {} × {} seed {}, not {}",
            file.display(),
            r.space,
            r.optimizer.key(),
            r.seed,
            key.name()
        )));
    }
    Ok(f.run)
}

/// Flies (or, resuming, keeps) the runs of `shard` into `dir/runs`, and
/// returns them in the study's order. A run file from another version or
/// configuration is refused, never trusted.
pub fn run(
    cfg: &Config,
    backend: &mut dyn Backend,
    dir: &Path,
    shard: Shard,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer<dyn SolverState>],
    progress: &mut dyn FnMut(&str),
) -> Result<(Vec<StudyRun>, Timing)> {
    let start = Instant::now();
    let st = &cfg.study;
    if cfg.controller.cascade != crate::config::Cascade::Paper
        || st
            .spaces
            .iter()
            .any(|s| s.cascade() != cfg.controller.cascade)
    {
        return Err(crate::error::bad(
            "study compares the paper cascade's spaces; the crazyflie cascade's space is not in the study yet (--cascade paper studies the paper's cascade on this airframe)",
        ));
    }
    let fingerprint = super::fingerprint(cfg);
    let fam = Families::train(cfg)?;
    let robust = cfg.ensemble.training > 0;
    let drawn = robust
        .then(|| crate::ensemble::sample::ensemble(cfg))
        .transpose()?;
    let training: Vec<&Scenario> = drawn
        .as_ref()
        .map(|e| e.of_split(Split::Training))
        .unwrap_or_default();
    let holdout: Vec<&Scenario> = drawn
        .as_ref()
        .map(|e| e.of_split(Split::Holdout))
        .unwrap_or_default();
    let stress: Vec<&Scenario> = drawn
        .as_ref()
        .map(|e| e.of_split(Split::Stress))
        .unwrap_or_default();
    crate::fsutil::ensure_dir(&dir.join("runs"))?;
    backend.set_stop(opts.stop.clone());
    let mut timing = Timing::default();
    let mut runs = Vec::new();
    let keys = plan(cfg);
    for &kind in &st.spaces {
        let mine: Vec<&RunKey> = keys
            .iter()
            .filter(|k| k.space == kind && shard.takes(k.order))
            .collect();
        if mine.is_empty() {
            continue;
        }
        let space = Space::new(kind, cfg, &fam)?;
        let scenarios = if robust {
            scenario_params(cfg, Some(&fam), space.controller, &training)?
        } else {
            tuning_scenarios_of(cfg, Some(&fam), space.controller)?
        };
        let held = scenario_params(cfg, Some(&fam), space.controller, &holdout)?;
        let stressed = scenario_params(cfg, Some(&fam), space.controller, &stress)?;
        for key in mine {
            let (opt, seed) = (key.optimizer, key.seed);
            let file = key.file(dir);
            let name = key.name();
            if opts.resume && file.exists() {
                runs.push(read_run(&file, key, &fingerprint)?);
                progress(&format!("{name}: done before, kept\n"));
                continue;
            }
            let t = Instant::now();
            let rc = run_config(cfg, opt, seed, space.dim(), st.flights);
            let mut problem =
                TuneProblem::in_space(space.clone(), scenarios.clone(), &rc, &mut *backend);
            problem.record_steps = true;
            let ck = file.with_extension("checkpoint.json");
            let run_opts = RunOptions {
                checkpoint: Some(ck.clone()),
                resume: opts.resume,
                stop: opts.stop.clone(),
                deadline: opts.deadline,
                flown: opts.flown.clone(),
            };
            let spec = SwarmSpec {
                space: kind,
                scenarios: if robust {
                    Scenarios::Robust(scenarios.len())
                } else {
                    Scenarios::Nominal
                },
                optimizer: opt,
            };
            let tuned = swarm(&rc, &mut problem, &spec, Some(&ck), &run_opts, observers)?;
            let mut fly = |set: &[crate::kernel::params::FlightParams]| {
                (!set.is_empty())
                    .then(|| fly_holdout(&mut *backend, &space, set, &tuned.best))
                    .transpose()
            };
            let (holdout, stress) = (fly(&held)?, fly(&stressed)?);
            let r = StudyRun {
                space: kind,
                optimizer: opt,
                seed,
                best_cost: tuned.best_cost,
                flights: tuned.points * scenarios.len(),
                points_per_iteration: rc.optimizer_shape_for(space.dim()).0,
                convergence: tuned.history.iter().map(|h| h.best_cost).collect(),
                steps_flown: tuned.history.iter().filter_map(|h| h.steps).sum(),
                best: tuned.best.clone(),
                holdout,
                stress,
            };
            let kept = RunFile {
                producer: producer(),
                fingerprint: fingerprint.clone(),
                config: Some(cfg.to_toml()),
                run: r.clone(),
            };
            write_atomic(&file, canonical_json(&kept)?.as_bytes())?;
            let _ = std::fs::remove_file(&ck);
            let secs = t.elapsed().as_secs_f64();
            progress(&format!(
                "{name}: best {:.6} in {} flights, {secs:.1} s\n",
                r.best_cost, r.flights
            ));
            timing.runs.push((name, secs));
            runs.push(r);
        }
    }
    backend.set_stop(None);
    timing.total_s = start.elapsed().as_secs_f64();
    runs.sort_by_key(|r| {
        keys.iter()
            .position(|k| (k.space, k.optimizer, k.seed) == (r.space, r.optimizer, r.seed))
    });
    Ok((runs, timing))
}

/// The directories holding `runs/` for `--merge DIR…` (a shard's output
/// directory, or its `runs/` itself), each checked to have one.
fn runs_dirs(dirs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    dirs.iter()
        .map(|d| {
            let home = if d.file_name().is_some_and(|n| n == "runs") && !d.join("runs").is_dir() {
                d.parent().map(Path::to_path_buf).unwrap_or_default()
            } else {
                d.clone()
            };
            if home.join("runs").is_dir() {
                Ok(home)
            } else {
                Err(crate::error::bad(format!(
                    "--merge {}: no runs/ directory there (a shard's --out, or its runs/)",
                    d.display()
                )))
            }
        })
        .collect()
}

/// The configuration of the study whose runs `dirs` hold, read from the
/// run files themselves: every run file there must be of one study (one
/// fingerprint), so runs of different studies are refused, naming two.
pub fn merged_config(dirs: &[PathBuf]) -> Result<Config> {
    let mut files = Vec::new();
    for d in runs_dirs(dirs)? {
        let mut here: Vec<PathBuf> = std::fs::read_dir(d.join("runs"))
            .with_context(|| format!("reading {}", d.join("runs").display()))
            .map_err(crate::error::bad_input)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        here.sort();
        files.extend(here);
    }
    let mut first: Option<(PathBuf, RunFile)> = None;
    for file in files {
        let f = read_run_file(&file)?;
        match &first {
            None => first = Some((file, f)),
            Some((a, fa)) if fa.fingerprint != f.fingerprint => {
                return Err(crate::error::bad(format!(
                    "{} and {} are runs of different studies (fingerprints {} and {}): merge each study on its own",
                    a.display(),
                    file.display(),
                    fa.fingerprint,
                    f.fingerprint
                )))
            }
            Some(_) => {}
        }
    }
    let Some((file, f)) = first else {
        return Err(crate::error::bad(
            "--merge: the directories hold no run files (runs/*.json)",
        ));
    };
    let Some(text) = f.config else {
        return Err(crate::error::bad(format!(
            "{} does not record its study's configuration: pass the study's --config to merge it",
            file.display()
        )));
    };
    Config::from_toml_str(&text, &file.display().to_string()).map_err(crate::error::bad_input)
}

/// The runs of `cfg`'s study gathered from the `runs/` of each directory in
/// `dirs` (a shard's output directory, or a `runs/` directory itself):
/// every run present, from this configuration and version; a run found
/// twice must be byte for byte the same file.
pub fn gather(cfg: &Config, dirs: &[PathBuf]) -> Result<Vec<StudyRun>> {
    let fingerprint = super::fingerprint(cfg);
    let runs_dirs = runs_dirs(dirs)?;
    let mut out = Vec::new();
    for key in plan(cfg) {
        let found: Vec<PathBuf> = runs_dirs
            .iter()
            .map(|d| key.file(d))
            .filter(|f| f.exists())
            .collect();
        let Some(first) = found.first() else {
            return Err(crate::error::bad(format!(
                "run {} ({}) is missing from every merged directory: run its shard (index {} mod N)",
                key.name(),
                key.file(Path::new("")).display(),
                key.order
            )));
        };
        let bytes = std::fs::read(first)?;
        for other in &found[1..] {
            if std::fs::read(other)? != bytes {
                return Err(crate::error::bad(format!(
                    "run {} differs between {} and {}: the same run must give the same bits",
                    key.name(),
                    first.display(),
                    other.display()
                )));
            }
        }
        out.push(read_run(first, &key, &fingerprint)?);
    }
    Ok(out)
}

/// study.json's content from the whole study's runs, in plan order.
pub fn assemble(cfg: &Config, runs: &[StudyRun]) -> Result<Study> {
    let st = &cfg.study;
    let robust = cfg.ensemble.training > 0;
    let keys = plan(cfg);
    if runs.len() != keys.len() {
        anyhow::bail!("{} runs for a study of {}", runs.len(), keys.len());
    }
    let mut combinations = Vec::new();
    for chunk in runs.chunks(st.seeds.max(1)) {
        let (kind, opt) = (chunk[0].space, chunk[0].optimizer);
        let runs = chunk.to_vec();
        combinations.push(Combination {
            space: kind,
            optimizer: opt,
            dimensions: chunk[0].best.len(),
            controller: crate::controllers::Controller::tuned_in(kind).name(),
            best_cost: OverSeeds::of(runs.iter().map(|r| r.best_cost)),
            holdout_median: robust
                .then(|| OverSeeds::of(runs.iter().filter_map(|r| r.holdout.map(|h| h.median)))),
            holdout_p90: robust
                .then(|| OverSeeds::of(runs.iter().filter_map(|r| r.holdout.map(|h| h.p90)))),
            holdout_diverged: robust.then(|| {
                runs.iter()
                    .filter_map(|r| r.holdout.map(|h| h.diverged))
                    .sum()
            }),
            holdout_diverged_per_seed: robust.then(|| {
                OverSeeds::of(
                    runs.iter()
                        .filter_map(|r| r.holdout.map(|h| h.diverged as f64)),
                )
            }),
            stress_diverged: runs.iter().any(|r| r.stress.is_some()).then(|| {
                runs.iter()
                    .filter_map(|r| r.stress.map(|h| h.diverged))
                    .sum()
            }),
            steps_flown: OverSeeds::of(runs.iter().map(|r| r.steps_flown as f64)),
            runs,
        });
    }
    let scenarios = if robust {
        cfg.ensemble.training
    } else {
        cfg.tune.scenarios.len()
    };
    Ok(Study {
        note: "docs/design.md §12: every space × optimiser at the same budget; medians and IQR (nearest rank) over seeds",
        budget_points: st.flights,
        scenarios,
        robust,
        combinations,
    })
}

/// The best point flown on every held-out scenario (one batch).
fn fly_holdout(
    backend: &mut dyn Backend,
    space: &Space,
    held: &[crate::kernel::params::FlightParams],
    best: &[f64],
) -> Result<HeldOut> {
    let (gains, ctl) = space.flown(&[best.to_vec()])?;
    let r = backend.run_results(&Batch::new(held, &gains).with_controllers(&ctl))?;
    let mut costs: Vec<f64> = r.iter().map(|f| f.cost as f64).collect();
    costs.sort_by(f64::total_cmp);
    Ok(HeldOut {
        median: nearest_rank(&costs, 0.5),
        p90: nearest_rank(&costs, 0.9),
        diverged: r.iter().filter(|f| f.status == Status::Diverged).count(),
        scenarios: r.len(),
    })
}
