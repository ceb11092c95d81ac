//! The references a flight tracks and their exact step increments (the
//! error-coordinate kernel, docs/design.md §8). Shader section: `reference`.

use super::fmath::{o, select, sincos};
use super::params::FlightParams;

/// Raw reference of axis `i` (x, y, z, ψ) at time t (s).
#[inline(always)]
pub fn reference(fp: &FlightParams, i: usize, t: f32) -> f32 {
    let axis = &fp.reference[i];
    let stepped = select(0.0, 1.0, t >= axis[2]);
    let ramp = (t - axis[4]).max(0.0);
    let (sine, _) = sincos(axis[6] * t + axis[7]);
    o(o(axis[0] + axis[1] * stepped) + axis[3] * ramp) + axis[5] * sine
}

/// Exact increment r(t₁) − r(t₀) of axis `i` over step k (t₀ = k·dt,
/// t₁ = (k+1)·dt), computed without cancellation: the step's jump, the ramp's
/// slope·dt (or its part after ramp_at), and the sine's 2a·sin(ωdt/2)·cos(ω·t_mid + φ).
#[inline(always)]
pub fn reference_increment(fp: &FlightParams, i: usize, k: u32) -> f32 {
    let axis = &fp.reference[i];
    let t0 = o((k as f32) * fp.dt);
    let t1 = o(((k + 1) as f32) * fp.dt);
    let jump = axis[1] * (select(0.0, 1.0, t1 >= axis[2]) - select(0.0, 1.0, t0 >= axis[2]));
    let ramp = select(
        select(0.0, axis[3] * (t1 - axis[4]), t1 > axis[4]),
        axis[3] * fp.dt,
        t0 >= axis[4],
    );
    let t_mid = o(((k as f32) + 0.5) * fp.dt);
    let (_, cosine) = sincos(axis[6] * t_mid + axis[7]);
    o(jump + ramp) + axis[8] * cosine
}
