//! The deployable controller's parameter block and state vector: one flat
//! f32 array each, so that firmware can hold them in static storage, load
//! a new parameter block without recompiling (`qt_load`) and roll back by
//! keeping the old one. The offsets are named once here; the C export
//! writes them as `#define`s from these constants (keep them the only source).

use crate::kernel::anfis_layout::ANFIS_FLOATS;

/// Mode of each channel x, y, z, φ, θ, ψ: 0 = PID, 1 = ANFIS, 2 = ANFIS+I
/// (the kernel's `Mode` values).
pub const MODE: usize = 0;
/// kp, ki, kd per channel (6 × 3; signs as Table 4's, y mirrored).
pub const PID: usize = MODE + 6;
/// Ge, Gd, Gu per family xy, z, att, yaw (4 × 3).
pub const SCALING: usize = PID + 18;
/// Floats of one family's ANFIS: the kernel layout without its pad.
pub const ANFIS_LEN: usize = ANFIS_FLOATS - 1;
/// The four ANFIS (4 × [`ANFIS_LEN`], kernel layout: centres and 1/(2σ²)
/// of e's MFs, then ė's, then p, q, r per rule).
pub const ANFIS: usize = SCALING + 12;
/// N of the derivative filters, rad/s.
pub const N_FILTER: usize = ANFIS + 4 * ANFIS_LEN;
/// τ of the reference prefilter 1/(τs + 1), s (0: none).
pub const PREFILTER_TAU: usize = N_FILTER + 1;
/// Nominal mass, kg (the thrust feed-forward m·g).
pub const MASS: usize = PREFILTER_TAU + 1;
/// Gravitational acceleration, m/s².
pub const GRAVITY: usize = MASS + 1;
/// The mixing inverse Ma⁻¹: 1/(4k) (1/(N·s²)), 1/(2kl), 1/(4d) (1/(N·m·s²)).
pub const INV_4K: usize = GRAVITY + 1;
pub const INV_2KL: usize = INV_4K + 1;
pub const INV_4D: usize = INV_2KL + 1;
/// ω_max², rad²/s².
pub const OMEGA_MAX_SQ: usize = INV_4D + 1;
/// Length of the parameter block.
pub const PARAMS_LEN: usize = OMEGA_MAX_SQ + 1;

/// State: the prefiltered references x, y, z (m), ψ (rad).
pub const S_REF: usize = 0;
/// Derivative-filter states per channel (z's unused: its D signal is −ż).
pub const S_FILT: usize = S_REF + 4;
/// Integrals ∫e dt per channel.
pub const S_INTEG: usize = S_FILT + 6;
/// 0 until the first step has set the prefilters to the measured pose.
pub const S_STARTED: usize = S_INTEG + 6;
/// Length of the state vector.
pub const STATE_LEN: usize = S_STARTED + 1;

/// Version of the parameter layout, carried by the JSON file and checked by
/// `qt_load`: bump it whenever an offset above changes.
pub const LAYOUT_VERSION: u32 = 1;

/// FNV-1a (32 bit) over the parameters' f32 bit patterns, little-endian:
/// what the JSON file carries and `qt_load` recomputes.
pub fn checksum(params: &[f32]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for v in params {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u32;
            h = h.wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// Every offset the C header defines, by name (in layout order).
pub const NAMED: [(&str, usize); 14] = [
    ("MODE", MODE),
    ("PID", PID),
    ("SCALING", SCALING),
    ("ANFIS", ANFIS),
    ("N_FILTER", N_FILTER),
    ("PREFILTER_TAU", PREFILTER_TAU),
    ("MASS", MASS),
    ("GRAVITY", GRAVITY),
    ("INV_4K", INV_4K),
    ("INV_2KL", INV_2KL),
    ("INV_4D", INV_4D),
    ("OMEGA_MAX_SQ", OMEGA_MAX_SQ),
    ("ANFIS_LEN", ANFIS_LEN),
    ("PARAMS_LEN", PARAMS_LEN),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checksum_sees_every_bit() {
        let a = [1.0f32, 2.0, -0.0];
        let mut b = a;
        b[2] = 0.0;
        assert_ne!(checksum(&a), checksum(&b));
        assert_eq!(checksum(&[]), 0x811c_9dc5);
        assert_eq!(PARAMS_LEN, 200);
        assert_eq!(STATE_LEN, 17);
    }
}
