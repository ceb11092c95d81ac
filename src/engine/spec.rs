//! What a [`super::Problem`] is built from, as a plain value: the effective
//! configuration (the text `tune` writes as config.toml), the search space,
//! which scenario set to fly, where to fly it, and the trained ANFIS once
//! they exist. Serialised, it is what a pickled Python `Problem` carries:
//! a worker that rebuilds it flies the same controller bits even where its
//! libm would train slightly different ANFIS.

use crate::anfis::Fis;
use crate::backend::device::Device;
use crate::backend::gpu::GpuOptions;
use crate::config::{Aggregate, Config, SpaceKind};
use crate::error::bad;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where a configuration comes from (merged over the embedded defaults,
/// exactly like `--config`).
#[derive(Debug, Clone)]
pub enum ConfigSource {
    /// The embedded defaults.
    Default,
    /// A TOML file.
    File(PathBuf),
    /// TOML text.
    Toml(String),
    /// The same tables as JSON text (a Python dict through `json.dumps`).
    Json(String),
    /// A preset shipped in the binary (`--preset`).
    Preset(String),
    /// A preset with a file, TOML text or JSON laid over it (`--preset`
    /// with `--config`: the second's keys win, e.g. an identified
    /// vehicle's ensemble.toml).
    PresetUnder(String, Box<ConfigSource>),
}

/// The counts and aggregate a caller may override, as `tune --ensemble N
/// --holdout M` and `[cost] aggregate` do.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub ensemble: Option<usize>,
    pub holdout: Option<usize>,
    pub aggregate: Option<String>,
    /// `--airframe NAME|FILE`: a vehicle under the config (its keys win).
    pub airframe: Option<String>,
    /// `--cascade NAME`: the cascade that flies, over the config's and the
    /// airframe's.
    pub cascade: Option<crate::config::Cascade>,
}

/// The validated configuration of `source` with `overrides` applied. Its
/// errors are the CLI's one-line config messages.
pub fn load_config(source: &ConfigSource, overrides: &Overrides) -> Result<Config> {
    // With an airframe, the source's keys are laid over the airframe's
    // (the vehicle under the file, as the CLI's --airframe with --config).
    let under = |a: &str| Config::default().with_airframe(a);
    let mut cfg = match (source, overrides.airframe.as_deref()) {
        (ConfigSource::Default, Some(a)) => Config::airframe_under(a, None)?,
        (ConfigSource::File(p), Some(a)) => Config::airframe_under(a, Some(p))?,
        (ConfigSource::Toml(text), Some(a)) => under(a)?.overlaid_toml(text, "(TOML text)")?,
        (ConfigSource::Json(text), Some(a)) => under(a)?.overlaid_json(text, "(dict)")?,
        (ConfigSource::Default, None) => Config::default(),
        (ConfigSource::File(p), None) => Config::load(p)?,
        (ConfigSource::Toml(text), None) => Config::from_toml_str(text, "(TOML text)")?,
        (ConfigSource::Json(text), None) => Config::from_json_str(text, "(dict)")?,
        (ConfigSource::Preset(name), _) => Config::preset(name, overrides.airframe.as_deref())
            .map_err(|e| bad(format!("{e:#}")))?,
        (ConfigSource::PresetUnder(name, over), _) => {
            let preset = Config::preset(name, overrides.airframe.as_deref())
                .map_err(|e| bad(format!("{e:#}")))?;
            match over.as_ref() {
                ConfigSource::File(p) => {
                    let text = crate::fsutil::read_text(
                        p,
                        crate::limits::MAX_CONFIG_BYTES,
                        "config file",
                    )?;
                    preset.overlaid_toml(&text, &p.display().to_string())?
                }
                ConfigSource::Toml(text) => preset.overlaid_toml(text, "(TOML text)")?,
                ConfigSource::Json(text) => preset.overlaid_json(text, "(dict)")?,
                _ => preset,
            }
        }
    };
    if let Some(c) = overrides.cascade {
        cfg.controller.cascade = c;
    }
    if let Some(n) = overrides.ensemble {
        cfg.ensemble.training = n;
    }
    if let Some(m) = overrides.holdout {
        cfg.ensemble.holdout = m;
    }
    if let Some(a) = &overrides.aggregate {
        cfg.cost.aggregate = a
            .parse::<Aggregate>()
            .map_err(|e| anyhow::anyhow!("cost.aggregate: {e}"))?;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Which scenarios a problem flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioSet {
    /// What the swarm tunes on: the ensemble's training scenarios, or the
    /// config's `[tune] scenarios` when there is no ensemble.
    Training,
    /// The ensemble's held-out scenarios (validation).
    Holdout,
    /// The fixed stress set.
    Stress,
}

impl std::str::FromStr for ScenarioSet {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<ScenarioSet> {
        match s {
            "training" => Ok(ScenarioSet::Training),
            "holdout" => Ok(ScenarioSet::Holdout),
            "stress" => Ok(ScenarioSet::Stress),
            _ => Err(bad(format!(
                "unknown scenario set '{s}' (expected: training, holdout, stress)"
            ))),
        }
    }
}

/// Where the flights fly: `--device`, `--threads`, `--adapter`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DeviceSpec {
    /// "cpu", "gpu" or "auto".
    pub device: String,
    /// CPU threads (0 = every core).
    pub threads: usize,
    /// Part of the adapter's name.
    pub adapter: Option<String>,
    /// Exactly this adapter: its place in `quadtune adapters`' list (what a
    /// Ray worker maps its GPU's PCI bus id to); overrides `adapter`.
    #[serde(default)]
    pub adapter_index: Option<usize>,
}

impl Default for DeviceSpec {
    fn default() -> Self {
        DeviceSpec {
            device: "auto".into(),
            threads: 0,
            adapter: None,
            adapter_index: None,
        }
    }
}

impl DeviceSpec {
    /// `device` ("cpu", "gpu", "auto"; checked when opened), `threads`
    /// (None = every core), an adapter name part, an adapter index.
    pub fn of(
        device: &str,
        threads: Option<usize>,
        adapter: Option<String>,
        adapter_index: Option<usize>,
    ) -> DeviceSpec {
        DeviceSpec {
            device: device.to_string(),
            threads: threads.unwrap_or(0),
            adapter,
            adapter_index,
        }
    }

    /// The device it names and the GPU options it picks.
    fn parts(&self) -> Result<(Device, GpuOptions)> {
        let device = match self.device.as_str() {
            "cpu" => Device::Cpu,
            "gpu" => Device::Gpu,
            "auto" => Device::Auto,
            d => {
                return Err(bad(format!(
                    "unknown device '{d}' (expected: cpu, gpu, auto)"
                )))
            }
        };
        let gpu = GpuOptions {
            adapter: self.adapter.clone(),
            adapter_index: self.adapter_index,
            ..GpuOptions::default()
        };
        Ok((device, gpu))
    }

    /// The backend it names, opened (its device and pipelines built once).
    pub fn open(&self) -> Result<Box<dyn crate::backend::Backend + Send>> {
        let (device, gpu) = self.parts()?;
        crate::backend::device::select(device, self.threads, &gpu)
    }

    /// The replayer it names (`identify`'s windows), opened.
    pub fn replayer(&self) -> Result<Box<dyn crate::backend::replay::Replayer>> {
        let (device, gpu) = self.parts()?;
        crate::backend::device::select_replayer(device, &gpu)
    }
}

/// Everything a [`super::Problem`] is built from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProblemSpec {
    /// "quadtune-problem": refuses a foreign blob.
    pub format: String,
    /// The producing quadtune's version.
    pub version: String,
    /// The effective configuration, as TOML (what `tune` writes as config.toml).
    pub config: String,
    pub space: SpaceKind,
    pub scenarios: ScenarioSet,
    pub device: DeviceSpec,
    /// The four ANFIS (xy, z, att, yaw); `None`: train them from the config.
    pub fis: Option<Vec<Fis>>,
}

pub const FORMAT: &str = "quadtune-problem";

impl ProblemSpec {
    pub fn new(
        cfg: &Config,
        space: SpaceKind,
        scenarios: ScenarioSet,
        device: DeviceSpec,
    ) -> ProblemSpec {
        ProblemSpec {
            format: FORMAT.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            config: cfg.to_toml(),
            space,
            scenarios,
            device,
            fis: None,
        }
    }

    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(self)?)
    }

    /// A spec written by [`ProblemSpec::to_json`] of this quadtune version.
    pub fn from_json(text: &str) -> Result<ProblemSpec> {
        let spec: ProblemSpec = serde_json::from_str(text)
            .map_err(|e| bad(format!("not a pickled quadtune Problem: {e}")))?;
        if spec.format != FORMAT {
            return Err(bad(format!(
                "not a pickled quadtune Problem (format '{}')",
                spec.format
            )));
        }
        if spec.version != env!("CARGO_PKG_VERSION") {
            return Err(bad(format!(
                "a Problem pickled by quadtune {} cannot be rebuilt by quadtune {}",
                spec.version,
                env!("CARGO_PKG_VERSION")
            )));
        }
        Ok(spec)
    }

    /// The configuration it carries, validated.
    pub fn config(&self) -> Result<Config> {
        Config::from_toml_str(&self.config, "(pickled Problem)")
    }
}
