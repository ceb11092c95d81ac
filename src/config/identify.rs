//! `[identify]`: how `quadtune identify` prepares a flight log, cuts it
//! into windows, bounds the airframe's parameters and searches them
//! (docs/identify.md). A file of its own (`quadtune identify --config`),
//! not part of a tune's config: a tune never reads it.

use super::{finite, non_negative, positive};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};

/// The bounds the airframe's parameters are searched in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifyBounds {
    /// Thrust per motor command / the base airframe's (default [0.6, 1.6]).
    pub thrust: [f64; 2],
    /// Jx and Jy / the base airframe's (default [0.5, 2]).
    pub inertia: [f64; 2],
    /// κ (the rotors' drag torque per thrust) / the base airframe's, with
    /// Jz held at the base's: yaw motion measures only κ/Jz (default [0.3, 3]).
    pub yaw_moment: [f64; 2],
    /// Both motor time constants / the base airframe's (default [0.3, 3]).
    pub motor_tau: [f64; 2],
    /// Translational drag c_d/m, 1/s (default [0, 1]).
    pub drag: [f64; 2],
    /// Input delay, s (default [0, 0.02]).
    pub delay: [f64; 2],
    /// Gyro bias half-width per axis, rad/s (default 0.05; 0 fits none).
    pub gyro_bias: f64,
}

impl Default for IdentifyBounds {
    fn default() -> Self {
        IdentifyBounds {
            thrust: [0.6, 1.6],
            inertia: [0.5, 2.0],
            yaw_moment: [0.3, 3.0],
            motor_tau: [0.3, 3.0],
            drag: [0.0, 1.0],
            delay: [0.0, 0.02],
            gyro_bias: 0.05,
        }
    }
}

/// The optimiser over the airframe's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IdOptimizer {
    /// CMA-ES from the base airframe (the default: it follows the narrow,
    /// curved valleys lag, delay and inertia make; docs/identify.md).
    Cmaes,
    /// PSO with the base airframe as one particle.
    Pso,
}

/// `[identify]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifyConfig {
    /// The vehicle's weighed mass, kg (default: the base airframe's). Motion
    /// measures thrust/mass only, so the mass is given, not fitted.
    pub mass: Option<f64>,
    /// Attitude windows, s (default 0.3): compared on rates and attitude.
    pub attitude_window: f64,
    /// Vertical windows, s (default 1.0): the attitude held to the log's,
    /// compared on the velocity.
    pub vertical_window: f64,
    /// The rotors' state at a window's start: their lag run over the
    /// commands of this long before it, from settled, s (default 0.3).
    pub warmup: f64,
    /// Windows are numbered in time order and fold k = number mod `folds`;
    /// fold `holdout_fold` is held out (default 5 and 0).
    pub folds: usize,
    pub holdout_fold: usize,
    /// The lowest rate of motor commands and gyro, Hz (default 100).
    pub min_rate: f64,
    /// The lowest rate of attitude, position and velocity, Hz (default 10).
    pub min_state_rate: f64,
    /// A gap in any stream longer than this ends a segment, s (default 0.05).
    pub max_gap: f64,
    /// Airborne: the mean motor command above this fraction of the log's
    /// 90th percentile of it (default 0.5).
    pub airborne: f64,
    /// Cut from each end of an airborne segment, s (default 0.5).
    pub trim: f64,
    /// The least airborne time, s (default 3).
    pub min_airborne: f64,
    /// The scales each error is divided by: rad/s, rad, m/s (defaults
    /// 0.05, 0.02, 0.05).
    pub rate_scale: f64,
    pub attitude_scale: f64,
    pub velocity_scale: f64,
    pub bounds: IdentifyBounds,
    /// The optimiser (default cmaes), its population per iteration (CMA-ES's
    /// λ, PSO's particles), iterations and seed (defaults 16, 150, 2026).
    pub optimizer: IdOptimizer,
    pub particles: usize,
    pub iterations: usize,
    pub seed: u64,
    /// Bootstrap refits over the fitting windows drawn with replacement,
    /// and the iterations of each, from the fit (defaults 16 and 40).
    pub bootstrap: usize,
    pub bootstrap_iterations: usize,
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        IdentifyConfig {
            mass: None,
            attitude_window: 0.3,
            vertical_window: 1.0,
            warmup: 0.3,
            folds: 5,
            holdout_fold: 0,
            min_rate: 100.0,
            min_state_rate: 10.0,
            max_gap: 0.05,
            airborne: 0.5,
            trim: 0.5,
            min_airborne: 3.0,
            rate_scale: 0.05,
            attitude_scale: 0.02,
            velocity_scale: 0.05,
            bounds: IdentifyBounds::default(),
            optimizer: IdOptimizer::Cmaes,
            particles: 16,
            iterations: 150,
            seed: 2026,
            bootstrap: 16,
            bootstrap_iterations: 40,
        }
    }
}

fn range(name: &str, r: [f64; 2], min: f64) -> Result<()> {
    finite(name, r[0])?;
    finite(name, r[1])?;
    if r[0] < min || r[1] < r[0] {
        bail!(
            "identify.bounds.{name} must be [lo, hi] with {min} ≤ lo ≤ hi, got [{}, {}]",
            r[0],
            r[1]
        );
    }
    Ok(())
}

impl IdentifyConfig {
    /// Parses the `[identify]` table of a TOML text (absent: the defaults).
    pub fn from_toml(text: &str, origin: &str) -> Result<IdentifyConfig> {
        let value: toml::Value = toml::from_str(text)
            .map_err(|e| anyhow!("{}", super::merge::one_line(&e.to_string())))
            .with_context(|| format!("{origin} is not TOML"))?;
        let table = value
            .as_table()
            .ok_or_else(|| anyhow!("{origin}: expected a table"))?;
        for k in table.keys() {
            if k != "identify" {
                bail!("{origin}: [{k}] is not identify's (it reads [identify] only)");
            }
        }
        let cfg: IdentifyConfig = match table.get("identify") {
            Some(v) => {
                // Checked against the defaults' shape first, so that a
                // wrong type or an unknown key is named (identify.iterations).
                let shape = toml::Value::try_from(IdentifyConfig {
                    mass: Some(0.0),
                    ..IdentifyConfig::default()
                })
                .expect("the defaults serialise");
                super::merge::conform(&shape, v.clone(), "identify")
                    .map_err(|e| anyhow!("{origin}: {e}"))?
            }
            .try_into()
            .map_err(|e: toml::de::Error| {
                anyhow!(
                    "{origin}: identify: {}",
                    super::merge::one_line(e.message())
                )
            })?,
            None => IdentifyConfig::default(),
        };
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<()> {
        if let Some(m) = self.mass {
            positive("identify.mass", m)?;
        }
        for (n, v) in [
            ("identify.attitude_window", self.attitude_window),
            ("identify.vertical_window", self.vertical_window),
            ("identify.min_rate", self.min_rate),
            ("identify.min_state_rate", self.min_state_rate),
            ("identify.max_gap", self.max_gap),
            ("identify.airborne", self.airborne),
            ("identify.min_airborne", self.min_airborne),
            ("identify.rate_scale", self.rate_scale),
            ("identify.attitude_scale", self.attitude_scale),
            ("identify.velocity_scale", self.velocity_scale),
        ] {
            positive(n, v)?;
        }
        non_negative("identify.trim", self.trim)?;
        non_negative("identify.warmup", self.warmup)?;
        if self.folds < 2 || self.holdout_fold >= self.folds {
            bail!(
                "identify.folds must be at least 2 and holdout_fold below it, got {} and {}",
                self.folds,
                self.holdout_fold
            );
        }
        if self.particles < 2 || self.iterations == 0 {
            bail!("identify.particles must be at least 2 and identify.iterations at least 1");
        }
        if self.bootstrap > 0 && self.bootstrap < 4 {
            bail!(
                "identify.bootstrap must be 0 (none) or at least 4 refits, got {}",
                self.bootstrap
            );
        }
        let b = &self.bounds;
        range("thrust", b.thrust, 1e-3)?;
        range("inertia", b.inertia, 1e-3)?;
        range("yaw_moment", b.yaw_moment, 1e-3)?;
        range("motor_tau", b.motor_tau, 0.0)?;
        range("drag", b.drag, 0.0)?;
        range("delay", b.delay, 0.0)?;
        non_negative("identify.bounds.gyro_bias", b.gyro_bias)?;
        Ok(())
    }
}
