//! The cascades the kernel flies, one file each, each with its section in
//! shaders/flight.wgsl (`cascade: NAME`): a `command` (what it commands from
//! what was sensed) and an `update` (its own state after the step) that the
//! step calls (docs/design.md §3, "Adding a cascade"). The firmware
//! cascades share [`Tick`] and [`update`].

pub mod crazyflie;
pub mod paper;
pub mod px4;

use crate::kernel::fmath::select;
use crate::kernel::lane::{each, Lane};
use crate::kernel::state::{FlightLanes, FIRMWARE_SLOTS};

/// What one tick of a firmware cascade computed beside the record every
/// cascade gives the step (`CascadeOut`: errors; u = θ_d, φ_d in rad, then
/// its thrust and roll, pitch, yaw commands): the four motor commands, the
/// cascade's state after the tick, whether its controller went non-finite
/// (the flight then ends before the motors see it), and whether the mixer
/// saturated (the cost's penalty).
pub(crate) struct Tick<L: Lane> {
    pub motors: [L; 4],
    pub state: [L; FIRMWARE_SLOTS],
    pub bad: L::M,
    pub saturated: L::M,
}

/// A firmware cascade's state after the tick, in the lanes still flying.
#[inline(always)]
pub(crate) fn update<L: Lane>(st: &mut FlightLanes<L>, tick: &Tick<L>) {
    let live = st.flying;
    st.firmware = each(|i| select(st.firmware[i], tick.state[i], live));
}

/// The record a firmware cascade gives the step: the errors of x, y, z
/// (toward the raw references), of φ, θ toward the commanded tilt
/// u[1], u[0], of ψ toward `r_psi`; the rates' negatives; `u` itself (θ_d,
/// φ_d, then the cascade's thrust and roll, pitch, yaw commands).
#[inline(always)]
pub(crate) fn record<L: Lane>(
    state: &[L; 12],
    sensed: &[L; 7],
    r_psi: f32,
    u: [L; 6],
) -> paper::CascadeOut<L> {
    paper::CascadeOut {
        q: [crate::kernel::lane::c(0.0); 4],
        e: [
            -sensed[0],
            -sensed[1],
            -sensed[2],
            u[1] - sensed[3],
            u[0] - sensed[4],
            crate::kernel::lane::c::<L>(r_psi) - sensed[5],
        ],
        de: [
            -state[6], -state[7], -sensed[6], -state[9], -state[10], -state[11],
        ],
        u,
    }
}
