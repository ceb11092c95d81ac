//! The kernel's ANFIS: Gaussian memberships in the log domain and the
//! nine-rule first-order Sugeno output. Shader section: `anfis`.

use super::anfis_layout::{AnfisBlock, CONSEQUENTS, DE_CENTRES, DE_WIDTHS, E_CENTRES, E_WIDTHS};
use super::fmath::{exp, o};
use super::lane::c;
use super::lane::Lane;

/// Normalised membership values of one input's 3 Gaussian MFs, in the log
/// domain: exp(lᵢ − max l), so the largest is exactly 1 and far-out inputs
/// stay finite. `k(i)` is coefficient i of the block; the centres and widths
/// (1/(2σ²)) start at `centres` and `widths`.
#[inline(always)]
pub(crate) fn memberships<L: Lane>(
    x: L,
    k: &impl Fn(usize) -> L,
    centres: usize,
    widths: usize,
) -> [L; 3] {
    let d0 = x - k(centres);
    let d1 = x - k(centres + 1);
    let d2 = x - k(centres + 2);
    let l0 = -(o(d0 * d0) * k(widths));
    let l1 = -(o(d1 * d1) * k(widths + 1));
    let l2 = -(o(d2 * d2) * k(widths + 2));
    let m = l0.max(l1).max(l2);
    [exp(l0 - m), exp(l1 - m), exp(l2 - m)]
}

/// A 2-input, 3×3-rule first-order Sugeno ANFIS (kernel layout, see `anfis_layout`).
/// Weighted average Σ wᵢⱼ fᵢⱼ / Σ wᵢⱼ with wᵢⱼ = μᵢ(e)·νⱼ(ė), factored by rows.
#[inline(always)]
pub fn anfis<L: Lane>(block: &AnfisBlock, e: L, de: L) -> L {
    anfis_of(&|i| c::<L>(block[i]), e, de)
}

/// [`anfis`] with coefficient i of the block given by `k(i)` (the same in
/// every lane, or one particle's per lane).
#[inline(always)]
pub(crate) fn anfis_of<L: Lane>(k: &impl Fn(usize) -> L, e: L, de: L) -> L {
    let mu = memberships(e, k, E_CENTRES, E_WIDTHS);
    let nu = memberships(de, k, DE_CENTRES, DE_WIDTHS);
    // Rule r's consequent p·e + q·ė + r.
    let rule = |r: usize| {
        let at = CONSEQUENTS + 3 * r;
        o(k(at) * e + k(at + 1) * de) + k(at + 2)
    };
    let row0 = o(o(nu[0] * rule(0) + nu[1] * rule(1)) + nu[2] * rule(2));
    let row1 = o(o(nu[0] * rule(3) + nu[1] * rule(4)) + nu[2] * rule(5));
    let row2 = o(o(nu[0] * rule(6) + nu[1] * rule(7)) + nu[2] * rule(8));
    let num = o(o(mu[0] * row0 + mu[1] * row1) + mu[2] * row2);
    let den = o(o(mu[0] + mu[1]) + mu[2]) * o(o(nu[0] + nu[1]) + nu[2]);
    num / den
}
