//! The `quadtune` command line: clap-derive options → a validated plain
//! config → a `run` returning `anyhow::Result`. Errors print as one line;
//! bad input exits with status 2, any other failure with 1.

mod bench;
mod config_cmd;
mod export;
mod gpu_cmds;
mod identify;
mod optimize;
pub mod options;
pub mod output;
pub mod simulate;
mod study;
pub mod train;
pub mod tune;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "quadtune",
    version,
    about = "Tune ANFIS+I quadrotor controllers with a particle swarm (Housny et al. 2020)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the embedded default configuration (TOML).
    Config(config_cmd::ConfigArgs),
    /// Fly one flight, print its step metrics, write metrics.json, a CSV trajectory and figures.
    Simulate(simulate::SimulateArgs),
    /// Train a general ANFIS (Jang's hybrid learning) on a CSV; write MATLAB .fis or JSON.
    Train(train::TrainArgs),
    /// The whole paper: PID → training data → four ANFIS → PSO → Table 6, payload test, figures
    /// (a firmware cascade, e.g. on --airframe crazyflie21: its own gains, validated held-out).
    Tune(tune::TuneArgs),
    /// Particle-steps per second: CPU (1 thread, all threads) and GPU side by side.
    Bench(bench::BenchArgs),
    /// List the GPU adapters wgpu finds, with the limits that matter.
    Adapters(gpu_cmds::AdaptersArgs),
    /// Fly the same random swarm on the CPU and the GPU and compare bit for bit.
    Verify(gpu_cmds::VerifyArgs),
    /// Train the paper's four controller ANFIS (xy, z, att, yaw) on the PID flight.
    TrainControllers(train::TrainControllersArgs),
    /// An optimiser (PSO or CMA-ES) on a standard test function: best value, evaluations.
    Optimize(optimize::OptimizeArgs),
    /// Every search space × optimiser, several seeds, the same flights for all (docs/design.md §12).
    Study(study::StudyArgs),
    /// A tuned controller for firmware: C99 source, a JSON parameter file, or .fis files.
    Export(export::ExportArgs),
    /// Identify the airframe from a flight log (ULog or CSV): mass-given thrust, inertia, motor
    /// lag, drag, delay, with an ensemble from the uncertainty, to tune on (docs/identify.md).
    Identify(identify::IdentifyArgs),
    /// Write a flight log (ULog or CSV) of a simulated vehicle whose truth is known, to try identify on.
    SynthLog(identify::SynthLogArgs),
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Config(a) => config_cmd::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Train(a) => train::run_train(a),
        Command::Tune(a) => tune::run(a),
        Command::Adapters(a) => gpu_cmds::adapters(a),
        Command::Bench(a) => bench::run(a),
        Command::Verify(a) => gpu_cmds::verify_cmd(a),
        Command::TrainControllers(a) => train::run_train_controllers(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Study(a) => study::run(a),
        Command::Export(a) => export::run(a),
        Command::Identify(a) => identify::run(a),
        Command::SynthLog(a) => identify::synth_log(a),
    }
}

/// Mesa's Vulkan window-system layer prints "error: XDG_RUNTIME_DIR is
/// invalid or not set" once per instance on headless machines, although
/// compute needs no display. Give it a private directory before any thread
/// starts (so changing the environment is race-free), only when unset.
/// Returns the directory made for it, removed again when `main` returns.
fn quiet_wsi_warning() -> Option<PathBuf> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return None;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("quadtune-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok()
            && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
            return Some(dir);
        }
    }
    None
}

/// Parses the process arguments, runs, prints any error as one line, and
/// returns the exit status.
pub fn main() -> i32 {
    let runtime_dir = quiet_wsi_warning();
    let code = run_main();
    if let Some(d) = runtime_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    code
}

fn run_main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            let msg = format!("{e:#}").replace('\n', " ");
            if e.is::<crate::error::Interrupted>() || e.is::<crate::error::OutOfTime>() {
                eprintln!("quadtune: {msg}");
            } else {
                eprintln!("quadtune: error: {msg}");
            }
            crate::error::exit_status(&e)
        }
    }
}
