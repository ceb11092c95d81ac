//! The mixer: commanded thrust and torques to clamped squared rotor speeds
//! (paper eq. 13–14). Shader section: `mixer`.

use super::fmath::o;
use super::lane::c;
use super::lane::{each_of, Lane};
use super::params::FlightParams;

/// The controller's allocation (eq. 13–14): Ωs = Ma⁻¹U with the nominal
/// Ma, each ωᵢ² clamped to [0, ω_max²].
#[inline(always)]
pub fn omega_sq_command<L: Lane>(
    fp: &FlightParams,
    thrust: L,
    tau_phi: L,
    tau_theta: L,
    tau_psi: L,
) -> [L; 4] {
    let (zero, top) = (c::<L>(0.0), c::<L>(fp.omega_max_sq));
    each_of(
        omega_sq_demand(fp, thrust, tau_phi, tau_theta, tau_psi),
        |w| w.max(zero).min(top),
    )
}

/// Ma⁻¹U before the rotor limits: ω₁² … ω₄² (rad²/s²), rotors 1–4 of
/// eq. (13). Shared with the deployable controller (`export`).
#[inline(always)]
pub fn omega_sq_demand<L: Lane>(
    fp: &FlightParams,
    thrust: L,
    tau_phi: L,
    tau_theta: L,
    tau_psi: L,
) -> [L; 4] {
    // Each rotor's share of the demand, in ω².
    let lift = thrust * c(fp.inv_4k);
    let roll = tau_phi * c(fp.inv_2kl);
    let pitch = tau_theta * c(fp.inv_2kl);
    let yaw = tau_psi * c(fp.inv_4d);
    [
        o(lift - pitch) - yaw,
        o(lift - roll) + yaw,
        o(lift + pitch) - yaw,
        o(lift + roll) + yaw,
    ]
}
