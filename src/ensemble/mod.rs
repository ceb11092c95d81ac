//! Scenario ensembles (docs/design.md §11). A [`Scenario`] is everything about one
//! flight that is not the controller: the true plant (unknown to the
//! controller), motor lag, drag and wind, sensor noise, initial offsets, the
//! payload event and the reference. Applied over a config it gives the
//! config of that flight, so every path that flies a config (the kernel,
//! `simulate`, the f64 model) flies a scenario unchanged.
//!
//! - [`sample`]: drawing the training and held-out sets from `[ensemble]`.
//! - [`stress`]: the fixed, named stress set.
//!
//! An [`Ensemble`] is written to `OUT/ensemble.json` in full, so scenario K
//! can be replayed by hand with `simulate --scenario OUT/ensemble.json:K`.

pub mod sample;
pub mod stress;

use crate::config::{
    Config, ImpulseConfig, NoiseConfig, PayloadConfig, ReferenceConfig, TruthConfig, WindConfig,
};
use crate::error::bad;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which set a scenario belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Flown by every particle while tuning.
    Training,
    /// Never seen by the tuner; flown by every controller afterwards.
    Holdout,
    /// The fixed stress set.
    Stress,
    /// The hard-scenario mining pool (`[ensemble] mining`); in ensemble.json
    /// only the pool scenarios that were mined.
    Pool,
}

impl Split {
    /// The generator stream of the set (the held-out set never shares the
    /// training set's numbers, whatever the counts).
    pub fn stream(self) -> u64 {
        match self {
            Split::Training => 1,
            Split::Holdout => 2,
            Split::Stress => 3,
            Split::Pool => 4,
        }
    }
}

/// One flight's circumstances, in full (SI units, as in the config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// "training-0007", "holdout-0012" or the stress case's name.
    pub name: String,
    pub split: Split,
    /// The true plant as factors on the nominal `[plant]`.
    pub truth: TruthConfig,
    /// τ_m, s (0 = instantaneous rotors).
    pub motor_tau: f64,
    /// c_d, N·s/m.
    pub drag_coeff_translational: f64,
    pub wind: WindConfig,
    pub noise: NoiseConfig,
    pub payload: PayloadConfig,
    pub reference: ReferenceConfig,
    /// The knock, where there is one (not written when none).
    #[serde(default, skip_serializing_if = "ImpulseConfig::is_default")]
    pub impulse: ImpulseConfig,
    /// A pool scenario: which robust swarm mined it, before which iteration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mined: Vec<MinedBy>,
}

/// One mining that added a pool scenario to a robust swarm's training set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MinedBy {
    /// The swarm's space: scaling, pid or anfis.
    pub space: String,
    /// Added before this iteration (0-based).
    pub iteration: usize,
}

impl Scenario {
    /// The scenario a config flies as it stands.
    pub fn of(cfg: &Config, name: &str, split: Split) -> Scenario {
        Scenario {
            name: name.to_string(),
            split,
            truth: cfg.truth.clone(),
            motor_tau: cfg.plant.motor_tau,
            drag_coeff_translational: cfg.plant.drag_coeff_translational,
            wind: cfg.wind.clone(),
            noise: cfg.noise.clone(),
            payload: cfg.payload.clone(),
            reference: cfg.reference.clone(),
            impulse: cfg.impulse.clone(),
            mined: Vec::new(),
        }
    }

    /// `cfg` flying this scenario (its nominal plant, controllers, cost and
    /// swarm unchanged), validated as a whole.
    pub fn apply(&self, cfg: &Config) -> Result<Config> {
        let mut c = cfg.clone();
        c.truth = self.truth.clone();
        c.plant.motor_tau = self.motor_tau;
        c.plant.drag_coeff_translational = self.drag_coeff_translational;
        c.wind = self.wind.clone();
        c.noise = self.noise.clone();
        c.payload = self.payload.clone();
        c.reference = self.reference.clone();
        c.impulse = self.impulse.clone();
        c.validate()
            .with_context(|| format!("scenario {}", self.name))?;
        Ok(c)
    }
}

/// What a tune output calls its drawn scenarios (in its `data/` folder).
pub const ENSEMBLE_FILE: &str = "ensemble.json";

/// The scenarios of a run, as `ensemble.json` holds them: training first,
/// then held-out, then the stress set; K in `FILE:K` indexes this list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ensemble {
    /// `ensemble.seed` they were drawn with.
    pub seed: u64,
    pub scenarios: Vec<Scenario>,
}

impl Ensemble {
    pub fn of_split(&self, split: Split) -> Vec<&Scenario> {
        self.scenarios.iter().filter(|s| s.split == split).collect()
    }

    /// The ensemble.json text (sorted keys; floats round-trip exactly).
    pub fn to_json(&self) -> Result<String> {
        crate::fsutil::canonical_json(self)
    }

    /// Reads an ensemble.json.
    pub fn load(path: &Path) -> Result<Ensemble> {
        let text = crate::fsutil::read_text(path, 1 << 30, "ensemble file")
            .map_err(crate::error::bad_input)?;
        serde_json::from_str(&text).map_err(|e| {
            bad(format!(
                "ensemble file {}: not an ensemble.json ({e})",
                path.display()
            ))
        })
    }

    /// Scenario K of `FILE:K` or `OUT:K` (the `simulate --scenario`
    /// argument): FILE an ensemble.json, OUT a tune output directory (its
    /// `data/ensemble.json`, or `ensemble.json` at the top as older outputs
    /// have it).
    pub fn pick(spec: &str) -> Result<Scenario> {
        let (file, k) = spec.rsplit_once(':').ok_or_else(|| {
            bad(format!(
                "--scenario {spec:?}: expected OUT:K or FILE:K (e.g. out:3 or out/data/ensemble.json:3)"
            ))
        })?;
        let k: usize = k.parse().map_err(|_| {
            bad(format!(
                "--scenario {spec:?}: K must be a whole number ≥ 0, got {k:?}"
            ))
        })?;
        let path = match Path::new(file) {
            d if d.is_dir() => {
                crate::fsutil::outdir::find(d, crate::fsutil::outdir::DATA, ENSEMBLE_FILE)
            }
            f => f.to_path_buf(),
        };
        let e = Ensemble::load(&path)?;
        let file = path.display();
        let n = e.scenarios.len();
        e.scenarios.into_iter().nth(k).ok_or_else(|| {
            bad(format!(
                "--scenario {spec:?}: {file} holds {n} scenarios (K = 0..{})",
                n.saturating_sub(1)
            ))
        })
    }
}
