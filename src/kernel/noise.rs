//! Sensor noise (docs/design.md §10): Irwin–Hall samples from a counter-based 32-bit
//! integer hash, built from wrapping `*`, `^` and `>>` only, so the CPU and
//! every GPU compute the same bits. Twin of `noise_hash`/`irwin_hall` in
//! shaders/flight.wgsl (keep in sync). The noise depends on (seed, step,
//! channel) only: every particle of a scenario sees the same noise (common
//! random numbers — comparisons between particles are not blurred by it).

use super::fmath::o;
use super::lane::{c, Lane};

/// Measured channels, in `FlightParams::noise_sigma` order.
pub use crate::channels::SENSED as NOISE_CHANNELS;

/// A 32-bit mixer with full avalanche (Wellons' "lowbias32").
#[inline(always)]
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// The hash of the counter (seed, step, channel, i).
#[inline(always)]
pub fn noise_hash(seed: u32, step: u32, channel: u32, i: u32) -> u32 {
    let h = hash32(seed ^ 0x9e37_79b9);
    let h = hash32(h ^ step);
    hash32(h ^ channel.wrapping_mul(4).wrapping_add(i))
}

/// 2⁻²⁴.
pub const TWO_M24: f32 = 1.0 / 16_777_216.0;
/// √3, rounded to f32: scales the sum of four uniforms to unit variance.
pub const SQRT3: f32 = 1.732_050_8;

/// A unit-variance, zero-mean Irwin–Hall sample (u₁+u₂+u₃+u₄ − 2)·√3 with
/// uᵢ = (hᵢ >> 8)·2⁻²⁴ ∈ [0, 1), bounded by ±2√3. The four 24-bit integers
/// are summed exactly (in u32) and converted to f32 once: summing the uᵢ in
/// float lets Mesa factor the shared 2⁻²⁴ out of the sum, which rounds
/// differently (found by `tests/gpu.rs`).
#[inline(always)]
pub fn irwin_hall(seed: u32, step: u32, channel: u32) -> f32 {
    let sum = (noise_hash(seed, step, channel, 0) >> 8)
        + (noise_hash(seed, step, channel, 1) >> 8)
        + (noise_hash(seed, step, channel, 2) >> 8)
        + (noise_hash(seed, step, channel, 3) >> 8);
    o(o(o((sum as f32) * TWO_M24) - 2.0) * SQRT3)
}

/// What a sensor reads of `v` on `channel` at `step`: v + σ·n, n the
/// scenario's Irwin–Hall sample (the same for every lane).
#[inline(always)]
pub fn noisy<L: Lane>(v: L, sigma: f32, seed: u32, step: u32, channel: u32) -> L {
    o(v + c::<L>(o(sigma * irwin_hall(seed, step, channel))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn irwin_hall_has_zero_mean_unit_variance_and_bounds() {
        let n = 200_000u32;
        let (mut sum, mut sq) = (0.0f64, 0.0f64);
        for k in 0..n {
            let v = irwin_hall(7, k, 3) as f64;
            assert!(v.abs() <= 2.0 * 3f64.sqrt() + 1e-6);
            sum += v;
            sq += v * v;
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        // Channels and seeds are independent streams.
        assert_ne!(irwin_hall(7, 5, 3), irwin_hall(7, 5, 4));
        assert_ne!(irwin_hall(7, 5, 3), irwin_hall(8, 5, 3));
    }
}

/// What a firmware cascade measures of vx, vy, p, q or r (`i` 0–4): the
/// true value plus σ·n on noise channels 7–11 (after `flight::sense`'s
/// 0–6) when the scenario has noise.
#[inline(always)]
pub fn motion<L: Lane>(fp: &crate::kernel::params::FlightParams, i: usize, v: L, k: u32) -> L {
    if fp.noise == 0 {
        return v;
    }
    noisy(v, fp.noise_motion[i], fp.noise_seed, k, 7 + i as u32)
}
