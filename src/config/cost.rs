//! `[cost]`: the ITAE weights per channel (paper eq. 23) and how a
//! particle's scenario costs aggregate (docs/design.md §11).

use super::non_negative;
use crate::channels::CHANNELS;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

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
    /// A pilot's penalties beside the ITAE (firmware cascades; default off).
    #[serde(default, skip_serializing_if = "Penalties::is_off")]
    pub penalties: Penalties,
}

/// `[cost.penalties]` (docs/design.md §20): what a pilot wants of a flight
/// beside a small ITAE, added to it. Read by the firmware cascades (the
/// saturation is their mixer's cap), refused on the paper's: its cost is
/// eq. 23 alone. Each term only grows as a flight goes on, so pruning stays
/// exact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Penalties {
    /// Weight per m (rad for ψ) of overshoot beyond the allowance, summed
    /// over the axes with a step (default 0: off). An axis's overshoot is
    /// its largest excursion past the new setpoint after its step.
    pub overshoot: f64,
    /// The allowance, a fraction of each axis's |step| (default 0.1).
    pub overshoot_limit: f64,
    /// Weight per second with the mixer saturated: the highest motor over
    /// the top and capped, or one held at its floor (default 0: off).
    pub saturation: f64,
    /// Weight per second with |φ| or |θ| beyond `tilt_limit` (default 0: off).
    pub tilt: f64,
    /// The tilt a pilot allows, rad (default 0.349066 = 20°, the
    /// Crazyflie's rLimit/pLimit: the tilt its position loop may command).
    pub tilt_limit: f64,
    /// Weight per second of rise time, summed over the axes with a step
    /// (default 0: off): the time from the response's 10 % to its 90 %
    /// of the step, as PX4's tuning guide reads a step response.
    #[serde(skip_serializing_if = "is_zero")]
    pub rise_time: f64,
    /// Weight per oscillation, summed over the axes with a step (default
    /// 0: off): each swing of the error past ±overshoot_limit·|step| to
    /// the other side after the first peak (the zero crossings after the
    /// first overshoot, with that band against noise).
    #[serde(skip_serializing_if = "is_zero")]
    pub oscillation: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for Penalties {
    fn default() -> Penalties {
        Penalties {
            overshoot: 0.0,
            overshoot_limit: 0.1,
            saturation: 0.0,
            tilt: 0.0,
            tilt_limit: 20f64.to_radians(),
            rise_time: 0.0,
            oscillation: 0.0,
        }
    }
}

impl Penalties {
    /// Every weight zero.
    pub fn is_off(&self) -> bool {
        self.overshoot == 0.0
            && self.saturation == 0.0
            && self.tilt == 0.0
            && self.rise_time == 0.0
            && self.oscillation == 0.0
    }

    fn validate(&self) -> Result<()> {
        let p = self;
        non_negative("cost.penalties.overshoot", p.overshoot)?;
        non_negative("cost.penalties.overshoot_limit", p.overshoot_limit)?;
        non_negative("cost.penalties.saturation", p.saturation)?;
        non_negative("cost.penalties.tilt", p.tilt)?;
        non_negative("cost.penalties.tilt_limit", p.tilt_limit)?;
        non_negative("cost.penalties.rise_time", p.rise_time)?;
        non_negative("cost.penalties.oscillation", p.oscillation)
    }
}

impl CostConfig {
    /// Weights ≥ 0, at least one positive (the aggregate parses or is refused).
    pub(super) fn validate(&self) -> Result<()> {
        let w = self.weights;
        for (name, v) in CHANNELS.iter().zip(w.as_array()) {
            non_negative(&format!("cost.weights.{name}"), v)?;
        }
        if w.as_array().iter().all(|v| *v == 0.0) {
            bail!("cost.weights: at least one weight must be positive");
        }
        self.penalties.validate()
    }
}
