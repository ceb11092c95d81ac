//! The `quadtune` command line: clap-derive options → a validated plain
//! config → a `run` returning `anyhow::Result`. Errors print as one line;
//! bad input exits with status 2, any other failure with 1.

mod bench;
mod config_cmd;
mod gpu_cmds;
pub mod simulate;
pub mod train;
pub mod tune;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

use crate::config::Config;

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
    /// The whole paper: PID → training data → four ANFIS → PSO → Table 6, payload test, figures.
    Tune(tune::TuneArgs),
    /// Particle-steps per second: CPU (1 thread, all threads) and GPU side by side.
    Bench(bench::BenchArgs),
    /// List the GPU adapters wgpu finds, with the limits that matter.
    Adapters(gpu_cmds::AdaptersArgs),
    /// Fly the same random swarm on the CPU and the GPU and compare bit for bit.
    Verify(gpu_cmds::VerifyArgs),
    /// Train the paper's four controller ANFIS (xy, z, att, yaw) on the PID flight.
    TrainControllers(train::TrainControllersArgs),
}

/// Options every command that flies shares.
#[derive(Debug, Clone, clap::Args)]
pub struct ConfigOpt {
    /// A TOML file merged over the embedded defaults (see `quadtune config`).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl ConfigOpt {
    /// The embedded defaults, or the user's file merged over them (validated).
    pub fn load(&self) -> Result<Config> {
        match &self.config {
            Some(p) => Config::load(p).map_err(bad_input),
            None => Ok(Config::default()),
        }
    }

    /// Loads the config, applies a command's option overrides, and validates
    /// the result (an override can make a valid file invalid).
    pub fn load_with(&self, overrides: impl FnOnce(&mut Config)) -> Result<Config> {
        let mut cfg = self.load()?;
        overrides(&mut cfg);
        cfg.validate().map_err(bad_input)?;
        Ok(cfg)
    }
}

/// How the GPU adapter is picked and driven: shared by `tune`, `verify` and `bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct GpuOpt {
    /// Pick the adapter whose name contains this (see `quadtune adapters`).
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Restrict the GPU API.
    #[arg(long, value_enum)]
    pub backend: Option<crate::backend::gpu::GpuApi>,
    /// Use the software (fallback) adapter: llvmpipe / lavapipe.
    #[arg(long)]
    pub fallback_adapter: bool,
    /// Steps per GPU dispatch.
    #[arg(long, default_value_t = 2000)]
    pub chunk_steps: u32,
}

impl GpuOpt {
    pub fn options(&self) -> Result<crate::backend::gpu::GpuOptions> {
        if self.chunk_steps == 0 {
            return Err(bad("--chunk-steps must be at least 1"));
        }
        Ok(crate::backend::gpu::GpuOptions {
            adapter: self.adapter.clone(),
            api: self.backend,
            fallback: self.fallback_adapter,
            chunk_steps: self.chunk_steps,
            max_pairs_per_dispatch: None,
            max_workgroups_per_dimension: None,
        })
    }
}

/// Where flights run (`tune`).
#[derive(Debug, Clone, clap::Args)]
pub struct DeviceOpt {
    /// cpu, gpu, or auto (the GPU when an adapter exists, else the CPU).
    #[arg(long, value_enum, default_value = "auto")]
    pub device: crate::backend::Device,
    /// CPU threads (0 = every core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub gpu: GpuOpt,
}

impl DeviceOpt {
    pub fn backend(&self) -> Result<Box<dyn crate::backend::Backend>> {
        crate::backend::select(self.device, self.threads, &self.gpu.options()?)
    }
}

/// Writes to stdout, ignoring a closed pipe (`quadtune … | head`): output is
/// informational, and the run must still finish writing its files.
pub fn out(s: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let _ = o.write_all(s.as_bytes()).and_then(|_| o.flush());
}

pub use crate::error::{bad, bad_input, BadInput};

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
            eprintln!("quadtune: error: {msg}");
            if e.is::<BadInput>() {
                2
            } else {
                1
            }
        }
    }
}
