//! The number type the flight kernel is written over: `f32` (the reference,
//! one flight) or [`F32x8`] (eight flights in lockstep, for the CPU's vector
//! units). Every operation is lane-wise IEEE f32 — Rust never fuses or
//! reassociates — so lane i of an `F32x8` flight has exactly the bits of the
//! same flight flown with `f32`. Branches become lane-wise selects, as WGSL's
//! `select`.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// `std::array::from_fn`, always inlined: the kernel's hot loops call it
/// from inside the AVX2/AVX-512 entry points, where a call to the library's
/// out-of-line copy (compiled without those features) cost about 5 % of a
/// CPU flight (measured with perf). Same values, same order.
#[inline(always)]
pub fn each<T: Copy, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut a = [f(0); N];
    for (i, v) in a.iter_mut().enumerate().skip(1) {
        *v = f(i);
    }
    a
}

/// `array.map(f)`, always inlined (see [`each`]).
#[inline(always)]
pub fn each_of<T: Copy, U: Copy, const N: usize>(a: [T; N], mut f: impl FnMut(T) -> U) -> [U; N] {
    each(|i| f(a[i]))
}

pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    fn splat(b: bool) -> Self;
    fn any(self) -> bool;
    fn lane(self, i: usize) -> bool;
}

pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type M: Mask;
    const WIDTH: usize;
    fn splat(v: f32) -> Self;
    fn lane(self, i: usize) -> f32;
    fn from_fn(f: impl FnMut(usize) -> f32) -> Self;
    /// Rust's `f32::min` / `max` lane-wise (a NaN operand yields the other).
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn floor(self) -> Self;
    fn lt(self, o: Self) -> Self::M;
    fn le(self, o: Self) -> Self::M;
    fn ge(self, o: Self) -> Self::M;
    /// WGSL's `select(f, t, cond)`.
    fn select(f: Self, t: Self, cond: Self::M) -> Self;
    /// NaN or ±∞, on the bits.
    fn non_finite(self) -> Self::M;
    /// NaN, on the bits (±∞ is not).
    fn is_nan(self) -> Self::M;
    /// 2ⁿ for integral n in [−126, 127], built from the exponent bits.
    fn pow2i(n: Self) -> Self;
    /// Masks of q = n as i32 being 0, 1 and 2, for n in {0, 1, 2, 3}.
    fn quadrant(n: Self) -> (Self::M, Self::M, Self::M);
    /// The bit-trick seed of 1/√x: from_bits(0x5f3759df − (bits(x) >> 1)).
    fn rsqrt_seed(x: Self) -> Self;
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
}

impl Lane for f32 {
    type M = bool;
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f32 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        f(0)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f32::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f32::max(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        f32::floor(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn select(f: Self, t: Self, cond: bool) -> Self {
        if cond {
            t
        } else {
            f
        }
    }
    #[inline(always)]
    fn non_finite(self) -> bool {
        (self.to_bits() & 0x7f80_0000) == 0x7f80_0000
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        (self.to_bits() & 0x7fff_ffff) > 0x7f80_0000
    }
    #[inline(always)]
    fn pow2i(n: Self) -> Self {
        f32::from_bits(((n as i32 + 127) as u32) << 23)
    }
    #[inline(always)]
    fn quadrant(n: Self) -> (bool, bool, bool) {
        let q = (n as i32) & 3;
        (q == 0, q == 1, q == 2)
    }
    #[inline(always)]
    fn rsqrt_seed(x: Self) -> Self {
        f32::from_bits(0x5f37_59df_u32.wrapping_sub(x.to_bits() >> 1))
    }
}

/// N lanes' mask: all-ones or all-zeros words, so selects are bit blends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MaskN<const N: usize>(pub [u32; N]);

/// Eight lanes' mask (AVX2's width).
pub type Mask8 = MaskN<8>;
/// Sixteen lanes' mask (AVX-512's width).
pub type Mask16 = MaskN<16>;

#[inline(always)]
fn word(b: bool) -> u32 {
    if b {
        !0
    } else {
        0
    }
}

impl<const N: usize> BitAnd for MaskN<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        MaskN(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }
}

impl<const N: usize> BitOr for MaskN<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        MaskN(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }
}

impl<const N: usize> Not for MaskN<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        MaskN(self.0.map(|b| !b))
    }
}

impl<const N: usize> Mask for MaskN<N> {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        MaskN([word(b); N])
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, b| a | b) != 0
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

/// f32 lanes as plain arrays that LLVM keeps in vector registers: one
/// type per width (its alignment is the register's), the same code for each.
macro_rules! lanes {
    ($name:ident, $n:literal, $align:literal, $doc:literal) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[repr(C, align($align))]
        pub struct $name(pub [f32; $n]);

        impl Add for $name {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| self.0[i] + o.0[i]))
            }
        }

        impl Sub for $name {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| self.0[i] - o.0[i]))
            }
        }

        impl Mul for $name {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| self.0[i] * o.0[i]))
            }
        }

        impl Div for $name {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| self.0[i] / o.0[i]))
            }
        }

        impl Neg for $name {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                $name(self.0.map(|v| -v))
            }
        }

        impl Lane for $name {
            type M = MaskN<$n>;
            const WIDTH: usize = $n;
            #[inline(always)]
            fn splat(v: f32) -> Self {
                $name([v; $n])
            }
            #[inline(always)]
            fn lane(self, i: usize) -> f32 {
                self.0[i]
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> f32) -> Self {
                $name(std::array::from_fn(f))
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| f32::min(self.0[i], o.0[i])))
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                $name(std::array::from_fn(|i| f32::max(self.0[i], o.0[i])))
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $name(self.0.map(f32::abs))
            }
            #[inline(always)]
            fn floor(self) -> Self {
                $name(self.0.map(f32::floor))
            }
            #[inline(always)]
            fn lt(self, o: Self) -> MaskN<$n> {
                MaskN(std::array::from_fn(|i| word(self.0[i] < o.0[i])))
            }
            #[inline(always)]
            fn le(self, o: Self) -> MaskN<$n> {
                MaskN(std::array::from_fn(|i| word(self.0[i] <= o.0[i])))
            }
            #[inline(always)]
            fn ge(self, o: Self) -> MaskN<$n> {
                MaskN(std::array::from_fn(|i| word(self.0[i] >= o.0[i])))
            }
            #[inline(always)]
            fn select(f: Self, t: Self, cond: MaskN<$n>) -> Self {
                $name(std::array::from_fn(|i| {
                    f32::from_bits((t.0[i].to_bits() & cond.0[i]) | (f.0[i].to_bits() & !cond.0[i]))
                }))
            }
            #[inline(always)]
            fn non_finite(self) -> MaskN<$n> {
                MaskN(
                    self.0
                        .map(|v| word((v.to_bits() & 0x7f80_0000) == 0x7f80_0000)),
                )
            }
            #[inline(always)]
            fn is_nan(self) -> MaskN<$n> {
                MaskN(self.0.map(|v| word(v.is_nan())))
            }
            #[inline(always)]
            fn pow2i(n: Self) -> Self {
                // No float→int conversion: Rust's saturating `as i32` does not
                // vectorise (two compares and two cmovs per lane, a fifth of
                // a CPU flight, measured with perf). n + 127 ∈ [1, 254] is
                // integral, so adding 2²³ leaves it exactly in the low
                // mantissa bits: the same bits as the scalar reference's
                // cast for every n in the documented range (tested).
                $name(n.0.map(|v| {
                    f32::from_bits((((v + 127.0) + 8_388_608.0).to_bits() & 0x7f_ffff) << 23)
                }))
            }
            #[inline(always)]
            fn quadrant(n: Self) -> (MaskN<$n>, MaskN<$n>, MaskN<$n>) {
                // n ∈ {0, 1, 2, 3} exactly (sincos makes it so), where
                // `(n as i32) & 3 == q` is `n == q`: float compares vectorise.
                (
                    MaskN(n.0.map(|v| word(v == 0.0))),
                    MaskN(n.0.map(|v| word(v == 1.0))),
                    MaskN(n.0.map(|v| word(v == 2.0))),
                )
            }
            #[inline(always)]
            fn rsqrt_seed(x: Self) -> Self {
                $name(x.0.map(f32::rsqrt_seed))
            }
        }
    };
}

lanes!(F32x8, 8, 32, "Eight f32 lanes: one AVX2 register.");

/// An f32 lane that counts its operations (one flight), to state the
/// floating-point work of a particle-step (`quadtune bench` prints it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Counted(pub f32);

thread_local! {
    /// add/sub, mul, div, other (min, max, abs, floor, compare, select, bit tricks).
    static OPS: std::cell::Cell<[u64; 4]> = const { std::cell::Cell::new([0; 4]) };
}

#[inline(always)]
fn count(kind: usize) {
    OPS.with(|c| {
        let mut v = c.get();
        v[kind] += 1;
        c.set(v);
    });
}

/// Operation counts since the last [`reset_counts`]: add/sub, mul, div, other.
pub fn op_counts() -> [u64; 4] {
    OPS.with(|c| c.get())
}

pub fn reset_counts() {
    OPS.with(|c| c.set([0; 4]));
}

macro_rules! counted_op {
    ($tr:ident, $f:ident, $op:tt, $k:expr) => {
        impl $tr for Counted {
            type Output = Counted;
            #[inline(always)]
            fn $f(self, o: Counted) -> Counted {
                count($k);
                Counted(self.0 $op o.0)
            }
        }
    };
}
counted_op!(Add, add, +, 0);
counted_op!(Sub, sub, -, 0);
counted_op!(Mul, mul, *, 1);
counted_op!(Div, div, /, 2);

impl Neg for Counted {
    type Output = Counted;
    fn neg(self) -> Counted {
        Counted(-self.0)
    }
}

impl Lane for Counted {
    type M = bool;
    const WIDTH: usize = 1;
    fn splat(v: f32) -> Self {
        Counted(v)
    }
    fn lane(self, _: usize) -> f32 {
        self.0
    }
    fn from_fn(mut f: impl FnMut(usize) -> f32) -> Self {
        Counted(f(0))
    }
    fn min(self, o: Self) -> Self {
        count(3);
        Counted(self.0.min(o.0))
    }
    fn max(self, o: Self) -> Self {
        count(3);
        Counted(self.0.max(o.0))
    }
    fn abs(self) -> Self {
        count(3);
        Counted(self.0.abs())
    }
    fn floor(self) -> Self {
        count(3);
        Counted(self.0.floor())
    }
    fn lt(self, o: Self) -> bool {
        count(3);
        self.0 < o.0
    }
    fn le(self, o: Self) -> bool {
        count(3);
        self.0 <= o.0
    }
    fn ge(self, o: Self) -> bool {
        count(3);
        self.0 >= o.0
    }
    fn select(f: Self, t: Self, cond: bool) -> Self {
        count(3);
        if cond {
            t
        } else {
            f
        }
    }
    fn non_finite(self) -> bool {
        count(3);
        self.0.non_finite()
    }
    fn is_nan(self) -> bool {
        count(3);
        f32::is_nan(self.0)
    }
    fn pow2i(n: Self) -> Self {
        count(3);
        Counted(f32::pow2i(n.0))
    }
    fn quadrant(n: Self) -> (bool, bool, bool) {
        count(3);
        f32::quadrant(n.0)
    }
    fn rsqrt_seed(x: Self) -> Self {
        count(3);
        Counted(f32::rsqrt_seed(x.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector lanes' conversion-free pow2i and quadrant give the scalar
    /// reference's bits on every input the kernel can hand them, each lane
    /// holding a different input and every lane read (a lane mixed up with
    /// its neighbour, or one lane computed for all, fails).
    fn agrees<L: Lane>() {
        for n0 in (-126..=127).step_by(L::WIDTH) {
            let n = |i: usize| (n0 + i as i32).min(127);
            let v = L::pow2i(L::from_fn(|i| n(i) as f32));
            for i in 0..L::WIDTH {
                let want = f32::pow2i(n(i) as f32).to_bits();
                assert_eq!(v.lane(i).to_bits(), want, "pow2i({}) in lane {i}", n(i));
            }
        }
        let ms = [0.0f32, -0.0, 1.0, 2.0, 3.0];
        // Every rotation of the inputs over the lanes.
        for r in 0..ms.len() {
            let m = |i: usize| ms[(i + r) % ms.len()];
            let (a, b, c) = L::quadrant(L::from_fn(m));
            for i in 0..L::WIDTH {
                let want = f32::quadrant(m(i));
                assert_eq!(
                    (a.lane(i), b.lane(i), c.lane(i)),
                    want,
                    "quadrant({}) in lane {i}",
                    m(i)
                );
            }
        }
    }

    #[test]
    fn vector_lanes_match_the_scalar_bit_tricks() {
        agrees::<F32x8>();
    }
}

/// A kernel constant as a lane (every lane the same value).
#[inline(always)]
pub(crate) fn c<L: Lane>(v: f32) -> L {
    L::splat(v)
}
