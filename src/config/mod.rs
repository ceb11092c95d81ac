//! The one configuration: every number of the scenario, plant, controllers,
//! ANFIS training and swarm. The defaults are `config/default.toml`, embedded
//! in the binary; a user's file is merged over them key by key (so a file may
//! hold only what it changes), then every value is validated. Errors are one
//! line and name the field. Every field's doc gives its meaning, unit,
//! default and source; SI units throughout (m, s, rad, kg, N).

pub mod ensemble;
pub mod reference;
pub mod space;

use crate::channels::{CHANNELS, FAMILIES, REFERENCE_AXES};
use anyhow::{anyhow, bail, Result};
pub use ensemble::EnsembleConfig;
use serde::{Deserialize, Serialize};
pub use space::{OptimizerKind, SpaceConfig, SpaceKind, StudyConfig};
use std::path::Path;

/// The embedded default configuration (TOML), printed by `quadtune config`.
pub const DEFAULT_TOML: &str = include_str!("../../config/default.toml");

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
    /// Integration step and horizon.
    pub sim: SimConfig,
    /// The unknown payload of the paper's Fig. 12 (none by default).
    pub payload: PayloadConfig,
    /// Where a flight counts as diverged.
    pub envelope: EnvelopeConfig,
    /// The reference trajectory per axis and its prefilter.
    pub reference: ReferenceConfig,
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
}

/// One tuning scenario: a payload of relative mass `payload` added at `at` s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Relative mass added (0.15 = +15 %), dimensionless; > −1.
    pub payload: f64,
    /// Time it is added, s.
    pub at: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneConfig {
    /// Lower bound of every scaling gain Ge, Gd, Gu, dimensionless (default
    /// 0.1, the paper's).
    pub lower: f64,
    /// Upper bound (default 5, the paper's).
    pub upper: f64,
    /// Scenarios every particle flies; its cost is their `cost.aggregate`
    /// (default: the nominal flight only, as the paper).
    pub scenarios: Vec<ScenarioConfig>,
    /// Relative payloads of the test after tuning, added at `payload.at`
    /// (default 0.10 and 0.15, paper Fig. 12).
    pub payload_test: Vec<f64>,
    /// Which optimiser tunes (default `pso`, the paper's; `cmaes` reads `[cmaes]`).
    pub optimizer: OptimizerKind,
    /// The search spaces tuned (docs/design.md §12; default all three). `scaling` is
    /// the paper's (Table 6's PSO-ANFIS+I, the payload test, the robust
    /// swarm) and must be listed; `pid` and `anfis` are tuned after it with
    /// the same optimiser and budget and reported beside Table 6 as
    /// PSO-PID and PSO-ANFIS, beyond the paper.
    pub spaces: Vec<SpaceKind>,
    /// Exact pruning of the swarm's flights (default off; the robust
    /// preset's on): a particle stops flying once its cost is proven at or
    /// above its personal best, which changes nothing of the swarm — the
    /// same positions, bests and result, bit for bit, with fewer steps
    /// flown. `history` then counts the pruned particles and its mean and
    /// diverged count are over the particles flown to the end. CMA-ES is
    /// never pruned.
    pub prune: bool,
    /// With `prune`, the scenarios flown per round (default 8): after each
    /// round the particles proven out stop; fewer per round prunes sooner
    /// but fills the device less.
    pub prune_round: usize,
}

/// ANFIS training of the four controller families (paper Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnfisConfig {
    /// Gaussian MFs per input (default 3; the flight kernel runs exactly 3).
    pub mfs: u32,
    /// Hybrid-learning epochs (default 20).
    pub epochs: u32,
    /// Stop once the training RMSE reaches this, in u's unit (default 0).
    pub error_goal: f64,
    /// Initial premise step size (default 0.01, MATLAB's; ×1.1 / ×0.9 rule).
    pub initial_step: f64,
    /// Fraction of the samples that train; the rest check (default 0.7).
    pub split: f64,
    /// Seeds the split (default 2020).
    pub seed: u64,
    /// Record (e, ė, u) every N-th step of the PID flight (default 10).
    pub sample_every: u32,
    /// What u is (default `pd`).
    pub target: TrainTarget,
    /// The premise step-size rule: `matlab` (MathWorks' exactly) or
    /// `legacy` (quadtune 0.1's; the default, so the paper's default run
    /// keeps its results byte for byte).
    pub step_rule: crate::anfis::train::StepRule,
}

/// What the ANFIS learns from the PID flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainTarget {
    /// kp·e + kd·ė: the integral stays beside the ANFIS (ANFIS+I ≈ PID).
    Pd,
    /// kp·e + ki·∫e + kd·ė: the PID's whole output.
    Total,
}

/// Input/output scaling gains of one family.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilyGains {
    /// Input gain on e, dimensionless (1 = unscaled).
    pub ge: f64,
    /// Input gain on ė, dimensionless.
    pub gd: f64,
    /// Output gain, dimensionless.
    pub gu: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalingConfig {
    /// Per family (default 1 everywhere: the unscaled ANFIS).
    pub xy: FamilyGains,
    /// The z family.
    pub z: FamilyGains,
    /// The attitude family (φ and θ).
    pub att: FamilyGains,
    /// The ψ family.
    pub yaw: FamilyGains,
}

impl ScalingConfig {
    /// The 12 gains in kernel order (Ge, Gd, Gu per family xy, z, att, yaw).
    pub fn gains(&self) -> [f32; 12] {
        let mut g = [0.0f32; 12];
        for (f, fg) in self.families().iter().enumerate() {
            g[3 * f] = fg.ge as f32;
            g[3 * f + 1] = fg.gd as f32;
            g[3 * f + 2] = fg.gu as f32;
        }
        g
    }

    /// Per family, in `channels::FAMILIES` order.
    pub fn families(&self) -> [FamilyGains; 4] {
        [self.xy, self.z, self.att, self.yaw]
    }
}

/// The true plant as factors on the nominal `[plant]` (1 = as nominal).
/// The controller's feed-forward m·g and mixing inverse keep the nominal
/// values; the simulated rigid body and rotors use these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthConfig {
    /// True mass / nominal mass, dimensionless (default 1).
    pub mass_scale: f64,
    /// True Jx, Jy, Jz / nominal, dimensionless (default 1, 1, 1).
    pub inertia_scale: [f64; 3],
    /// True thrust coefficient k / nominal (default 1).
    pub thrust_coeff_scale: f64,
    /// True drag-torque coefficient d / nominal (default 1).
    pub drag_coeff_scale: f64,
    /// True arm length l / nominal (default 1).
    pub arm_length_scale: f64,
}

impl PlantConfig {
    /// The plant `truth` describes: the nominal one with its factors applied.
    pub fn true_plant(&self, truth: &TruthConfig) -> PlantConfig {
        PlantConfig {
            mass: self.mass * truth.mass_scale,
            jx: self.jx * truth.inertia_scale[0],
            jy: self.jy * truth.inertia_scale[1],
            jz: self.jz * truth.inertia_scale[2],
            thrust_coeff: self.thrust_coeff * truth.thrust_coeff_scale,
            drag_coeff: self.drag_coeff * truth.drag_coeff_scale,
            arm_length: self.arm_length * truth.arm_length_scale,
            ..self.clone()
        }
    }
}

/// Paper Table 3. SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Gravitational acceleration, m/s² (default 9.81).
    pub g: f64,
    /// Mass m, kg (default 0.65, Table 3).
    pub mass: f64,
    /// Arm length l, m (default 0.23, Table 3).
    pub arm_length: f64,
    /// Inertia about the body x axis, kg·m² (default 7.5e-3, Table 3).
    pub jx: f64,
    /// Inertia about y, kg·m² (default 7.5e-3, Table 3).
    pub jy: f64,
    /// Inertia about z, kg·m² (default 1.3e-2, Table 3).
    pub jz: f64,
    /// Thrust coefficient k, N·s² (rotor thrust k·ω²; default 3.13e-5, Table 3).
    pub thrust_coeff: f64,
    /// Drag-torque coefficient d, N·m·s² (rotor torque d·ω²; default 7.5e-7, Table 3).
    pub drag_coeff: f64,
    /// Rotor speed limit, rad/s (default 400: thrust/weight ≈ 3.1; ours, the
    /// paper gives none).
    pub omega_max: f64,
    /// Translational drag c_d, N·s/m: m·v̇ += c_d·(w − v) per earth axis
    /// (docs/design.md §10; default 0, the paper's drag-free plant).
    pub drag_coeff_translational: f64,
    /// Motor time constant τ_m, s: ω̇ᵢ = (ω_cmd,i − ωᵢ)/τ_m (docs/design.md §10;
    /// default 0, rotors at their command at once).
    pub motor_tau: f64,
}

/// Wind w(t) = w₀ + g(t) + Σ aₖ·sin(Ωₖt + φₖ) per earth axis, m/s, with one
/// discrete 1−cos gust g(t) = ½·A·(1 − cos(2π(t − t_g)/L))·n̂ for
/// t_g ≤ t ≤ t_g + L (MIL-F-8785C's shape). It acts through the drag
/// c_d·(w − v) and is held over each step, like the control. Default calm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindConfig {
    /// Mean wind w₀, m/s, earth frame x, y, z (default 0).
    pub mean: [f64; 3],
    /// Gust amplitude A, m/s (default 0: no gust).
    pub gust_amplitude: f64,
    /// Gust direction n̂ (normalised here; default x).
    pub gust_direction: [f64; 3],
    /// Gust start t_g, s (default 0).
    pub gust_start: f64,
    /// Gust length L, s (default 1; may outlast the flight).
    pub gust_length: f64,
    /// Up to three sinusoidal components per axis (default none).
    pub sines: Vec<WindSine>,
}

/// Sensor noise (docs/design.md §10): the controller sees each measured channel plus
/// σ·n, n a unit-variance Irwin–Hall sample drawn per step from a
/// counter-based hash of (seed, step, channel) — the same for every particle
/// of a scenario. The envelope and the ITAE use the true state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// σ per measured channel (default 0 everywhere).
    pub sigma: NoiseSigma,
    /// Seeds the noise (at most 2³² − 1; default 1).
    pub seed: u64,
}

/// σ per measured channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSigma {
    /// Position x, y, z, m.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Attitude φ, θ, ψ, rad.
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    /// Vertical rate ż, m/s (the z loop's D signal).
    pub vz: f64,
}

impl NoiseSigma {
    /// In `kernel::noise::NOISE_CHANNELS` order.
    pub fn as_array(&self) -> [f64; 7] {
        [
            self.x, self.y, self.z, self.phi, self.theta, self.psi, self.vz,
        ]
    }
}

/// One sinusoidal wind component.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSine {
    /// The earth axis it blows along.
    pub axis: WindAxis,
    /// a, m/s.
    pub amplitude: f64,
    /// Ω, rad/s.
    pub omega: f64,
    /// φ, rad.
    pub phase: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindAxis {
    X,
    Y,
    Z,
}

impl WindAxis {
    pub fn index(self) -> usize {
        self as usize
    }
}

impl WindConfig {
    /// No wind at all (drag may still act, against the drone's own motion).
    pub fn is_calm(&self) -> bool {
        self.mean == [0.0; 3]
            && self.gust_amplitude == 0.0
            && self.sines.iter().all(|s| s.amplitude == 0.0)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// RK4 step, s, with the control held over it (default 0.001).
    pub dt: f64,
    /// Flight length, s (default 30; horizon/dt ≤ 2²⁴ steps).
    pub horizon: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadConfig {
    /// Relative mass added, dimensionless (default 0; the paper's test: 0.10, 0.15).
    pub delta: f64,
    /// Time it is added, s (default 15).
    pub at: f64,
    /// The inertia grows by the same factor (default true).
    pub scale_inertia: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeConfig {
    /// |φ|, |θ| must stay below π/2 − this, rad (default 0.05).
    pub tilt_margin: f64,
    /// |x − x_r|, |y − y_r|, |z − z_r| bound, m (default 10).
    pub max_position_error: f64,
    /// |ψ − ψ_r| bound, rad (default 3.14).
    pub max_yaw_error: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    /// Time constant τ of the prefilter 1/(τs+1) on every reference, s
    /// (default 1; 0 = none). Ours: docs/design.md §2's reconstruction.
    pub prefilter_tau: f64,
    /// Start x, y, z (m) and ψ (rad) (default 0).
    pub initial: [f64; 4],
    /// Start φ, θ, rad (default 0: level).
    pub initial_attitude: [f64; 2],
    /// Start earth-frame velocity vx, vy, vz, m/s (default 0: at rest).
    pub initial_velocity: [f64; 3],
    /// Start body rates p, q, r, rad/s (default 0).
    pub initial_body_rates: [f64; 3],
    /// x, m (default a 0.1 m step at 0 s).
    pub x: AxisReference,
    /// y, m (default a 0.15 m step).
    pub y: AxisReference,
    /// z, m (default a 0.1 m step).
    pub z: AxisReference,
    /// ψ, rad (default 0).
    pub psi: AxisReference,
}

impl ReferenceConfig {
    /// The four axes in `channels::REFERENCE_AXES` order (x, y, z, ψ).
    pub fn axes(&self) -> [&AxisReference; 4] {
        [&self.x, &self.y, &self.z, &self.psi]
    }
}

/// r(t) = offset + step·H(t−step_at) + ramp·max(t−ramp_at, 0) + amplitude·sin(omega·t + phase).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AxisReference {
    /// Constant part, m (rad for ψ).
    pub offset: f64,
    /// Step height, m (rad).
    pub step: f64,
    /// Step time, s.
    pub step_at: f64,
    /// Ramp slope, m/s (rad/s).
    pub ramp: f64,
    /// Ramp start, s.
    pub ramp_at: f64,
    /// Sine amplitude, m (rad).
    pub amplitude: f64,
    /// Sine angular frequency, rad/s.
    pub omega: f64,
    /// Sine phase, rad.
    pub phase: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain (command unit per error unit).
    pub kp: f64,
    /// Integral gain (per error unit·s).
    pub ki: f64,
    /// Derivative gain (per error unit/s).
    pub kd: f64,
}

/// Paper Table 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidConfig {
    /// N of the derivative filter kd·N·s/(s+N), rad/s (default 100; N·dt < 1).
    pub derivative_filter: f64,
    /// Per channel (Table 4): x, y → θ_d, φ_d (rad per m), z → thrust (N per
    /// m), φ, θ, ψ → torque (N·m per rad).
    pub x: PidGains,
    /// y → φ_d, rad per m (Table 4: the signs mirror x's).
    pub y: PidGains,
    /// z → thrust about m·g, N per m.
    pub z: PidGains,
    /// φ → τφ, N·m per rad.
    pub phi: PidGains,
    /// θ → τθ, N·m per rad.
    pub theta: PidGains,
    /// ψ → τψ, N·m per rad.
    pub psi: PidGains,
}

impl PidConfig {
    /// Gains in channel order x, y, z, φ, θ, ψ.
    pub fn channels(&self) -> [PidGains; 6] {
        [self.x, self.y, self.z, self.phi, self.theta, self.psi]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelWeights {
    /// Weight of each channel's ITAE in the cost (eq. 23), dimensionless
    /// (default 1 for x, y, z, ψ; 0 for φ, θ).
    pub x: f64,
    /// y's weight.
    pub y: f64,
    /// z's weight.
    pub z: f64,
    /// φ's weight (against φ_d).
    pub phi: f64,
    /// θ's weight (against θ_d).
    pub theta: f64,
    /// ψ's weight.
    pub psi: f64,
}

impl ChannelWeights {
    pub fn as_array(&self) -> [f64; 6] {
        [self.x, self.y, self.z, self.phi, self.theta, self.psi]
    }
}

/// How a particle's scenario costs become its cost (docs/design.md §11), written
/// `"mean"`, `"max"`, `"cvar:α"` or `"quantile:q"`. It applies to particles
/// that survive every scenario; one that diverges in any is a failure,
/// ranked by the scenarios it failed and how long it flew (see
/// `tune::problem::aggregate`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregate {
    /// The mean over the scenarios (default).
    Mean,
    /// The worst scenario.
    Max,
    /// The mean of the worst ⌈α·N⌉ scenarios, α ∈ (0, 1] (CVaR).
    Cvar(f64),
    /// The q-quantile (nearest rank: the ⌈q·N⌉-th smallest), q ∈ [0, 1].
    Quantile(f64),
}

impl std::fmt::Display for Aggregate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Aggregate::Mean => f.write_str("mean"),
            Aggregate::Max => f.write_str("max"),
            Aggregate::Cvar(a) => write!(f, "cvar:{a}"),
            Aggregate::Quantile(q) => write!(f, "quantile:{q}"),
        }
    }
}

impl std::str::FromStr for Aggregate {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Aggregate, String> {
        let expected =
            "expected \"mean\", \"max\", \"cvar:α\" (0 < α ≤ 1) or \"quantile:q\" (0 ≤ q ≤ 1)";
        let number = |v: &str| v.parse::<f64>().ok().filter(|x| x.is_finite());
        match s.split_once(':') {
            None if s == "mean" => Ok(Aggregate::Mean),
            None if s == "max" => Ok(Aggregate::Max),
            Some(("cvar", a)) => match number(a) {
                Some(a) if a > 0.0 && a <= 1.0 => Ok(Aggregate::Cvar(a)),
                _ => Err(format!("cost.aggregate {s:?}: α must be in (0, 1]")),
            },
            Some(("quantile", q)) => match number(q) {
                Some(q) if (0.0..=1.0).contains(&q) => Ok(Aggregate::Quantile(q)),
                _ => Err(format!("cost.aggregate {s:?}: q must be in [0, 1]")),
            },
            _ => Err(format!("cost.aggregate {s:?}: {expected}")),
        }
    }
}

impl Serialize for Aggregate {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Aggregate {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Aggregate, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostConfig {
    /// ITAE weights per channel.
    pub weights: ChannelWeights,
    /// Aggregation over `tune.scenarios`.
    pub aggregate: Aggregate,
}

/// The configurations shipped in the binary, by name: (origin for
/// messages, TOML text). `robust`: config/robust.toml.
pub fn preset(name: &str) -> Option<(&'static str, &'static str)> {
    match name {
        "robust" => Some(("preset robust", include_str!("../../config/robust.toml"))),
        _ => None,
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
        let mut base: toml::Value = toml::from_str(DEFAULT_TOML).expect("embedded default parses");
        let user = conform(&base, user, "").map_err(|e| anyhow!("config {origin}: {e}"))?;
        merge(&mut base, user);
        let cfg: Config = base
            .try_into()
            .map_err(|e: toml::de::Error| anyhow!("config {origin}: {}", one_line(e.message())))?;
        cfg.validate()
            .map_err(|e| anyhow!("config {origin}: {e}"))?;
        Ok(cfg)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("config serialises")
    }

    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let p = &self.plant;
        for (name, v) in [
            ("plant.g", p.g),
            ("plant.mass", p.mass),
            ("plant.arm_length", p.arm_length),
            ("plant.jx", p.jx),
            ("plant.jy", p.jy),
            ("plant.jz", p.jz),
            ("plant.thrust_coeff", p.thrust_coeff),
            ("plant.drag_coeff", p.drag_coeff),
            ("plant.omega_max", p.omega_max),
            ("sim.dt", self.sim.dt),
            ("sim.horizon", self.sim.horizon),
            ("envelope.tilt_margin", self.envelope.tilt_margin),
            (
                "envelope.max_position_error",
                self.envelope.max_position_error,
            ),
            ("envelope.max_yaw_error", self.envelope.max_yaw_error),
        ] {
            positive(name, v)?;
        }
        if self.sim.horizon < self.sim.dt {
            bail!(
                "sim.horizon ({}) must be at least one step of sim.dt ({})",
                self.sim.horizon,
                self.sim.dt
            );
        }
        let steps = (self.sim.horizon / self.sim.dt).round();
        crate::limits::admit_steps("sim.horizon / sim.dt", steps.min(u64::MAX as f64) as u64)?;
        if self.envelope.tilt_margin >= std::f64::consts::FRAC_PI_2 {
            bail!(
                "envelope.tilt_margin must be below π/2, got {}",
                self.envelope.tilt_margin
            );
        }
        finite("payload.delta", self.payload.delta)?;
        finite("payload.at", self.payload.at)?;
        if self.payload.delta <= -1.0 {
            bail!(
                "payload.delta must be greater than -1 (the mass stays positive), got {}",
                self.payload.delta
            );
        }
        non_negative("reference.prefilter_tau", self.reference.prefilter_tau)?;
        let r = &self.reference;
        for (name, values) in [
            ("reference.initial", &r.initial[..]),
            ("reference.initial_attitude", &r.initial_attitude[..]),
            ("reference.initial_velocity", &r.initial_velocity[..]),
            ("reference.initial_body_rates", &r.initial_body_rates[..]),
        ] {
            for (i, v) in values.iter().enumerate() {
                finite(&format!("{name}[{i}]"), *v)?;
            }
        }
        let tilt = std::f64::consts::FRAC_PI_2 - self.envelope.tilt_margin;
        if let Some(a) = r.initial_attitude.iter().find(|a| a.abs() >= tilt) {
            bail!("reference.initial_attitude: {a} rad is outside the flight envelope (|φ|, |θ| < π/2 − envelope.tilt_margin = {tilt})");
        }
        non_negative("plant.motor_tau", self.plant.motor_tau)?;
        if self.plant.motor_tau > 0.0 && self.plant.motor_tau < self.sim.dt {
            bail!(
                "plant.motor_tau ({}) must be 0 or at least one step of sim.dt ({}) for RK4 to resolve it",
                self.plant.motor_tau,
                self.sim.dt
            );
        }
        non_negative(
            "plant.drag_coeff_translational",
            self.plant.drag_coeff_translational,
        )?;
        let w = &self.wind;
        for (i, v) in w.mean.iter().enumerate() {
            finite(&format!("wind.mean[{i}]"), *v)?;
        }
        non_negative("wind.gust_amplitude", w.gust_amplitude)?;
        for (i, v) in w.gust_direction.iter().enumerate() {
            finite(&format!("wind.gust_direction[{i}]"), *v)?;
        }
        if w.gust_amplitude > 0.0 && w.gust_direction == [0.0; 3] {
            bail!("wind.gust_direction must not be zero when wind.gust_amplitude is set");
        }
        finite("wind.gust_start", w.gust_start)?;
        positive("wind.gust_length", w.gust_length)?;
        let mut per_axis = [0usize; 3];
        for (i, s) in w.sines.iter().enumerate() {
            finite(&format!("wind.sines[{i}].amplitude"), s.amplitude)?;
            non_negative(&format!("wind.sines[{i}].omega"), s.omega)?;
            finite(&format!("wind.sines[{i}].phase"), s.phase)?;
            per_axis[s.axis.index()] += 1;
            if per_axis[s.axis.index()] > 3 {
                bail!(
                    "wind.sines: at most three components per axis, axis {:?} has more",
                    s.axis
                );
            }
        }
        for (name, v) in crate::channels::SENSED
            .iter()
            .zip(self.noise.sigma.as_array())
        {
            non_negative(&format!("noise.sigma.{name}"), v)?;
        }
        if self.noise.seed > u32::MAX as u64 {
            bail!(
                "noise.seed is {}; at most {} (the kernel hashes 32 bits)",
                self.noise.seed,
                u32::MAX
            );
        }
        let t = &self.truth;
        for (name, v) in [
            ("truth.mass_scale", t.mass_scale),
            ("truth.inertia_scale[0]", t.inertia_scale[0]),
            ("truth.inertia_scale[1]", t.inertia_scale[1]),
            ("truth.inertia_scale[2]", t.inertia_scale[2]),
            ("truth.thrust_coeff_scale", t.thrust_coeff_scale),
            ("truth.drag_coeff_scale", t.drag_coeff_scale),
            ("truth.arm_length_scale", t.arm_length_scale),
        ] {
            positive(name, v)?;
        }
        for (axis, r) in REFERENCE_AXES.iter().zip(self.reference.axes()) {
            for (f, v) in [
                ("offset", r.offset),
                ("step", r.step),
                ("step_at", r.step_at),
                ("ramp", r.ramp),
                ("ramp_at", r.ramp_at),
                ("amplitude", r.amplitude),
                ("omega", r.omega),
                ("phase", r.phase),
            ] {
                finite(&format!("reference.{axis}.{f}"), v)?;
            }
        }
        positive("pid.derivative_filter", self.pid.derivative_filter)?;
        if self.pid.derivative_filter * self.sim.dt >= 1.0 {
            bail!(
                "pid.derivative_filter × sim.dt = {} must be below 1 for the forward-Euler filter to be stable",
                self.pid.derivative_filter * self.sim.dt
            );
        }
        for (name, g) in CHANNELS.iter().zip(self.pid.channels()) {
            finite(&format!("pid.{name}.kp"), g.kp)?;
            finite(&format!("pid.{name}.ki"), g.ki)?;
            finite(&format!("pid.{name}.kd"), g.kd)?;
        }
        let w = self.cost.weights;
        for (name, v) in CHANNELS.iter().zip(w.as_array()) {
            non_negative(&format!("cost.weights.{name}"), v)?;
        }
        if w.as_array().iter().all(|v| *v == 0.0) {
            bail!("cost.weights: at least one weight must be positive");
        }
        let a = &self.anfis;
        if a.mfs != 3 {
            bail!("anfis.mfs must be 3 for the flight controllers (the kernel runs 3×3 rules), got {}", a.mfs);
        }
        if a.epochs == 0 {
            bail!("anfis.epochs must be at least 1");
        }
        non_negative("anfis.error_goal", a.error_goal)?;
        positive("anfis.initial_step", a.initial_step)?;
        if !(a.split > 0.0 && a.split < 1.0) {
            bail!(
                "anfis.split must be strictly between 0 and 1, got {}",
                a.split
            );
        }
        if a.sample_every == 0 {
            bail!("anfis.sample_every must be at least 1");
        }
        self.pso.validate()?;
        self.cmaes.validate()?;
        if self.cmaes.x0.len() > 1 && self.cmaes.x0.len() != crate::channels::SCALING_GAINS {
            bail!(
                "cmaes.x0 has {} values; give one, or one per gain ({})",
                self.cmaes.x0.len(),
                crate::channels::SCALING_GAINS
            );
        }

        // TOML integers are signed 64-bit: a larger seed could not be
        // written into a checkpoint's fingerprint or `quadtune config`.
        for (name, seed) in [
            ("pso.seed (--seed)", self.pso.seed),
            ("anfis.seed", a.seed),
            ("cmaes.seed", self.cmaes.seed),
        ] {
            if seed > i64::MAX as u64 {
                bail!(
                    "{name} is {seed}; at most {} (2^63 − 1) is allowed",
                    i64::MAX
                );
            }
        }
        crate::limits::admit_epochs("anfis.epochs", a.epochs as usize)?;
        if self.pso.iterations > crate::limits::MAX_EPOCHS {
            bail!(
                "pso.iterations (--iterations) is {}; at most {} are allowed",
                self.pso.iterations,
                crate::limits::MAX_EPOCHS
            );
        }
        self.ensemble
            .validate(std::f64::consts::FRAC_PI_2 - self.envelope.tilt_margin)?;
        crate::limits::admit_swarm(
            "pso.particles (--particles)",
            self.pso.particles,
            self.tuning_scenario_count(),
            crate::channels::SCALING_GAINS,
        )?;
        let t = &self.tune;
        finite("tune.lower", t.lower)?;
        finite("tune.upper", t.upper)?;
        if t.lower >= t.upper {
            bail!(
                "tune.lower ({}) must be below tune.upper ({})",
                t.lower,
                t.upper
            );
        }
        if t.scenarios.is_empty() {
            bail!("tune.scenarios must list at least one scenario");
        }
        for (i, sc) in t.scenarios.iter().enumerate() {
            finite(&format!("tune.scenarios[{i}].payload"), sc.payload)?;
            finite(&format!("tune.scenarios[{i}].at"), sc.at)?;
            if sc.payload <= -1.0 {
                bail!(
                    "tune.scenarios[{i}].payload must be greater than -1, got {}",
                    sc.payload
                );
            }
        }
        for (i, d) in t.payload_test.iter().enumerate() {
            finite(&format!("tune.payload_test[{i}]"), *d)?;
            if *d <= -1.0 {
                bail!("tune.payload_test[{i}] must be greater than -1, got {d}");
            }
        }
        if !t.spaces.contains(&SpaceKind::Scaling) {
            bail!("tune.spaces must include \"scaling\": Table 6 and the payload test fly the paper's tuned scaling gains");
        }
        if space::has_duplicates(&t.spaces) {
            bail!("tune.spaces must not repeat a space");
        }
        if t.prune_round == 0 {
            bail!("tune.prune_round must be at least 1");
        }
        if self.ensemble.mining.is_on() && t.optimizer != OptimizerKind::Pso {
            bail!(
                "ensemble.mining needs tune.optimizer = \"pso\" (it re-scores the personal bests)"
            );
        }
        self.space.validate()?;
        self.study.validate()?;
        for (name, fg) in FAMILIES.iter().zip(self.scaling.families()) {
            finite(&format!("scaling.{name}.ge"), fg.ge)?;
            finite(&format!("scaling.{name}.gd"), fg.gd)?;
            finite(&format!("scaling.{name}.gu"), fg.gu)?;
        }
        Ok(())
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
        match self.tune.optimizer {
            OptimizerKind::Pso => (self.pso.particles, self.pso.iterations),
            OptimizerKind::Cmaes => (self.cmaes.lambda_for(dim), self.cmaes.iterations),
        }
    }

    /// Number of RK4 steps in one flight.
    pub fn steps(&self) -> u32 {
        (self.sim.horizon / self.sim.dt).round() as u32
    }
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

/// Arrays that are fixed-size vectors in the config structs.
const FIXED_ARRAYS: &[&str] = &[
    "ensemble.mass",
    "ensemble.inertia",
    "ensemble.thrust_coeff",
    "ensemble.drag_coeff",
    "ensemble.motor_tau",
    "ensemble.drag_translational",
    "ensemble.wind_speed",
    "ensemble.gust_amplitude",
    "ensemble.gust_length",
    "ensemble.gust_start",
    "ensemble.noise",
    "ensemble.payload",
    "ensemble.payload_at",
    "ensemble.step_x",
    "ensemble.step_y",
    "ensemble.step_z",
    "ensemble.step_psi",
    "ensemble.step_at",
    "ensemble.prefilter_tau",
    "truth.inertia_scale",
    "wind.mean",
    "wind.gust_direction",
    "reference.initial",
    "reference.initial_attitude",
    "reference.initial_velocity",
    "reference.initial_body_rates",
];

/// Checks a user's value against the default's shape, naming the field on a
/// mismatch: unknown keys, wrong types, wrong array lengths. Integers where the
/// default is a float are taken as floats (`mass = 1` means 1.0 kg).
fn conform(default: &toml::Value, user: toml::Value, path: &str) -> Result<toml::Value> {
    use toml::Value as V;
    let name = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    let kind = |v: &V| match v {
        V::String(_) => "a string",
        V::Integer(_) => "a whole number",
        V::Float(_) => "a number",
        V::Boolean(_) => "a boolean",
        V::Datetime(_) => "a date",
        V::Array(_) => "an array",
        V::Table(_) => "a table",
    };
    Ok(match (default, user) {
        (V::Table(d), V::Table(u)) => {
            let mut out = toml::map::Map::new();
            for (k, v) in u {
                let Some(dv) = d.get(&k) else {
                    let known: Vec<&str> = d.keys().map(|s| s.as_str()).collect();
                    bail!(
                        "unknown field `{}` (expected one of: {})",
                        name(&k),
                        known.join(", ")
                    );
                };
                let v = conform(dv, v, &name(&k))?;
                out.insert(k, v);
            }
            V::Table(out)
        }
        (V::Array(d), V::Array(u)) => {
            // Fixed-size vectors keep their length; lists take any length,
            // each element shaped like the default's first.
            if FIXED_ARRAYS.contains(&path) && d.len() != u.len() {
                bail!("{path} must have {} elements, got {}", d.len(), u.len());
            }
            let mut out = Vec::with_capacity(u.len());
            for (i, uv) in u.into_iter().enumerate() {
                let dv = if FIXED_ARRAYS.contains(&path) {
                    &d[i]
                } else {
                    d.first().unwrap_or(&uv)
                };
                let dv = dv.clone();
                out.push(conform(&dv, uv, &format!("{path}[{i}]"))?);
            }
            V::Array(out)
        }
        (V::Float(_), V::Integer(i)) => V::Float(i as f64),
        // Every integer in the config is a count or a seed.
        (V::Integer(_), V::Integer(i)) if i < 0 => {
            bail!("{path} must be a whole number ≥ 0, got {i}")
        }
        (V::Float(_), v @ V::Float(_)) | (V::Integer(_), v @ V::Integer(_)) => v,
        (V::Boolean(_), v @ V::Boolean(_)) | (V::String(_), v @ V::String(_)) => v,
        (d, u) => bail!("{path} must be {}, got {}", kind(d), kind(&u)),
    })
}

/// Deep-merges `over` into `base`: tables key by key, everything else replaced.
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn toml_error(origin: &str, text: &str, e: &toml::de::Error) -> anyhow::Error {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    match line {
        Some(l) => anyhow!("config {origin} line {l}: {}", one_line(e.message())),
        None => anyhow!("config {origin}: {}", one_line(e.message())),
    }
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
