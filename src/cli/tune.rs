//! `quadtune tune`: the whole paper on embedded defaults.

use super::options::ConfigOpt;
use super::output::out;
use crate::engine;
use crate::swarm::observer::{Flown, LogObserver, Observer, ProgressObserver, RateObserver};
use crate::swarm::state::SolverState;
use crate::tune::{self, results};
use anyhow::Result;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Output directory: results.json, table.md, report.html at the top;
    /// figures/, controllers/, data/, checkpoints/.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub device: super::options::DeviceOpt,
    /// Overrides pso.particles.
    #[arg(long)]
    pub particles: Option<usize>,
    /// Overrides pso.iterations.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Overrides pso.seed (and cmaes.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Overrides tune.optimizer: pso (the paper's) or cmaes.
    #[arg(long, value_enum)]
    pub optimizer: Option<crate::config::OptimizerKind>,
    /// Overrides tune.spaces (repeatable, or comma-separated): the search
    /// spaces tuned. The paper's `scaling` always runs (Table 6); `pid` and
    /// `anfis` are tuned beside it (beyond.json). `--space scaling` alone
    /// runs only the paper's.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "SPACE")]
    pub space: Vec<crate::config::SpaceKind>,
    /// Overrides ensemble.training: tune on N drawn scenarios (docs/design.md §11).
    #[arg(long, value_name = "N")]
    pub ensemble: Option<usize>,
    /// Overrides ensemble.holdout: validate every controller on M held-out scenarios.
    #[arg(long, value_name = "M")]
    pub holdout: Option<usize>,
    /// Overrides tune.prune: exact pruning of the swarm's flights (the same
    /// swarm, bit for bit, fewer steps flown).
    #[arg(long, value_enum, value_name = "on|off")]
    pub prune: Option<super::options::Switch>,
    /// Checkpoint written after every iteration (default
    /// OUT/checkpoints/checkpoint.json; the other swarms' beside it,
    /// checkpoint_robust.json, checkpoint_pid.json, …).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Continue from the checkpoint to the same result a whole run gives.
    #[arg(long)]
    pub resume: bool,
    /// A wall-clock budget (90s, 15m, 1h30m): the run stops at the first
    /// iteration boundary past it, its checkpoints complete, and exits with
    /// status 3; --resume continues it to the identical result.
    #[arg(long, value_name = "DURATION")]
    pub max_time: Option<super::options::MaxTime>,
    /// No per-iteration lines.
    #[arg(long, short)]
    pub quiet: bool,
}

/// SIGINT and SIGTERM set `flag` to their number (the swarm then stops
/// after the iteration in flight, its checkpoint written); a second one
/// ends the process at once with 128 + the signal.
pub(super) fn stop_on_signals() -> Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let flag = Arc::new(AtomicUsize::new(0));
    let noted = Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, noted.clone())?;
        signal_hook::flag::register(sig, noted.clone())?;
        signal_hook::flag::register_usize(sig, flag.clone(), sig as usize)?;
    }
    Ok(flag)
}

pub fn run(a: TuneArgs) -> Result<()> {
    let overrides = tune::overrides::TuneOverrides {
        particles: a.particles,
        iterations: a.iterations,
        seed: a.seed,
        optimizer: a.optimizer,
        spaces: a.space.clone(),
        ensemble: a.ensemble,
        holdout: a.holdout,
        prune: a.prune.map(|s| s == super::options::Switch::On),
    };
    let cfg = a.config.load_with(|cfg| overrides.apply(cfg))?;
    // The device before the directory: a bad --threads or --adapter leaves
    // nothing behind.
    let mut backend = a.device.backend()?;
    out(&format!("device: {}\n", backend.describe()));
    let e = &cfg.ensemble;
    if e.is_on() {
        out(&format!(
            "ensemble: the nominal swarm, then {} on {} training scenarios; {} held-out scenarios{}\n",
            if e.training > 0 { "a robust swarm" } else { "no robust swarm" },
            e.training,
            e.holdout,
            if e.stress { " and the stress set" } else { "" }
        ));
    }
    // What it can cost, before it flies (docs/tune.md, "How long").
    let budget = tune::budget::Budget::of(&cfg);
    out(&format!("plan: {}\n", budget.describe()));
    let counter = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let flown = Flown::new(budget.steps(), counter.clone());
    let mut log = LogObserver::new(std::io::stdout());
    let mut rate = RateObserver::new(std::io::stdout(), flown.clone());
    let mut progress = ProgressObserver::new(cfg.optimizer_shape().1, 0).with_budget(flown);
    let mut observers: Vec<&mut dyn Observer<dyn SolverState>> = Vec::new();
    if !a.quiet {
        observers.push(&mut log);
        observers.push(&mut rate);
    }
    if std::io::stderr().is_terminal() {
        observers.push(&mut progress);
    }
    let job = engine::tune::Job {
        out: Some(&a.out),
        checkpoint: a.checkpoint.clone(),
        resume: a.resume,
        stop: Some(stop_on_signals()?),
        max_time: a.max_time.map(|m| m.0),
        flown: Some(counter),
    };
    if cfg.controller.cascade != crate::config::Cascade::Paper {
        let tuned = engine::tune::tune_firmware(&cfg, backend.as_mut(), &job, &mut observers)?;
        firmware_summary(&tuned, &a.out);
        return Ok(());
    }
    let tuned = engine::tune::tune(&cfg, backend.as_mut(), &job, &mut observers)?;
    let (run, results) = (&tuned.run, &tuned.results);
    let info = tuned
        .info
        .as_ref()
        .expect("a tune into a directory writes run.json");
    let total = info.total_s;
    let t = &run.timings;
    out(&results::table_markdown(&cfg, run, results));
    out(&format!(
        "\nswarm: {} flights of up to {} steps, {} particle-steps actually flown in {:.2} s ({:.2} M particle-steps/s); training {:.2} s; total {:.2} s\n",
        run.paper().evaluations,
        cfg.steps(),
        run.paper().steps_flown,
        t.swarm_s,
        info.particle_steps_per_s / 1e6,
        t.training_s,
        total,
    ));
    let robust = run.swarm(crate::config::SpaceKind::Scaling, true);
    if let Some(r) = robust.filter(|r| r.evaluations > 0) {
        out(&format!(
            "robust swarm: {} flights, {} particle-steps in {:.2} s ({:.2} M particle-steps/s); validation {:.2} s\n",
            r.evaluations,
            r.steps_flown,
            r.swarm_s,
            r.steps_flown as f64 / r.swarm_s.max(1e-9) / 1e6,
            t.validation_s
        ));
    }
    out(&format!(
        "wrote {0}: results.json, table.md, figures/, controllers/, data/, checkpoints/\nthe report: {1}\n",
        a.out.display(),
        a.out.join("report.html").display()
    ));
    Ok(())
}

/// What a firmware tune prints: each swarm's best against the defaults,
/// the held-out spread, where it wrote.
fn firmware_summary(tuned: &engine::tune::FirmwareTuned, dir: &std::path::Path) {
    let r = &tuned.results;
    out(&format!(
        "{} cascade on {}: firmware defaults cost {:.6} on the nominal flight\n",
        r.cascade,
        r.airframe.as_deref().unwrap_or("the paper's plant"),
        r.defaults_cost
    ));
    for (key, s) in &r.swarms {
        out(&format!(
            "{key}: best cost {:.6} over {} scenario(s), {} flights, {} iterations ({} dimensions)\n",
            s.best_cost, s.scenarios, s.flights, s.iterations, r.dimensions
        ));
    }
    if let Some(h) = &r.holdout {
        for (name, v) in h {
            out(&format!(
                "held-out {name}: median {:.4e}, p90 {:.4e}, diverged {}/{}\n",
                v.cost.median, v.cost.p90, v.diverged, v.scenarios
            ));
        }
    }
    if let Some(info) = &tuned.info {
        let steps: u64 = info.particle_steps.values().sum();
        out(&format!(
            "swarms: {steps} particle-steps actually flown in {:.2} s; validation {:.2} s; total {:.2} s\n",
            info.swarm_s, info.validation_s, info.total_s
        ));
    }
    out(&format!(
        "wrote {}: results.json, table.md, report.html, config.toml, run.json, checkpoints/\n",
        dir.display()
    ));
}
