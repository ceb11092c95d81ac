//! `quadtune study`: spaces × optimisers × seeds at equal budget (SPEC §12).

use super::options::ConfigOpt;
use super::output::out;
use crate::config::{OptimizerKind, SpaceKind};
use crate::fsutil::{canonical_json, ensure_dir, lock_dir, write_atomic};
use crate::swarm::observer::{LogObserver, Observer};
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
    /// Print every iteration (default: one line per run).
    #[arg(long, short)]
    pub verbose: bool,
}

pub fn run(a: StudyArgs) -> Result<()> {
    let cfg = a.config.load_with(|cfg| {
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
    })?;
    ensure_dir(&a.out)?;
    let _lock = lock_dir(&a.out, "study")?;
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
    let mut log = LogObserver {
        out: std::io::stdout(),
    };
    let mut observers: Vec<&mut dyn Observer<dyn SolverState>> = Vec::new();
    if a.verbose {
        observers.push(&mut log);
    }
    let opts = RunOptions {
        checkpoint: None,
        resume: a.resume,
        stop: Some(super::tune::stop_on_signals()?),
    };
    let (s, timing) = study::run(
        &cfg,
        backend.as_mut(),
        &a.out,
        &opts,
        &mut observers,
        &mut |line| out(line),
    )?;
    study::write(&a.out, &s)?;
    #[derive(serde::Serialize)]
    struct TimingFile<'a> {
        device: String,
        #[serde(flatten)]
        timing: &'a study::Timing,
    }
    write_atomic(
        &a.out.join("study_timing.json"),
        canonical_json(&TimingFile {
            device: backend.describe(),
            timing: &timing,
        })?
        .as_bytes(),
    )?;
    out(&study::markdown(&s));
    out(&format!(
        "\nstudy: {:.1} s in all (this process); wrote {}\n",
        timing.total_s,
        a.out.display()
    ));
    Ok(())
}
