//! Shader-style f32 elementary functions.
//!
//! WGSL's built-in `exp`, `sin`, `cos` and `tan` differ between drivers (on
//! Mesa's llvmpipe by 1–17 ULP from Rust's libm), so the flight kernel never
//! uses them. These versions use only `+ - * /`, `floor` and bit casts, which
//! are exact on every backend, and are written in the same order in
//! `shaders/flight.wgsl` (keep in sync). Accuracy (tested below): relative
//! error < 5e-7 for exp on [−87, 88], absolute error < 5e-7 for sin/cos on
//! |x| ≤ 60 rad.
//!
//! Forms are canonical on purpose: Mesa rewrites `a*b + a*c` into `a*(b+c)`,
//! folds `(a+1)+2` and cancels `a+b-b`, so no expression here offers it a
//! rewrite (Horner forms, no shared factors, no compensated sums).

/// log2(e), rounded to f32.
pub const LOG2E: f32 = 1.442_695;
/// ln(2) split Cody–Waite style: the high part has trailing zero bits so
/// n·LN2_HI is exact for the n the range needs; LN2_LO carries the rest.
pub const LN2_HI: f32 = 0.693_145_75;
pub const LN2_LO: f32 = 1.428_606_8e-6;
/// 2/π, rounded to f32.
pub const TWO_OVER_PI: f32 = 0.636_619_8;
/// π/2 split the same way (17 significant bits in the high part).
pub const PIO2_HI: f32 = 1.570_785_5;
pub const PIO2_LO: f32 = 1.080_433_4e-5;

use super::lane::Lane;

/// The twin of the shader's opaque identity `o()`: Mesa reassociates inexact
/// add/multiply chains, so the shader passes every partial result of a chain
/// of three or more terms through a select it cannot see through. On the CPU
/// nothing reassociates; `o` is the identity and marks the same places.
#[inline(always)]
pub fn o<L: Lane>(x: L) -> L {
    x
}

/// WGSL's `select(f, t, cond)`.
#[inline(always)]
pub fn select<L: Lane>(f: L, t: L, cond: L::M) -> L {
    L::select(f, t, cond)
}

#[inline(always)]
fn c<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// e^x for f32, from a range reduction x = n·ln2 + r and a degree-7 Taylor
/// polynomial on |r| ≤ ln2/2. The input is clamped to [−87, 88] first, so the
/// result is always finite and positive; a NaN input is taken as 0 (WGSL
/// leaves min/max of NaN to the implementation, docs/design.md §13: the select makes
/// the result defined on every backend).
#[inline(always)]
pub fn exp<L: Lane>(x: L) -> L {
    let x = select(x.max(c(-87.0)).min(c(88.0)), c(0.0), x.is_nan());
    let n = (x * c(LOG2E) + c(0.5)).floor();
    let r = (x - n * c(LN2_HI)) - n * c(LN2_LO);
    let p = c::<L>(1.0)
        + r * (c::<L>(1.0)
            + r * (c::<L>(0.5)
                + r * (c::<L>(0.166_666_67)
                    + r * (c::<L>(0.041_666_668)
                        + r * (c::<L>(0.008_333_334)
                            + r * (c::<L>(0.001_388_889) + r * c(0.000_198_412_7)))))));
    p * L::pow2i(n)
}

/// (sin x, cos x) for f32: x = k·π/2 + r with |r| ≤ π/4, Taylor polynomials
/// for sin r and cos r, and the quadrant k mod 4 picking sign and order.
/// The two-constant reduction is exact in its first product for |k| < 128
/// (|x| < 200 rad), far beyond the angles a flight meets.
#[inline(always)]
pub fn sincos<L: Lane>(x: L) -> (L, L) {
    let k = (x * c(TWO_OVER_PI) + c(0.5)).floor();
    let r = (x - k * c(PIO2_HI)) - k * c(PIO2_LO);
    let r2 = r * r;
    let s = r + r
        * r2
        * (c::<L>(-0.166_666_67)
            + r2 * (c::<L>(0.008_333_334)
                + r2 * (c::<L>(-0.000_198_412_7) + r2 * c(0.000_002_755_732))));
    let co = c::<L>(1.0)
        + r2 * (c::<L>(-0.5)
            + r2 * (c::<L>(0.041_666_668)
                + r2 * (c::<L>(-0.001_388_889)
                    + r2 * (c::<L>(0.000_024_801_587) + r2 * c(-0.000_000_275_573_2)))));
    // The quadrant k mod 4 in float (exact: k·0.25 and the floor are exact)
    // and only then an integer: a float→int conversion of a huge or NaN k
    // is left to the implementation in WGSL (docs/design.md §13); here it never
    // happens (k = ±∞ gives NaN, taken as 0). For |k| < 2³¹ this is the
    // old `(k as i32) & 3`, bit for bit.
    let m = k - o(c::<L>(4.0) * (k * c(0.25)).floor());
    let (q0, q1, q2) = L::quadrant(select(m, c(0.0), m.is_nan()));
    let sin = select(select(select(-co, -s, q2), co, q1), s, q0);
    let cos = select(select(select(s, -co, q2), -s, q1), co, q0);
    (sin, cos)
}

/// √x for x ≥ 0 in f32 from +, −, × and bit casts only (exact on every
/// backend, unlike WGSL's `sqrt`, whose precision is the driver's): a
/// bit-trick seed for 1/√x, three Newton steps, then x·(1/√x). Relative
/// error < 5e-7 on [1e-30, 1e30] (tested); √0 = 0 (below 1e-30, x·1e15).
#[inline(always)]
pub fn sqrt<L: Lane>(x: L) -> L {
    // The seed and the Newton steps on max(x, 1e-30): at x = 0 the seed's
    // square would overflow to ∞ and 0·∞ give NaN; x·y is still exactly 0.
    let xs = x.max(c(1e-30));
    let mut y = L::rsqrt_seed(xs);
    let half_x = o(c::<L>(0.5) * xs);
    for _ in 0..3 {
        y = y * o(c::<L>(1.5) - o(half_x * o(y * y)));
    }
    o(x * y)
}

/// π/2 and π, rounded to f32.
pub const FRAC_PI_2: f32 = std::f32::consts::FRAC_PI_2;
pub const PI: f32 = std::f32::consts::PI;

/// asin x for f32, the input clamped to [−1, 1] (a NaN taken as 0): for
/// |x| ≤ 0.5, x + x·z·P(z) with z = x² (the minimax P of Cephes' asinf);
/// above, π/2 − 2·asin √((1 − |x|)/2) on the same polynomial; the sign of x.
/// Absolute error < 5e-7 (tested).
#[inline(always)]
pub fn asin<L: Lane>(x: L) -> L {
    let x = select(x.max(c(-1.0)).min(c(1.0)), c(0.0), x.is_nan());
    let a = x.abs();
    let big = c::<L>(0.5).lt(a);
    let zb = o(c::<L>(1.0) - a) * c(0.5);
    let z = select(a * a, zb, big);
    let s = select(a, sqrt(zb), big);
    let p = z
        * (c::<L>(0.166_667_52)
            + z * (c::<L>(0.074_953_005)
                + z * (c::<L>(0.045_470_025) + z * (c::<L>(0.024_181_312) + z * c(0.042_163_2)))));
    let r = s + s * p;
    let r = select(r, c::<L>(FRAC_PI_2) - o(r + r), big);
    select(r, -r, x.lt(c(0.0)))
}

/// acos x for f32 on [`asin`], the input clamped to [−1, 1]: π/2 − asin x
/// for |x| ≤ 0.5, 2·asin √((1 − x)/2) above, π − 2·asin √((1 + x)/2)
/// below (Cephes' acosf), so small angles keep their precision.
#[inline(always)]
pub fn acos<L: Lane>(x: L) -> L {
    let x = select(x.max(c(-1.0)).min(c(1.0)), c(0.0), x.is_nan());
    let up = asin(sqrt(o(c::<L>(1.0) - x) * c(0.5)));
    let down = asin(sqrt(o(c::<L>(1.0) + x) * c(0.5)));
    let mid = c::<L>(FRAC_PI_2) - asin(x);
    let r = select(mid, o(up + up), c::<L>(0.5).lt(x));
    select(r, c::<L>(PI) - o(down + down), x.lt(c(-0.5)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asin_and_acos_are_close_to_libm() {
        let mut worst = 0.0f64;
        let mut x = -1.0f32;
        while x <= 1.0 {
            worst = worst.max((asin(x) as f64 - (x as f64).asin()).abs());
            worst = worst.max((acos(x) as f64 - (x as f64).acos()).abs());
            x += 0.000_73;
        }
        assert!(worst < 5e-7, "asin/acos worst absolute error {worst}");
        assert_eq!(acos(1.0f32), 0.0);
        assert_eq!(asin(2.0f32), asin(1.0f32));
        assert_eq!(asin(0.0f32), 0.0);
    }

    #[test]
    fn exp_is_close_to_libm() {
        let mut worst = 0.0f64;
        let mut x = -87.0f32;
        while x < 88.0 {
            let got = exp(x) as f64;
            let want = (x as f64).exp();
            worst = worst.max(((got - want) / want).abs());
            x += 0.0137;
        }
        assert!(worst < 5e-7, "exp worst relative error {worst}");
        assert_eq!(exp(0.0f32), 1.0);
        assert!(exp(-1e30f32) > 0.0 && exp(1e30f32).is_finite());
    }

    #[test]
    fn sincos_is_close_to_libm() {
        let mut worst = 0.0f64;
        let mut x = -60.0f32;
        while x < 60.0 {
            let (s, c) = sincos(x);
            let xd = x as f64;
            worst = worst
                .max((s as f64 - xd.sin()).abs())
                .max((c as f64 - xd.cos()).abs());
            x += 0.00371;
        }
        assert!(worst < 5e-7, "sincos worst absolute error {worst}");
        assert_eq!(sincos(0.0f32), (0.0, 1.0));
    }

    #[test]
    fn sqrt_is_close_to_libm() {
        let mut worst = 0.0f64;
        let mut x = 1e-30f32;
        while x < 1e30 {
            let got = sqrt(x) as f64;
            let want = (x as f64).sqrt();
            worst = worst.max(((got - want) / want).abs());
            x *= 1.0173;
        }
        assert!(worst < 5e-7, "sqrt worst relative error {worst}");
        assert_eq!(sqrt(0.0f32), 0.0);
        assert!(sqrt(1e-35f32).is_finite() && sqrt(1e-35f32) >= 0.0);
        assert!((sqrt(160000.0f32) - 400.0).abs() < 1e-3);
    }
}
