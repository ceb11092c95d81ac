//! Options several commands share: the config file, the GPU adapter, the
//! device — each a clap `Args` group turned into a validated plain value.

use crate::config::Config;
use crate::error::{bad, bad_input};
use anyhow::Result;
use std::path::PathBuf;

/// Options every command that flies shares.
#[derive(Debug, Clone, clap::Args)]
pub struct ConfigOpt {
    /// A TOML file merged over the embedded defaults (see `quadtune config`),
    /// or over a preset and its airframe (the file's keys win).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// A configuration shipped with quadtune instead of a file: `robust`
    /// (config/robust.toml: 64 training and 256 held-out scenarios, the
    /// stress set), `crazyflie-robust` (config/crazyflie_robust.toml: the
    /// Crazyflie cascade on crazyflie21, 64 training and 1,024 held-out
    /// Crazyflies) or `px4-robust` (config/px4_robust.toml: PX4's cascade
    /// on the x500, 64 training and 1,024 held-out vehicles).
    #[arg(long, value_enum, value_name = "NAME")]
    pub preset: Option<Preset>,
    /// The vehicle: a shipped airframe (paper, crazyflie21, x500, iris:
    /// config/airframes/) or a TOML file with an [airframe] table, laid
    /// under --config's file (its keys win) and over a preset
    /// (docs/design.md §19).
    #[arg(long, value_name = "NAME|FILE")]
    pub airframe: Option<String>,
    /// The cascade that flies, over what the config and the airframe say
    /// (crazyflie21 flies the Crazyflie's own, x500 and iris PX4's):
    /// `paper` flies the paper's cascade on any airframe, `crazyflie` the
    /// Crazyflie firmware's, `px4` PX4's.
    #[arg(long, value_name = "NAME")]
    pub cascade: Option<crate::config::Cascade>,
}

/// The configurations shipped in the binary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// config/robust.toml: robust tuning on a scenario ensemble (docs/design.md §11).
    Robust,
    /// config/crazyflie_robust.toml: the Crazyflie cascade tuned on drawn
    /// Crazyflies (docs/design.md §20).
    CrazyflieRobust,
    /// config/px4_robust.toml: PX4's cascade tuned on drawn x500s
    /// (docs/design.md §21).
    Px4Robust,
}

impl Preset {
    pub fn toml(self) -> (&'static str, &'static str) {
        crate::config::preset(self.name()).expect("every Preset is shipped")
    }

    pub fn name(self) -> &'static str {
        match self {
            Preset::Robust => crate::config::PRESETS[0],
            Preset::CrazyflieRobust => crate::config::PRESETS[1],
            Preset::Px4Robust => crate::config::PRESETS[2],
        }
    }
}

impl ConfigOpt {
    /// The embedded defaults, or the user's file merged over them (validated).
    pub fn load(&self) -> Result<Config> {
        let cfg = if let Some(p) = self.preset {
            let cfg = Config::preset(p.name(), self.airframe.as_deref()).map_err(bad_input)?;
            match &self.config {
                // The file over the preset and its airframe: e.g. an
                // identified vehicle's ensemble.toml (docs/identify.md).
                Some(path) => {
                    let text = crate::fsutil::read_text(
                        path,
                        crate::limits::MAX_CONFIG_BYTES,
                        "config file",
                    )
                    .map_err(bad_input)?;
                    cfg.overlaid_toml(&text, &path.display().to_string())
                        .map_err(bad_input)?
                }
                None => cfg,
            }
        } else {
            match &self.airframe {
                // The file's keys over the airframe's: the vehicle under it.
                Some(a) => Config::airframe_under(a, self.config.as_deref()).map_err(bad_input)?,
                None => self.load_file()?,
            }
        };
        match self.cascade {
            Some(c) => with_overrides(cfg, |cfg| cfg.controller.cascade = c),
            None => Ok(cfg),
        }
    }

    fn load_file(&self) -> Result<Config> {
        match (&self.config, self.preset) {
            (Some(p), _) => Config::load(p).map_err(bad_input),
            (None, Some(preset)) => {
                let (name, text) = preset.toml();
                Config::from_toml_str(text, name).map_err(bad_input)
            }
            (None, None) => Ok(Config::default()),
        }
    }

    /// Loads the config, applies a command's option overrides, and validates
    /// the result (an override can make a valid file invalid).
    pub fn load_with(&self, overrides: impl FnOnce(&mut Config)) -> Result<Config> {
        with_overrides(self.load()?, overrides)
    }
}

/// A command's option overrides applied to `cfg`, validated again.
pub fn with_overrides(mut cfg: Config, overrides: impl FnOnce(&mut Config)) -> Result<Config> {
    overrides(&mut cfg);
    cfg.validate().map_err(bad_input)?;
    Ok(cfg)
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
    /// Steps per GPU dispatch (the flights still flying are compacted
    /// between dispatches).
    #[arg(long, default_value_t = 2000)]
    pub chunk_steps: u32,
    /// Invocations per GPU workgroup (default: 8 on a software adapter,
    /// 64 elsewhere); the bits do not depend on it.
    #[arg(long, value_name = "N")]
    pub workgroup: Option<u32>,
    /// Do not compact the flights still flying between GPU dispatches
    /// (stopped ones then idle in their SIMD group): to measure what
    /// compaction gives. The bits do not depend on it.
    #[arg(long)]
    pub no_compact: bool,
    /// The GPU kernel: exact (bit-identical to the CPU; the default),
    /// declared (NoContraction alone, Vulkan passthrough only) or fast
    /// (the driver may fuse and reassociate). `bench` takes a list.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "exact")]
    pub kernel: Vec<crate::backend::gpu::Kernel>,
    /// The shader path: auto (SPIR-V with NoContraction wherever Vulkan has
    /// the passthrough, WGSL elsewhere) or wgsl.
    #[arg(long, value_enum, default_value = "auto")]
    pub shader: crate::backend::gpu::ShaderChoice,
}

impl GpuOpt {
    pub fn options(&self) -> Result<crate::backend::gpu::GpuOptions> {
        if self.kernel.len() != 1 {
            return Err(bad(
                "--kernel takes one variant here (only bench compares several)",
            ));
        }
        self.options_for(self.kernel[0])
    }

    /// [`GpuOpt::options`] with kernel variant `kernel`.
    pub fn options_for(
        &self,
        kernel: crate::backend::gpu::Kernel,
    ) -> Result<crate::backend::gpu::GpuOptions> {
        if self.chunk_steps == 0 {
            return Err(bad("--chunk-steps must be at least 1"));
        }
        Ok(crate::backend::gpu::GpuOptions {
            kernel,
            shader: self.shader,
            adapter_index: None,
            adapter: self.adapter.clone(),
            api: self.backend,
            fallback: self.fallback_adapter,
            chunk_steps: self.chunk_steps,
            max_pairs_per_dispatch: None,
            max_workgroups_per_dimension: None,
            workgroup: self.workgroup,
            compact: !self.no_compact,
        })
    }
}

/// Where flights run (`tune`).
#[derive(Debug, Clone, clap::Args)]
pub struct DeviceOpt {
    /// cpu, gpu, or auto (the GPU when an adapter exists, else the CPU).
    #[arg(long, value_enum, default_value = "auto")]
    pub device: crate::backend::device::Device,
    /// CPU threads (0 = every core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub gpu: GpuOpt,
}

impl DeviceOpt {
    pub fn backend(&self) -> Result<Box<dyn crate::backend::Backend + Send>> {
        crate::backend::device::select(self.device, self.threads, &self.gpu.options()?)
    }
}

/// `on` or `off`, for switches that override a config flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    On,
    Off,
}

/// A wall-clock budget on the command line: `90` or `90s`, `15m`, `2h`,
/// `1h30m`, `1.5h` (each part a number with s, m or h; a bare number is
/// seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaxTime(pub std::time::Duration);

impl std::str::FromStr for MaxTime {
    type Err = String;
    fn from_str(text: &str) -> std::result::Result<MaxTime, String> {
        let err = || format!("'{text}' is not a duration (e.g. 90s, 15m, 1h30m)");
        let t = text.trim();
        if t.is_empty() {
            return Err(err());
        }
        let (mut total, mut number) = (0.0f64, String::new());
        for c in t.chars() {
            match c {
                '0'..='9' | '.' => number.push(c),
                's' | 'm' | 'h' => {
                    let v: f64 = number.parse().map_err(|_| err())?;
                    total += v * match c {
                        's' => 1.0,
                        'm' => 60.0,
                        _ => 3600.0,
                    };
                    number.clear();
                }
                _ => return Err(err()),
            }
        }
        if !number.is_empty() {
            total += number.parse::<f64>().map_err(|_| err())?;
        }
        if !(total > 0.0 && total.is_finite() && total < 1e9) {
            return Err(format!("--max-time must be positive, got '{text}'"));
        }
        Ok(MaxTime(std::time::Duration::from_secs_f64(total)))
    }
}

#[cfg(test)]
mod tests {
    use super::MaxTime;
    use std::time::Duration;

    #[test]
    fn durations_read_as_people_write_them() {
        let s = |t: &str| t.parse::<MaxTime>().map(|m| m.0);
        assert_eq!(s("90"), Ok(Duration::from_secs(90)));
        assert_eq!(s("30s"), Ok(Duration::from_secs(30)));
        assert_eq!(s("15m"), Ok(Duration::from_secs(900)));
        assert_eq!(s("1h30m"), Ok(Duration::from_secs(5400)));
        assert_eq!(s("1.5h"), Ok(Duration::from_secs(5400)));
        assert_eq!(s("0.5s"), Ok(Duration::from_millis(500)));
        for bad in ["", "s", "10x", "-5s", "0", "1..2s"] {
            assert!(s(bad).is_err(), "{bad}");
        }
    }
}
