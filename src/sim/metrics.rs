//! Step-response metrics of the paper's Table 6 (docs/design.md §5): overshoot Mp (%),
//! rise time Tr (10 → 90 %), settling time Ts (2 % band), ITAE.

use crate::fsutil::nonfinite;
use serde::{Deserialize, Serialize};

/// Metrics of one channel. The step metrics are `None` where the channel has no
/// step to respond to (a zero or non-step reference) or never reached the level
/// (rise) or the band (settling).
/// Written with non-finite values as `"NaN"`/`"inf"` (`fsutil::nonfinite`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Peak overshoot, % of the step.
    #[serde(serialize_with = "nonfinite::option::serialize")]
    pub overshoot_pct: Option<f64>,
    /// 10 → 90 % rise time, s.
    #[serde(serialize_with = "nonfinite::option::serialize")]
    pub rise_time_s: Option<f64>,
    /// 2 % settling time from the step, s.
    #[serde(serialize_with = "nonfinite::option::serialize")]
    pub settling_time_s: Option<f64>,
    /// ∫ t·|e| dt, s²·(unit of the channel), against the raw reference.
    #[serde(serialize_with = "nonfinite::serialize")]
    pub itae: f64,
}

/// Computes Mp, Tr and Ts of `y(t)` for a step from `y0` to `target` applied at `t0`.
/// Level crossings are interpolated linearly between samples; Ts is measured
/// from `t0` to the last time the response is outside ±2 % of the step.
pub fn step_metrics(t: &[f64], y: &[f64], y0: f64, target: f64, t0: f64, itae: f64) -> StepMetrics {
    let delta = target - y0;
    if delta == 0.0 || t.len() < 2 {
        return StepMetrics {
            overshoot_pct: None,
            rise_time_s: None,
            settling_time_s: None,
            itae,
        };
    }
    let z: Vec<f64> = y.iter().map(|v| (v - y0) / delta).collect();
    let peak = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let overshoot = ((peak - 1.0) * 100.0).max(0.0);
    let crossing = |level: f64| -> Option<f64> {
        (1..z.len())
            .find(|&i| z[i] >= level && t[i] >= t0)
            .map(|i| {
                let (za, zb) = (z[i - 1], z[i]);
                if zb == za || za >= level {
                    t[i]
                } else {
                    t[i - 1] + (level - za) / (zb - za) * (t[i] - t[i - 1])
                }
            })
    };
    let rise = match (crossing(0.1), crossing(0.9)) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let last_out = (0..z.len()).rev().find(|&i| (z[i] - 1.0).abs() > 0.02);
    let settling = match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < z.len() => Some((t[i + 1] - t0).max(0.0)),
        Some(_) => None,
    };
    StepMetrics {
        overshoot_pct: Some(overshoot),
        rise_time_s: rise,
        settling_time_s: settling,
        itae,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A second-order response with known overshoot exp(−ζπ/√(1−ζ²)).
    #[test]
    fn second_order_step_matches_closed_forms() {
        let (zeta, wn) = (0.5f64, 2.0f64);
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let phi = (1.0 - zeta * zeta).sqrt().atan2(zeta);
        let t: Vec<f64> = (0..20001).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - (-zeta * wn * t).exp() / (1.0 - zeta * zeta).sqrt() * (wd * t + phi).sin()
            })
            .collect();
        let m = step_metrics(&t, &y, 0.0, 1.0, 0.0, 0.0);
        let mp = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (m.overshoot_pct.unwrap() - mp).abs() < 1e-3,
            "{m:?} vs {mp}"
        );
        // Rise 10→90 % of this system, solved numerically once: 0.8188 s (±1 ms sampling).
        assert!((m.rise_time_s.unwrap() - 0.8188).abs() < 2e-3, "{m:?}");
        // Last exit from the 2 % band, solved numerically once: 4.038 s.
        let ts = m.settling_time_s.unwrap();
        assert!((ts - 4.039).abs() < 2e-3, "{ts}");
    }

    #[test]
    fn zero_step_has_no_step_metrics_and_unsettled_is_none() {
        let t = [0.0, 1.0, 2.0];
        let m = step_metrics(&t, &[0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 1.5);
        assert_eq!((m.overshoot_pct, m.rise_time_s, m.itae), (None, None, 1.5));
        let m = step_metrics(&t, &[0.0, 0.5, 0.7], 0.0, 1.0, 0.0, 0.0);
        assert_eq!((m.rise_time_s, m.settling_time_s), (None, None));
    }
}
