//! The plant and its integration: wind and drag ([`Air`]), the rigid body's
//! derivative, RK4 with the input held, and the motor-lag variant with the
//! rotor speeds as states. Shader section: `plant`.

use super::fmath::{o, select, sincos};
use super::lane::c;
use super::lane::{each, each_of, Lane};
use super::params::{FlightParams, WIND_GUST, WIND_GUST_TIMING, WIND_MEAN, WIND_SINES};

/// What acts on the body from outside over a step, held like the control:
/// the wind w (m/s, earth frame) and c_d/m (1/s) when `on`, and the
/// impulse's torque τ (N·m, body) when `kick`. Both are false for the
/// paper's drag-free plant, whose lines are then exactly today's.
#[derive(Debug, Clone, Copy)]
pub struct Air {
    pub on: bool,
    pub wind: [f32; 3],
    pub cd_over_m: f32,
    pub kick: bool,
    pub torque: [f32; 3],
}

impl Air {
    /// No drag, no wind, no impulse.
    pub const NONE: Air = Air {
        on: false,
        wind: [0.0; 3],
        cd_over_m: 0.0,
        kick: false,
        torque: [0.0; 3],
    };
}

/// Wind at time t (s) on earth axis `i`: mean + 1−cos gust + three sines.
#[inline(always)]
pub fn wind(fp: &FlightParams, i: usize, t: f32) -> f32 {
    let w = &fp.wind;
    let [t_g, length, omega_g, _] = w[WIND_GUST_TIMING];
    let inside = t >= t_g && t <= o(t_g + length);
    let (_, cos_g) = sincos(omega_g * o(t - t_g));
    let gust = select(0.0, o(0.5 * w[WIND_GUST][i]) * o(1.0 - cos_g), inside);
    let sine = |k: usize| {
        let [a, omega, phase, _] = w[WIND_SINES + 3 * i + k];
        a * sincos(o(omega * t) + phase).0
    };
    o(o(o(o(w[WIND_MEAN][i] + gust) + sine(0)) + sine(1)) + sine(2))
}

/// Right-hand side of eq. (15) with the input u = (T, τφ, τθ, τψ) and the
/// air held; with `air.on`, the drag c_d/m·(w − v) joins each v̇; with
/// `air.kick`, the impulse's τ/J each body rate's.
#[inline(always)]
pub(crate) fn deriv<L: Lane>(
    fp: &FlightParams,
    state: &[L; 12],
    u: &[L; 4],
    inv_m: L,
    inv_j: &[L; 3],
    air: &Air,
) -> [L; 12] {
    let [_, _, _, phi, theta, psi, vx, vy, vz, p, q, r] = *state;
    let (sphi, cphi) = sincos(phi);
    let (sth, cth) = sincos(theta);
    let (spsi, cpsi) = sincos(psi);
    let t_over_m = o(u[0] * inv_m);
    let cphi_sth = o(cphi * sth);
    let qr = o(q * r);
    let pr = o(p * r);
    let pq = o(p * q);
    let q_sphi_r_cphi = q * sphi + r * cphi;
    // d/dt of (x y z φ θ ψ vx vy vz p q r), eq. (15) without small-angle terms.
    // Every derivative leaves through o() (the shader's stages share factors).
    let mut d = [
        vx,
        vy,
        vz,
        o(p + q_sphi_r_cphi * o(sth / cth)),
        o(q * cphi - r * sphi),
        o(q_sphi_r_cphi / cth),
        o(o(cphi_sth * cpsi + sphi * spsi) * t_over_m),
        o(o(cphi_sth * spsi - sphi * cpsi) * t_over_m),
        o(o(o(cphi * cth) * t_over_m) - c(fp.g)),
        o(u[1] * inv_j[0] + c::<L>(fp.ax) * qr),
        o(u[2] * inv_j[1] + c::<L>(fp.ay) * pr),
        o(u[3] * inv_j[2] + c::<L>(fp.az) * pq),
    ];
    if air.on {
        let cd = c::<L>(air.cd_over_m);
        d[6] = o(d[6] + o(cd * o(c::<L>(air.wind[0]) - vx)));
        d[7] = o(d[7] + o(cd * o(c::<L>(air.wind[1]) - vy)));
        d[8] = o(d[8] + o(cd * o(c::<L>(air.wind[2]) - vz)));
    }
    if air.kick {
        for i in 0..3 {
            d[9 + i] = o(d[9 + i] + o(c::<L>(air.torque[i]) * inv_j[i]));
        }
    }
    d
}

/// state + h·k, component by component.
#[inline(always)]
pub(crate) fn axpy<L: Lane>(state: &[L; 12], h: L, k: &[L; 12]) -> [L; 12] {
    each(|i| state[i] + h * k[i])
}

/// One classical RK4 step of the plant (eq. 15) with U and the air held;
/// `inv_m`, `inv_j` are the current 1/m and 1/J (payload applied).
#[inline(always)]
pub fn rk4<L: Lane>(
    fp: &FlightParams,
    state: &[L; 12],
    u: &[L; 4],
    inv_m: L,
    inv_j: &[L; 3],
    air: &Air,
) -> [L; 12] {
    let k1 = deriv(fp, state, u, inv_m, inv_j, air);
    let k2 = deriv(fp, &axpy(state, c(fp.half_dt), &k1), u, inv_m, inv_j, air);
    let k3 = deriv(fp, &axpy(state, c(fp.half_dt), &k2), u, inv_m, inv_j, air);
    let k4 = deriv(fp, &axpy(state, c(fp.dt), &k3), u, inv_m, inv_j, air);
    let h6 = c::<L>(fp.sixth_dt);
    // x + dt/6·(k1 + 2(k2 + k3) + k4); the shader spells the 12 lines out.
    each(|i| state[i] + h6 * o(o(k1[i] + c::<L>(2.0) * o(k2[i] + k3[i])) + k4[i]))
}

/// What the true rotors produce (eq. 13, U = Ma·Ωs): T, τφ, τθ, τψ from ωᵢ².
#[inline(always)]
pub fn forces<L: Lane>(fp: &FlightParams, w: &[L; 4]) -> [L; 4] {
    let [w1, w2, w3, w4] = *w;
    [
        c::<L>(fp.k) * o(o(o(w1 + w2) + w3) + w4),
        c::<L>(fp.kl) * (w4 - w2),
        c::<L>(fp.kl) * (w3 - w1),
        c::<L>(fp.d) * o(o(o(w2 - w1) + w4) - w3),
    ]
}

/// The 16-state right-hand side with motor lag: the rigid body under the
/// forces of the current rotor speeds, and ω̇ᵢ = (ω_cmd,i − ωᵢ)/τ_m.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn deriv_lag<L: Lane>(
    fp: &FlightParams,
    state: &[L; 12],
    rotor: &[L; 4],
    omega_cmd: &[L; 4],
    inv_m: L,
    inv_j: &[L; 3],
    air: &Air,
) -> ([L; 12], [L; 4]) {
    let sq = each_of(*rotor, |w| o(w * w));
    let u = forces(fp, &sq);
    let d = deriv(fp, state, &u, inv_m, inv_j, air);
    let tau = c::<L>(fp.inv_motor_tau);
    let dw = each(|i| o(o(omega_cmd[i] - rotor[i]) * tau));
    (d, dw)
}

/// One RK4 step of the 16 states (rigid body and rotors) with the command
/// and the air held.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_lag<L: Lane>(
    fp: &FlightParams,
    state: &[L; 12],
    rotor: &[L; 4],
    omega_cmd: &[L; 4],
    inv_m: L,
    inv_j: &[L; 3],
    air: &Air,
) -> ([L; 12], [L; 4]) {
    let half = c::<L>(fp.half_dt);
    let full = c::<L>(fp.dt);
    let w_at = |h: L, k: &[L; 4]| -> [L; 4] { each(|i| rotor[i] + h * k[i]) };
    let (k1, r1) = deriv_lag(fp, state, rotor, omega_cmd, inv_m, inv_j, air);
    let stage = |h: L, k: &[L; 12], r: &[L; 4]| {
        deriv_lag(
            fp,
            &axpy(state, h, k),
            &w_at(h, r),
            omega_cmd,
            inv_m,
            inv_j,
            air,
        )
    };
    let (k2, r2) = stage(half, &k1, &r1);
    let (k3, r3) = stage(half, &k2, &r2);
    let (k4, r4) = stage(full, &k3, &r3);
    let h6 = c::<L>(fp.sixth_dt);
    let comb = |x: L, a: L, b: L, cc: L, d: L| x + h6 * o(o(a + c::<L>(2.0) * o(b + cc)) + d);
    (
        each(|i| comb(state[i], k1[i], k2[i], k3[i], k4[i])),
        each(|i| comb(rotor[i], r1[i], r2[i], r3[i], r4[i])),
    )
}
