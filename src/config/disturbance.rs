//! `[wind]` and `[noise]`: what disturbs a flight from outside the plant
//! (docs/design.md §10).

use super::{finite, non_negative, positive};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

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

impl WindConfig {
    /// Finite components, a direction for a gust, at most three sines per axis.
    pub(super) fn validate(&self) -> Result<()> {
        let w = self;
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
        Ok(())
    }
}

impl NoiseConfig {
    /// σ ≥ 0 per channel; a seed the kernel's 32-bit hash takes.
    pub(super) fn validate(&self) -> Result<()> {
        for (name, v) in crate::channels::SENSED.iter().zip(self.sigma.as_array()) {
            non_negative(&format!("noise.sigma.{name}"), v)?;
        }
        if self.seed > u32::MAX as u64 {
            bail!(
                "noise.seed is {}; at most {} (the kernel hashes 32 bits)",
                self.seed,
                u32::MAX
            );
        }
        Ok(())
    }
}
