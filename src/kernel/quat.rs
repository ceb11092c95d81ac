//! Quaternions and 3-vectors over lanes, as PX4's matrix library computes
//! them (src/lib/matrix/matrix/Quaternion.hpp: Hamilton product, w first,
//! `inversed()` as the conjugate over the squared norm, `canonical()` by
//! the first component larger than FLT_EPSILON). Shader section: `quat`
//! (shaders/flight.wgsl). A product with a known zero (a pure quaternion,
//! a yaw-only one) is written out without it, so no compiler can fold a
//! 0·x the other side computes.

use super::fmath::{o, select, sincos, sqrt};
use super::lane::{c, each, Lane, Mask};
use super::px4_layout::FLT_EPSILON;

/// w, x, y, z.
pub type Quat<L> = [L; 4];
pub type Vec3<L> = [L; 3];

#[inline(always)]
pub fn dot3<L: Lane>(a: &Vec3<L>, b: &Vec3<L>) -> L {
    o(a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
}

#[inline(always)]
pub fn cross<L: Lane>(a: &Vec3<L>, b: &Vec3<L>) -> Vec3<L> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// v / |v| (matrix's `normalized()`).
#[inline(always)]
pub fn normalized3<L: Lane>(v: &Vec3<L>) -> Vec3<L> {
    let n = sqrt(dot3(v, v));
    each(|i| v[i] / n)
}

/// The Hamilton product a·b.
#[inline(always)]
pub fn mul<L: Lane>(a: &Quat<L>, b: &Quat<L>) -> Quat<L> {
    [
        o(o(a[0] * b[0] - a[1] * b[1]) - a[2] * b[2]) - a[3] * b[3],
        o(o(a[0] * b[1] + a[1] * b[0]) + a[2] * b[3]) - a[3] * b[2],
        o(o(a[0] * b[2] - a[1] * b[3]) + a[2] * b[0]) + a[3] * b[1],
        o(o(a[0] * b[3] + a[1] * b[2]) - a[2] * b[1]) + a[3] * b[0],
    ]
}

/// a·(0, v): the product with a pure quaternion.
#[inline(always)]
fn mul_pure<L: Lane>(a: &Quat<L>, v: &Vec3<L>) -> Quat<L> {
    [
        o(-(a[1] * v[0]) - a[2] * v[1]) - a[3] * v[2],
        o(a[0] * v[0] + a[2] * v[2]) - a[3] * v[1],
        o(a[0] * v[1] - a[1] * v[2]) + a[3] * v[0],
        o(a[0] * v[2] + a[1] * v[1]) - a[2] * v[0],
    ]
}

/// (0, v)·b, its imaginary part (the real part is not needed).
#[inline(always)]
fn pure_mul<L: Lane>(v: &Vec3<L>, b: &Quat<L>) -> Quat<L> {
    [
        o(-(v[0] * b[1]) - v[1] * b[2]) - v[2] * b[3],
        o(v[0] * b[0] + v[1] * b[3]) - v[2] * b[2],
        o(v[1] * b[0] - v[0] * b[3]) + v[2] * b[1],
        o(v[0] * b[2] - v[1] * b[1]) + v[2] * b[0],
    ]
}

/// a·(w, 0, 0, z): the product with a rotation about z.
#[inline(always)]
pub fn mul_yaw<L: Lane>(a: &Quat<L>, w: L, z: L) -> Quat<L> {
    [
        a[0] * w - a[3] * z,
        a[1] * w + a[2] * z,
        a[2] * w - a[1] * z,
        a[0] * z + a[3] * w,
    ]
}

#[inline(always)]
pub fn norm_sq<L: Lane>(q: &Quat<L>) -> L {
    o(o(q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3]
}

/// `inversed()`: the conjugate over the squared norm.
#[inline(always)]
pub fn inversed<L: Lane>(q: &Quat<L>) -> Quat<L> {
    let n = norm_sq(q);
    [q[0] / n, -q[1] / n, -q[2] / n, -q[3] / n]
}

/// `normalize()`: q / |q|.
#[inline(always)]
pub fn normalized<L: Lane>(q: &Quat<L>) -> Quat<L> {
    let n = sqrt(norm_sq(q));
    each(|i| q[i] / n)
}

/// `canonical()`: q or −q, whichever has its first component larger than
/// FLT_EPSILON in magnitude positive.
#[inline(always)]
pub fn canonical<L: Lane>(q: &Quat<L>) -> Quat<L> {
    let eps = c::<L>(FLT_EPSILON);
    // From the last component to the first: the first that decides wins;
    // none deciding leaves q as it is.
    let mut negative = L::M::splat(false);
    for i in (0..4).rev() {
        let decides = eps.lt(q[i].abs());
        negative = (negative & !decides) | (q[i].lt(c(0.0)) & decides);
    }
    each(|i| select(q[i], -q[i], negative))
}

/// The third column of q's rotation matrix (`dcm_z()`): the body z axis in
/// the world frame.
#[inline(always)]
pub fn dcm_z<L: Lane>(q: &Quat<L>) -> Vec3<L> {
    let [a, b, cc, d] = *q;
    [
        c::<L>(2.0) * o(a * cc + b * d),
        c::<L>(2.0) * o(cc * d - a * b),
        o(o(a * a - b * b) - cc * cc) + d * d,
    ]
}

/// `rotateVector(v)`: (q·(0, v)·q⁻¹)'s imaginary part.
#[inline(always)]
pub fn rotate<L: Lane>(q: &Quat<L>, v: &Vec3<L>) -> Vec3<L> {
    let r = mul(&mul_pure(q, v), &inversed(q));
    [r[1], r[2], r[3]]
}

/// `rotateVectorInverse(v)`: (q⁻¹·(0, v)·q)'s imaginary part.
#[inline(always)]
pub fn rotate_inverse<L: Lane>(q: &Quat<L>, v: &Vec3<L>) -> Vec3<L> {
    let r = mul(&inversed(q), &pure_mul(v, q));
    [r[1], r[2], r[3]]
}

/// `Quatf(AxisAnglef(v))`: the rotation by |v| about v/|v| (the identity
/// below 1e-10 rad).
#[inline(always)]
pub fn from_axis_angle<L: Lane>(v: &Vec3<L>) -> Quat<L> {
    let angle = sqrt(dot3(v, v));
    let (s, co) = sincos(o(angle * c(0.5)));
    let tiny = angle.lt(c(1e-10));
    let safe = select(angle, c(1.0), tiny);
    let q = [co, (v[0] / safe) * s, (v[1] / safe) * s, (v[2] / safe) * s];
    let one = [c(1.0), c(0.0), c(0.0), c(0.0)];
    each(|i| select(q[i], one[i], tiny))
}

/// `Quatf(src, dst)` for unit vectors not opposite (the half-way
/// quaternion: (src·dst + |src||dst|, src × dst), normalised). The
/// opposite case (a 180° difference of thrust directions) is outside
/// every flight the kernel flies: the tilt envelope is below 90°.
#[inline(always)]
pub fn from_two_vectors<L: Lane>(src: &Vec3<L>, dst: &Vec3<L>) -> Quat<L> {
    let cr = cross(src, dst);
    let w = dot3(src, dst) + sqrt(dot3(src, src) * dot3(dst, dst));
    normalized(&[w, cr[0], cr[1], cr[2]])
}

/// `Quatf(Dcmf)` of the matrix with columns x, y, z: the trace branch or
/// the largest diagonal's (Shepperd), as PX4's matrix library picks them.
#[inline(always)]
pub fn from_columns<L: Lane>(x: &Vec3<L>, y: &Vec3<L>, z: &Vec3<L>) -> Quat<L> {
    // R(i, j) is column j's row i.
    let (r00, r11, r22) = (x[0], y[1], z[2]);
    let (r01, r02, r10, r12, r20, r21) = (y[0], z[0], x[1], z[1], x[2], y[2]);
    let one = c::<L>(1.0);
    let half = c::<L>(0.5);
    let trace = o(r00 + r11) + r22;
    let branch = |t: L| {
        let t = sqrt(t);
        (o(half * t), o(half / t))
    };
    let (h0, k0) = branch(one + trace);
    let q0 = [h0, (r21 - r12) * k0, (r02 - r20) * k0, (r10 - r01) * k0];
    let (h1, k1) = branch(o(o(one + r00) - r11) - r22);
    let q1 = [(r21 - r12) * k1, h1, (r10 + r01) * k1, (r02 + r20) * k1];
    let (h2, k2) = branch(o(o(one - r00) + r11) - r22);
    let q2 = [(r02 - r20) * k2, (r10 + r01) * k2, h2, (r21 + r12) * k2];
    let (h3, k3) = branch(o(o(one - r00) - r11) + r22);
    let q3 = [(r10 - r01) * k3, (r02 + r20) * k3, (r21 + r12) * k3, h3];
    let first = c::<L>(0.0).lt(trace);
    let second = r11.lt(r00) & r22.lt(r00);
    let third = r22.lt(r11);
    each(|i| {
        let rest = select(q3[i], q2[i], third);
        let rest = select(rest, q1[i], second);
        select(rest, q0[i], first)
    })
}

/// `Quatf(Eulerf(roll, pitch, yaw))` (ZYX).
#[inline(always)]
pub fn from_euler<L: Lane>(roll: L, pitch: L, yaw: L) -> Quat<L> {
    let half = c::<L>(0.5);
    let (sr, cr) = sincos(o(roll * half));
    let (sp, cp) = sincos(o(pitch * half));
    let (sy, cy) = sincos(o(yaw * half));
    [
        o(o(cr * cp) * cy) + o(o(sr * sp) * sy),
        o(o(sr * cp) * cy) - o(o(cr * sp) * sy),
        o(o(cr * sp) * cy) + o(o(sr * cp) * sy),
        o(o(cr * cp) * sy) - o(o(sr * sp) * cy),
    ]
}
