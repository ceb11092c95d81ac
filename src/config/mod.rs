//! The one configuration: every number of the scenario, plant, controllers,
//! ANFIS training and swarm. The defaults are `config/default.toml`, embedded
//! in the binary; a user's file is merged over them key by key (so a file may
//! hold only what it changes), then every value is validated. Errors are one
//! line and name the field. Every field's doc gives its meaning, unit,
//! default and source; SI units throughout (m, s, rad, kg, N).

//!
//! One file per group of sections, each with its own `validate`: plant
//! (`[plant]`, `[truth]`), airframe (`[airframe]`, `--airframe`), disturbance (`[wind]`, `[noise]`), flight
//! (`[sim]`, `[payload]`, `[envelope]`, `[reference]`), controller (`[pid]`,
//! `[anfis]`, `[scaling]`), cost, tune, ensemble, space (`[space]`,
//! `[study]`); merge puts a user's file over the defaults; reference writes
//! docs/config.md from the defaults' comments. [`Config::validate`] runs
//! them in the order of the file and checks what spans sections.

pub mod airframe;
pub mod allocation;
pub mod controller;
pub mod cost;
pub mod crazyflie;
pub mod disturbance;
pub mod ensemble;
pub mod flight;
pub mod identify;
mod merge;
pub mod optimizers;
pub mod plant;
pub mod px4;
pub mod reference;
pub mod space;
pub mod tune;
pub mod vehicle;

pub use airframe::AirframeConfig;
use anyhow::{anyhow, bail, Result};
pub use controller::{
    AnfisConfig, Cascade, ControllerConfig, FamilyGains, PidConfig, PidGains, ScalingConfig,
    TrainTarget,
};
pub use cost::{Aggregate, ChannelWeights, CostConfig, Penalties};
pub use crazyflie::CrazyflieConfig;
pub use disturbance::{ImpulseConfig, NoiseConfig, NoiseSigma, WindAxis, WindConfig, WindSine};
pub use ensemble::EnsembleConfig;
pub use flight::{AxisReference, EnvelopeConfig, Level, PayloadConfig, ReferenceConfig, SimConfig};
use merge::{conform, merge, one_line, toml_error};
pub use optimizers::{OptimizerKind, OPTIMIZERS};
pub use plant::{PlantConfig, TruthConfig};
pub use px4::Px4Config;
use serde::{Deserialize, Serialize};
pub use space::{SpaceConfig, SpaceKind, StudyConfig};
use std::path::Path;
pub use tune::{ScenarioConfig, TuneConfig};
pub use vehicle::{MotorModel, Vehicle};

/// The embedded default configuration (TOML), printed by `quadtune config`.
pub const DEFAULT_TOML: &str = include_str!("../../config/default.toml");

/// [`DEFAULT_TOML`] parsed once: every load conforms to it and merges over
/// it, and a scenario's validation (one per drawn scenario) reads its plant.
fn defaults() -> &'static toml::Value {
    static DEFAULTS: std::sync::OnceLock<toml::Value> = std::sync::OnceLock::new();
    DEFAULTS.get_or_init(|| toml::from_str(DEFAULT_TOML).expect("embedded default parses"))
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The nominal quadrotor (paper Table 3): what the controller believes.
    pub plant: PlantConfig,
    /// The simulated quadrotor where it differs from the nominal one
    /// (docs/design.md §10); unknown to the controller. Default: the nominal plant.
    pub truth: TruthConfig,
    /// Wind acting through `plant.drag_coeff_translational` (default calm).
    pub wind: WindConfig,
    /// Sensor noise the controller sees (default none).
    pub noise: NoiseConfig,
    /// A rate disturbance: a torque held for a moment (default none).
    #[serde(default, skip_serializing_if = "ImpulseConfig::is_default")]
    pub impulse: ImpulseConfig,
    /// Integration step and horizon.
    pub sim: SimConfig,
    /// The unknown payload of the paper's Fig. 12 (none by default).
    pub payload: PayloadConfig,
    /// Where a flight counts as diverged.
    pub envelope: EnvelopeConfig,
    /// The reference trajectory per axis and its prefilter.
    pub reference: ReferenceConfig,
    /// Which cascade flies (docs/design.md §3).
    pub controller: ControllerConfig,
    /// The PID cascade (paper Table 4).
    pub pid: PidConfig,
    /// The tuning cost: ITAE weights and scenario aggregation.
    pub cost: CostConfig,
    /// Training of the four controller ANFIS (paper Table 2).
    pub anfis: AnfisConfig,
    /// Scaling gains `simulate` flies the ANFIS controllers with.
    pub scaling: ScalingConfig,
    /// The particle swarm (paper §3.6; SPSO-2011 constants).
    pub pso: crate::swarm::pso::PsoSettings,
    /// CMA-ES, when `tune.optimizer = "cmaes"` (Hansen's defaults).
    pub cmaes: crate::swarm::cmaes::CmaesSettings,
    /// The tuning box and scenarios.
    pub tune: TuneConfig,
    /// Scenario ensembles: training, held-out, stress (docs/design.md §11; off by default).
    pub ensemble: EnsembleConfig,
    /// Bounds of the `pid` and `anfis` search spaces (docs/design.md §12).
    pub space: SpaceConfig,
    /// `quadtune study`: spaces × optimisers × seeds at equal budget.
    pub study: StudyConfig,
    /// The vehicle as a file (docs/design.md §19; `--airframe`): when
    /// present it is the vehicle, and `[plant]` keeps only g and the
    /// translational drag. Absent: the paper's `[plant]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub airframe: Option<AirframeConfig>,
    /// The Crazyflie cascade's parameters by firmware name, where they
    /// differ from the firmware's defaults (docs/design.md §20; read when
    /// `[controller] cascade = "crazyflie"`).
    #[serde(default, skip_serializing_if = "CrazyflieConfig::is_empty")]
    pub crazyflie: CrazyflieConfig,
    /// PX4's multicopter cascade's parameters by PX4 name, where they
    /// differ from PX4's defaults (docs/design.md §21; read when
    /// `[controller] cascade = "px4"`; an airframe file sets its own, as
    /// PX4's airframe scripts do).
    #[serde(default, skip_serializing_if = "Px4Config::is_empty")]
    pub px4: Px4Config,
}

/// The configurations shipped in the binary, by name: (origin for
/// messages, TOML text). `robust`: config/robust.toml.
pub fn preset(name: &str) -> Option<(&'static str, &'static str)> {
    match name {
        "robust" => Some(("preset robust", include_str!("../../config/robust.toml"))),
        "crazyflie-robust" => Some((
            "preset crazyflie-robust",
            include_str!("../../config/crazyflie_robust.toml"),
        )),
        "px4-robust" => Some((
            "preset px4-robust",
            include_str!("../../config/px4_robust.toml"),
        )),
        _ => None,
    }
}

/// The shipped presets' names.
pub const PRESETS: [&str; 3] = ["robust", "crazyflie-robust", "px4-robust"];

/// The airframe a preset flies unless `--airframe` names another.
pub fn preset_airframe(name: &str) -> Option<&'static str> {
    match name {
        "crazyflie-robust" => Some("crazyflie21"),
        "px4-robust" => Some("x500"),
        _ => None,
    }
}

impl Config {
    /// A shipped preset with its airframe, or `airframe` in its place.
    pub fn preset(name: &str, airframe: Option<&str>) -> Result<Config> {
        let (origin, text) = preset(name)
            .ok_or_else(|| anyhow!("unknown preset '{name}' (expected: {})", PRESETS.join(", ")))?;
        let cfg = Config::from_toml_str(text, origin)?;
        match airframe.or(preset_airframe(name)) {
            Some(a) => cfg.with_airframe(a),
            None => Ok(cfg),
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Config::from_toml_str(DEFAULT_TOML, "embedded default")
            .expect("embedded default config is valid")
    }
}

impl Config {
    /// Reads a user's file, merged over the embedded defaults, and validates it.
    pub fn load(path: &Path) -> Result<Config> {
        let text = crate::fsutil::read_text(path, crate::limits::MAX_CONFIG_BYTES, "config file")?;
        Config::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses TOML text merged over the defaults; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config> {
        let user: toml::Value = toml::from_str(text).map_err(|e| toml_error(origin, text, &e))?;
        Config::from_value(user, origin)
    }

    /// The same tables written as JSON (a Python dict through `json.dumps`),
    /// merged over the embedded defaults exactly like a TOML file.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Config> {
        let user: toml::Value = serde_json::from_str(text)
            .map_err(|e| anyhow!("config {origin}: {}", one_line(&e.to_string())))?;
        if !user.is_table() {
            bail!("config {origin}: expected a table of sections");
        }
        Config::from_value(user, origin)
    }

    fn from_value(user: toml::Value, origin: &str) -> Result<Config> {
        let cfg = Config::layered(defaults().clone(), user, origin)?;
        cfg.validate()
            .map_err(|e| anyhow!("config {origin}: {e}"))?;
        Ok(cfg)
    }

    /// TOML text merged over this config rather than over the embedded
    /// defaults: a file's keys over an airframe's, so `--config` with
    /// `--airframe` changes what the file names and flies the vehicle
    /// otherwise (its flight, loop rates and firmware parameters).
    pub fn overlaid_toml(&self, text: &str, origin: &str) -> Result<Config> {
        let user: toml::Value = toml::from_str(text).map_err(|e| toml_error(origin, text, &e))?;
        self.overlaid(user, origin)
    }

    /// The defaults, then airframe `a`, then the file at `path` when given
    /// (its keys win): what `--airframe A --config F` flies.
    pub fn airframe_under(a: &str, path: Option<&Path>) -> Result<Config> {
        let base = Config::default().with_airframe(a)?;
        match path {
            Some(p) => {
                let text =
                    crate::fsutil::read_text(p, crate::limits::MAX_CONFIG_BYTES, "config file")?;
                base.overlaid_toml(&text, &p.display().to_string())
            }
            None => Ok(base),
        }
    }

    /// [`Config::overlaid_toml`] for JSON text (a Python dict).
    pub fn overlaid_json(&self, text: &str, origin: &str) -> Result<Config> {
        let user: toml::Value = serde_json::from_str(text)
            .map_err(|e| anyhow!("config {origin}: {}", one_line(&e.to_string())))?;
        if !user.is_table() {
            bail!("config {origin}: expected a table of sections");
        }
        self.overlaid(user, origin)
    }

    fn overlaid(&self, user: toml::Value, origin: &str) -> Result<Config> {
        let base = toml::Value::try_from(self).expect("config serialises");
        let cfg = Config::layered(base, user, origin)?;
        cfg.validate()
            .map_err(|e| anyhow!("config {origin}: {e}"))?;
        Ok(cfg)
    }

    /// `user` conformed to the defaults' shape and merged over `base`; its
    /// `[airframe]`, whose shape depends on its motor, is parsed on its own
    /// and replaces base's whole.
    fn layered(mut base: toml::Value, mut user: toml::Value, origin: &str) -> Result<Config> {
        let airframe = match user.as_table_mut().and_then(|t| t.remove("airframe")) {
            Some(a) => Some(airframe::parse(a).map_err(|e| anyhow!("config {origin}: {e}"))?),
            None => None,
        };
        let user = conform(defaults(), user, "").map_err(|e| anyhow!("config {origin}: {e}"))?;
        let kept = base.as_table_mut().and_then(|t| t.remove("airframe"));
        merge(&mut base, user);
        let mut cfg: Config = base
            .try_into()
            .map_err(|e: toml::de::Error| anyhow!("config {origin}: {}", one_line(e.message())))?;
        cfg.airframe = match (airframe, kept) {
            (Some(a), _) => Some(a),
            (None, Some(k)) => Some(airframe::parse(k)?),
            (None, None) => None,
        };
        Ok(cfg)
    }

    /// This config with an airframe laid over it (`--airframe NAME|FILE`):
    /// the file's `[airframe]` replaces any the config has, and its
    /// `[noise]`, `[reference]`, `[controller]`, `[pid]` are merged over the
    /// config's, key by key.
    pub fn with_airframe(&self, name_or_path: &str) -> Result<Config> {
        let (origin, text) = airframe::overlay_text(name_or_path)?;
        let over: toml::Value =
            toml::from_str(&text).map_err(|e| toml_error(&origin, &text, &e))?;
        airframe::check_overlay(&over, &origin)?;
        let base = toml::Value::try_from(self).expect("config serialises");
        let cfg = Config::layered(base, over, &origin)?;
        cfg.validate()
            .map_err(|e| anyhow!("config {origin}: {e}"))?;
        Ok(cfg)
    }

    /// Whether this config's cascade can fly its vehicle (the Crazyflie's
    /// commands a 16-bit linear thrust ratio, PX4's normalised outputs)
    /// and its reference level (below position only PX4's). Checked where flights are
    /// built (a config file may name the cascade and `--airframe` the
    /// vehicle).
    pub fn check_cascade(&self) -> Result<()> {
        if self.controller.cascade == Cascade::Crazyflie {
            let motor = self.airframe.as_ref().map(|a| a.motor.command);
            if motor != Some(airframe::MotorCommand::ThrustLinear) {
                bail!("the crazyflie cascade commands the Crazyflie's 16-bit motor ratio: it needs an airframe whose [airframe.motor] command is \"thrust_linear\" (--airframe crazyflie21)");
            }
        }
        if !self.reference.level.is_position() && self.controller.cascade != Cascade::Px4 {
            bail!(
                "reference.level = \"{}\" feeds a setpoint into PX4's cascade below its position loop; the {} cascade flies position setpoints: set [controller] cascade = \"px4\" (--airframe x500) or reference.level = \"position\"",
                self.reference.level,
                self.controller.cascade
            );
        }
        if self.controller.cascade == Cascade::Px4 {
            let motor = self.airframe.as_ref().map(|a| a.motor.command);
            if motor != Some(airframe::MotorCommand::Normalised) {
                bail!("the px4 cascade commands PX4's normalised motor outputs: it needs an airframe whose [airframe.motor] command is \"normalised\" (--airframe x500 or iris)");
            }
        }
        Ok(())
    }

    /// The paper's plant the legacy kernel path flies, when it flies this
    /// config: no airframe (or one that is exactly the paper's form) and
    /// every loop at the integrator's rate. `None`: the airframe path.
    pub fn paper_plant(&self) -> Option<PlantConfig> {
        if !self.controller.single_rate(self.sim.dt) {
            return None;
        }
        match &self.airframe {
            None => Some(self.plant.clone()),
            Some(a) => a.paper_form(&self.plant),
        }
    }

    /// The vehicle a flight flies, `[truth]` applied: the airframe's, or
    /// the paper's `[plant]` as an airframe.
    pub fn vehicle(&self) -> Vehicle {
        match &self.airframe {
            Some(a) => Vehicle::of(a, &self.truth),
            None => Vehicle::from_plant(&self.plant, &self.truth),
        }
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("config serialises")
    }

    /// Checks every value, section by section in the file's order, then
    /// what spans sections; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let dt = self.sim.dt;
        self.sim.validate()?;
        self.envelope.validate()?;
        self.plant.validate(dt)?;
        self.truth.validate()?;
        if let Some(a) = &self.airframe {
            a.validate()?;
            static PAPER: std::sync::OnceLock<PlantConfig> = std::sync::OnceLock::new();
            let paper = PAPER.get_or_init(|| {
                defaults()["plant"]
                    .clone()
                    .try_into()
                    .expect("embedded [plant] is valid")
            });
            for ((name, v), (_, d)) in self
                .plant
                .vehicle_fields()
                .into_iter()
                .zip(paper.vehicle_fields())
            {
                if v != d {
                    bail!("plant.{name} describes the paper's vehicle, but [airframe] ({}) is the vehicle: set it there", a.name);
                }
            }
            if self.ensemble.motor_tau != [0.0, 0.0] {
                bail!("ensemble.motor_tau draws the paper plant's τ_m; with [airframe] ({}) draw ensemble.motor_tau_scale", a.name);
            }
        }
        self.controller.validate(dt)?;
        self.crazyflie.validate()?;
        self.px4.validate()?;
        if self.controller.cascade == Cascade::Paper {
            if let Some(s) = self
                .tune
                .spaces
                .iter()
                .find(|s| s.cascade() != Cascade::Paper)
            {
                bail!(
                    "tune.spaces: the {s} space tunes the {0} cascade, not the paper's: set [controller] cascade = \"{0}\" to tune it",
                    s.cascade()
                );
            }
        }
        self.wind.validate()?;
        self.noise.validate()?;
        self.impulse.validate()?;
        if self.controller.cascade == Cascade::Paper && !self.cost.penalties.is_off() {
            bail!("cost.penalties are read by the firmware cascades (their mixers saturate); the paper cascade's cost is eq. 23's ITAE: set them to 0 or fly a firmware cascade ([controller] cascade = \"crazyflie\" or \"px4\")");
        }
        self.payload.validate()?;
        self.reference.validate(self.envelope.max_tilt())?;
        self.pid.validate(dt)?;
        self.cost.validate()?;
        self.anfis.validate()?;
        self.scaling.validate()?;
        self.pso.validate()?;
        self.cmaes.validate()?;
        if self.cmaes.x0.len() > 1 && self.cmaes.x0.len() != crate::channels::SCALING_GAINS {
            bail!(
                "cmaes.x0 has {} values; give one, or one per gain ({})",
                self.cmaes.x0.len(),
                crate::channels::SCALING_GAINS
            );
        }
        toml_seed("pso.seed (--seed)", self.pso.seed)?;
        toml_seed("cmaes.seed", self.cmaes.seed)?;
        if self.pso.iterations > crate::limits::MAX_EPOCHS {
            bail!(
                "pso.iterations (--iterations) is {}; at most {} are allowed",
                self.pso.iterations,
                crate::limits::MAX_EPOCHS
            );
        }
        self.ensemble.validate(self.envelope.max_tilt())?;
        crate::limits::admit_swarm(
            "pso.particles (--particles)",
            self.pso.particles,
            self.tuning_scenario_count(),
            crate::channels::SCALING_GAINS,
        )?;
        self.tune.validate()?;
        if self.ensemble.mining.is_on() && !self.tune.optimizer.entry().keeps_personal_bests {
            bail!(
                "ensemble.mining needs an optimizer with personal bests to re-score, not tune.optimizer = \"{}\"",
                self.tune.optimizer
            );
        }
        self.space.validate()?;
        self.study.validate()
    }

    /// Scenarios every particle flies: the ensemble's training set when
    /// there is one, else `[tune] scenarios`.
    pub fn tuning_scenario_count(&self) -> usize {
        if self.ensemble.training > 0 {
            self.ensemble.training
        } else {
            self.tune.scenarios.len()
        }
    }

    /// Points the tuning optimiser evaluates per iteration (PSO particles,
    /// CMA-ES λ) and its iterations.
    pub fn optimizer_shape(&self) -> (usize, usize) {
        self.optimizer_shape_for(crate::channels::SCALING_GAINS)
    }

    /// [`Config::optimizer_shape`] in a `dim`-dimensional space (CMA-ES's
    /// default λ grows with the dimension).
    pub fn optimizer_shape_for(&self, dim: usize) -> (usize, usize) {
        (self.tune.optimizer.entry().shape)(self, dim)
    }

    /// Number of RK4 steps in one flight.
    pub fn steps(&self) -> u32 {
        (self.sim.horizon / self.sim.dt).round() as u32
    }
}

/// TOML integers are signed 64-bit: a larger seed could not be written into
/// a checkpoint's fingerprint or `quadtune config`.
fn toml_seed(name: &str, seed: u64) -> Result<()> {
    if seed > i64::MAX as u64 {
        bail!(
            "{name} is {seed}; at most {} (2^63 − 1) is allowed",
            i64::MAX
        );
    }
    Ok(())
}

pub(crate) fn finite(name: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        bail!("{name} must be a finite number, got {v}");
    }
    Ok(())
}

pub(crate) fn positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        bail!("{name} must be a finite positive number, got {v}");
    }
    Ok(())
}

pub(crate) fn non_negative(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        bail!("{name} must be a finite number ≥ 0, got {v}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let cfg = Config::default();
        let again = Config::from_toml_str(&cfg.to_toml(), "printed").unwrap();
        assert_eq!(cfg, again);
        assert_eq!(cfg.steps(), 30_000);
    }

    #[test]
    fn shape_errors_name_the_field() {
        let e = |t: &str| format!("{:#}", Config::from_toml_str(t, "t").unwrap_err());
        assert!(
            e("[plant]\nmass = \"heavy\"").contains("plant.mass must be a number, got a string")
        );
        assert!(e("[reference]\ninitial = [0, 0]")
            .contains("reference.initial must have 4 elements, got 2"));
        assert!(e("[reference.x]\nwobble = 1").contains("unknown field `reference.x.wobble`"));
        assert_eq!(
            Config::from_toml_str("[plant]\nmass = 1", "t")
                .unwrap()
                .plant
                .mass,
            1.0
        );
    }

    #[test]
    fn partial_file_overrides_only_its_keys() {
        let cfg = Config::from_toml_str("[plant]\nmass = 0.7\n", "t").unwrap();
        assert_eq!(cfg.plant.mass, 0.7);
        assert_eq!(cfg.plant.jz, 1.3e-2);
    }
}
