//! `quadtune study`: spaces × optimisers × seeds at equal budget (docs/design.md §12).

use super::options::ConfigOpt;
use super::output::out;
use crate::config::{OptimizerKind, SpaceKind};
use crate::fsutil::{canonical_json, ensure_dir, lock_dir, write_atomic};
use crate::swarm::observer::{Flown, LogObserver, Observer, RateObserver};
use crate::swarm::state::SolverState;
use crate::tune::{study, RunOptions};
use anyhow::Result;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Output directory (study.json, study.md, study_convergence.png, runs/).
    #[arg(long, default_value = "study")]
    pub out: PathBuf,
    #[command(flatten)]
    pub device: super::options::DeviceOpt,
    /// Overrides study.spaces (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "SPACE")]
    pub space: Vec<SpaceKind>,
    /// Overrides study.optimizers (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "OPTIMIZER")]
    pub optimizer: Vec<OptimizerKind>,
    /// Overrides study.seeds.
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Overrides study.flights: the budget of every run, in points.
    #[arg(long)]
    pub flights: Option<usize>,
    /// Overrides pso.particles.
    #[arg(long)]
    pub particles: Option<usize>,
    /// Keep the runs already finished in OUT/runs and continue the
    /// interrupted one from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// A wall-clock budget (90s, 15m, 1h30m): the study stops at the first
    /// iteration boundary past it, the run in flight checkpointed, and
    /// exits with status 3; --resume continues it.
    #[arg(long, value_name = "DURATION")]
    pub max_time: Option<super::options::MaxTime>,
    /// Print every iteration (default: one line per run).
    #[arg(long, short)]
    pub verbose: bool,
    /// Fly only the runs whose place in the study's order (spaces ×
    /// optimizers × seeds) is ≡ I mod N, into OUT/runs (a job array's
    /// task); `auto` reads SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT or
    /// JOB_COMPLETION_INDEX with --shards. Then `--merge` writes the study.
    #[arg(long, value_name = "I/N|auto", conflicts_with = "merge")]
    pub shard: Option<String>,
    /// The shard count for `--shard auto` (a Kubernetes Indexed Job's completions).
    #[arg(long, value_name = "N", requires = "shard")]
    pub shards: Option<usize>,
    /// Write study.json, study.md and the figure into --out from the runs
    /// of these directories (the shards' --out, or a shared runs/): every
    /// run once, from the same config and quadtune version. Flies nothing.
    #[arg(long, value_name = "DIR", num_args = 1..)]
    pub merge: Vec<PathBuf>,
}

pub fn run(a: StudyArgs) -> Result<()> {
    let overrides = |cfg: &mut crate::config::Config| {
        if !a.space.is_empty() {
            cfg.study.spaces = a.space.clone();
        }
        if !a.optimizer.is_empty() {
            cfg.study.optimizers = a.optimizer.clone();
        }
        if let Some(k) = a.seeds {
            cfg.study.seeds = k;
        }
        if let Some(f) = a.flights {
            cfg.study.flights = f;
        }
        if let Some(p) = a.particles {
            cfg.pso.particles = p;
        }
    };
    // A merge without --config or --preset merges the study its run files
    // record; with one, that study's runs (others are refused by fingerprint).
    let cfg = if !a.merge.is_empty() && a.config.config.is_none() && a.config.preset.is_none() {
        super::options::with_overrides(study::merged_config(&a.merge)?, overrides)?
    } else {
        a.config.load_with(overrides)?
    };
    ensure_dir(&a.out)?;
    if !a.merge.is_empty() {
        let _lock = lock_dir(&a.out, "study --merge")?;
        let runs = study::gather(&cfg, &a.merge)?;
        let s = study::assemble(&cfg, &runs)?;
        study::write(&a.out, &s)?;
        out(&study::markdown(&s));
        out(&format!(
            "\nmerged {} runs from {} directories; wrote {}\n",
            runs.len(),
            a.merge.len(),
            a.out.display()
        ));
        return Ok(());
    }
    let shard = match a.shard.as_deref() {
        None => study::Shard::ALL,
        Some("auto") => study::Shard::from_env(&|k| std::env::var(k).ok(), a.shards)?,
        Some(s) => study::Shard::parse(s)?,
    };
    // Shards may share one OUT (a shared runs/): each locks its own share.
    let _lock = if shard == study::Shard::ALL {
        lock_dir(&a.out, "study")?
    } else {
        crate::fsutil::lock_named(
            &a.out,
            &format!(".quadtune-shard-{}-of-{}.lock", shard.index, shard.count),
            &format!("study --shard {}/{}", shard.index, shard.count),
        )?
    };
    let mut backend = a.device.backend()?;
    let st = &cfg.study;
    out(&format!(
        "device: {}\nstudy: {} spaces × {} optimizers × {} seeds, {} points per run{}\n",
        backend.describe(),
        st.spaces.len(),
        st.optimizers.len(),
        st.seeds,
        st.flights,
        if cfg.ensemble.training > 0 {
            format!(
                " on {} ensemble training scenarios, {} held-out",
                cfg.ensemble.training, cfg.ensemble.holdout
            )
        } else {
            String::new()
        }
    ));
    // What it can cost, before it flies (a shard flies its share of it).
    let budget = crate::tune::budget::Budget::of_study(&cfg);
    out(&format!("plan: {}\n", budget.describe()));
    let counter = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let flown = Flown::new(budget.steps(), counter.clone());
    let mut log = LogObserver::new(std::io::stdout());
    let mut rate = RateObserver::new(std::io::stdout(), flown);
    let mut observers: Vec<&mut dyn Observer<dyn SolverState>> = Vec::new();
    if a.verbose {
        observers.push(&mut log);
    }
    observers.push(&mut rate);
    let opts = RunOptions {
        checkpoint: None,
        resume: a.resume,
        stop: Some(super::tune::stop_on_signals()?),
        deadline: a.max_time.map(|m| crate::tune::Deadline::after(m.0)),
        flown: Some(counter),
    };
    let (runs, timing) = study::run(
        &cfg,
        backend.as_mut(),
        &a.out,
        shard,
        &opts,
        &mut observers,
        &mut |line| out(line),
    )?;
    #[derive(serde::Serialize)]
    struct TimingFile<'a> {
        device: String,
        #[serde(flatten)]
        timing: &'a study::Timing,
    }
    let timing_file = if shard == study::Shard::ALL {
        "study_timing.json".to_string()
    } else {
        format!("study_timing_shard_{}_of_{}.json", shard.index, shard.count)
    };
    write_atomic(
        &a.out.join(timing_file),
        canonical_json(&TimingFile {
            device: backend.describe(),
            timing: &timing,
        })?
        .as_bytes(),
    )?;
    if shard != study::Shard::ALL {
        out(&format!(
            "shard {}/{}: {} of {} runs in {:.1} s into {}; `quadtune study --merge` writes the study\n",
            shard.index,
            shard.count,
            runs.len(),
            study::plan(&cfg).len(),
            timing.total_s,
            a.out.join("runs").display()
        ));
        return Ok(());
    }
    let s = study::assemble(&cfg, &runs)?;
    study::write(&a.out, &s)?;
    out(&study::markdown(&s));
    out(&format!(
        "\nstudy: {:.1} s in all (this process); wrote {}\n",
        timing.total_s,
        a.out.display()
    ));
    Ok(())
}
