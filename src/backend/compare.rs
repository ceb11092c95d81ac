//! How far two backends' results are apart: bit-identical flights, ULP and
//! relative distances, divergence flags — and the random swarm `verify`
//! flies (extreme and diverging gains included).

use crate::kernel::flight::{FlightState, Status};
use crate::kernel::params::Gains;
use serde::Serialize;

/// How two backends' results compare.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub particles: usize,
    pub scenarios: usize,
    /// Pairs whose whole final state (state, integrators, ITAE, step, status, cost) is bit-identical.
    pub bit_identical: usize,
    pub pairs: usize,
    /// Largest distance in units in the last place over every float of every pair (NaN = NaN).
    pub max_ulp: u64,
    pub max_rel_diff: f64,
    /// Every pair diverged on both or on neither, at the same step.
    pub divergence_agree: bool,
    /// Pairs whose status or divergence step differ.
    pub divergence_disagree: usize,
    pub diverged: usize,
    /// Largest relative difference of the cost among pairs that finished on
    /// both sides: the tolerance a non-exact kernel achieves.
    pub max_cost_rel_diff_finished: f64,
}

/// The swarm verify flies: uniform in the tuning box, plus every 10th particle
/// pushed to extremes (the box corners, tiny and far-outside gains) so that
/// saturations and diverging flights are compared too.
pub fn random_swarm(n: usize, seed: u64, lo: f64, hi: f64) -> Vec<Gains> {
    (0..n)
        .map(|i| {
            std::array::from_fn(|d| {
                let u = crate::rng::uniform(seed, 77, 0, i as u64, d as u64);
                let v = match i % 10 {
                    3 => {
                        if u < 0.5 {
                            lo
                        } else {
                            hi
                        }
                    }
                    7 => 0.01 + 30.0 * u,
                    _ => lo + u * (hi - lo),
                };
                v as f32
            })
        })
        .collect()
}

/// Words of a [`FlightState`] that hold integers (step, status,
/// diverged_at), skipped by the float distances.
const INTEGER_WORDS: std::ops::Range<usize> = {
    let first = std::mem::offset_of!(FlightState, step) / 4;
    first..first + 3
};
const _: () = assert!(std::mem::offset_of!(FlightState, diverged_at) / 4 == INTEGER_WORDS.end - 1);

fn ordered(x: f32) -> i64 {
    let b = x.to_bits() as i32 as i64;
    if b < 0 {
        i32::MIN as i64 - b
    } else {
        b
    }
}

/// Units in the last place between two floats (0 if both NaN).
pub fn ulp_distance(a: f32, b: f32) -> u64 {
    if a.is_nan() && b.is_nan() {
        return 0;
    }
    if a.is_nan() || b.is_nan() {
        return u64::MAX;
    }
    (ordered(a) - ordered(b)).unsigned_abs()
}

/// Compares two result sets pair by pair.
pub fn compare(
    a: &[FlightState],
    b: &[FlightState],
    particles: usize,
    scenarios: usize,
) -> Comparison {
    let mut c = Comparison {
        particles,
        scenarios,
        bit_identical: 0,
        pairs: a.len(),
        max_ulp: 0,
        max_rel_diff: 0.0,
        divergence_agree: a.len() == b.len(),
        divergence_disagree: 0,
        diverged: 0,
        max_cost_rel_diff_finished: 0.0,
    };
    for (x, y) in a.iter().zip(b) {
        if bytemuck::bytes_of(x) == bytemuck::bytes_of(y) {
            c.bit_identical += 1;
        }
        if x.status == Status::Diverged {
            c.diverged += 1;
        }
        if x.status != y.status || (x.status == Status::Diverged && x.diverged_at != y.diverged_at)
        {
            c.divergence_agree = false;
            c.divergence_disagree += 1;
        }
        if x.status == Status::Finished && y.status == Status::Finished && x.cost != y.cost {
            let rel = ((x.cost - y.cost).abs() / x.cost.abs().max(y.cost.abs())) as f64;
            c.max_cost_rel_diff_finished = c.max_cost_rel_diff_finished.max(rel);
        }
        let fx: &[f32] = bytemuck::cast_slice(bytemuck::bytes_of(x));
        let fy: &[f32] = bytemuck::cast_slice(bytemuck::bytes_of(y));
        for (i, (&u, &v)) in fx.iter().zip(fy).enumerate() {
            if INTEGER_WORDS.contains(&i) {
                continue;
            }
            c.max_ulp = c.max_ulp.max(ulp_distance(u, v));
            if u.is_finite() && v.is_finite() && u != v {
                let rel = ((u - v).abs() / u.abs().max(v.abs())) as f64;
                c.max_rel_diff = c.max_rel_diff.max(rel);
            }
        }
    }
    c
}
