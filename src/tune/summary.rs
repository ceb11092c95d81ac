//! Summaries every report shares: the payload test of one flight and the
//! tuned scaling gains, as results.json and beyond.json write them.

use crate::channels::FAMILIES;
use crate::fsutil::nonfinite;
use crate::kernel::params::Gains;
use crate::sim::record::Recorded;
use serde::Serialize;
use std::collections::BTreeMap;

/// Payload rejection of one z response.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PayloadSummary {
    /// ITAE of z over the whole flight, s²·m.
    #[serde(serialize_with = "nonfinite::serialize")]
    pub itae_z: f64,
    /// Largest |z − z_ref| from the payload on, m.
    #[serde(serialize_with = "nonfinite::serialize")]
    pub max_dev_after_payload_m: f64,
    /// z − z_ref at the last step, m.
    #[serde(serialize_with = "nonfinite::serialize")]
    pub final_error_m: f64,
    /// The flight's weighted ITAE (or penalty).
    #[serde(serialize_with = "nonfinite::f32::serialize")]
    pub cost: f32,
}

impl PayloadSummary {
    pub fn of(f: &Recorded, at: f64) -> PayloadSummary {
        let z_error = |s: &crate::kernel::flight::Sample| s.state[2] - s.raw[2];
        let max_dev = f
            .samples
            .iter()
            .filter(|s| s.t as f64 >= at)
            .map(|s| z_error(s).abs() as f64)
            .fold(0.0, f64::max);
        PayloadSummary {
            itae_z: f.itae()[2],
            max_dev_after_payload_m: max_dev,
            final_error_m: f.samples.last().map(|s| z_error(s) as f64).unwrap_or(0.0),
            cost: f.last.cost,
        }
    }
}

/// Tuned (Ge, Gd, Gu) of one family.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TunedGains {
    pub ge: f32,
    pub gd: f32,
    pub gu: f32,
}

/// Family name → its (Ge, Gd, Gu).
pub fn tuned_gains(g: &Gains) -> BTreeMap<&'static str, TunedGains> {
    gains_by_family(g)
        .into_iter()
        .map(|(fam, g)| {
            (
                fam,
                TunedGains {
                    ge: g[0],
                    gd: g[1],
                    gu: g[2],
                },
            )
        })
        .collect()
}

/// Family names with their tuned (Ge, Gd, Gu).
pub fn gains_by_family(g: &Gains) -> Vec<(&'static str, [f32; 3])> {
    FAMILIES
        .iter()
        .enumerate()
        .map(|(f, n)| (*n, [g[3 * f], g[3 * f + 1], g[3 * f + 2]]))
        .collect()
}

/// A cost for table.md: 4 decimals, or "diverged" at the penalty.
pub fn sci(v: f64) -> String {
    if v >= crate::kernel::params::PENALTY as f64 {
        "diverged".into()
    } else {
        format!("{v:.4}")
    }
}
