//! The paper's cascade (Housny et al. 2020, Fig. 3; docs/design.md §3):
//! x, y → θ_d, φ_d; z → u_z; φ, θ, ψ → torques, every channel a PID or a
//! scaled ANFIS(+I) at the integrator's rate, with the scenario's or the
//! particle's gains. Its parameters are `FlightParams::pid`, `mode`,
//! `anfis` and `n_filter`; its state the integrators and derivative filters
//! of the flight state. Shader section: `cascade: paper`.
//!
//! A cascade is two functions the step calls: [`command`] (what it
//! commands from what was sensed) and [`update`] (its own state, after the
//! step).

use crate::channels::{CHANNEL_FAMILY, CHANNEL_SIGN};
use crate::kernel::anfis::anfis_of;
use crate::kernel::controller::{ControlSource, Shared};
use crate::kernel::fmath::{o, select};
use crate::kernel::lane::{c, each, Lane};
use crate::kernel::params::{FlightParams, Gains, Mode};
use crate::kernel::state::FlightLanes;

/// What the cascade computed in one step: the prefiltered references (as
/// their distance to the raw ones) `q` = x, y, z, ψ; the errors `e` and
/// their filtered rates `de` per channel x, y, z, φ, θ, ψ; the commands `u`
/// = θ_d, φ_d, u_z, τφ, τθ, τψ.
pub(crate) struct CascadeOut<L> {
    pub q: [L; 4],
    pub e: [L; 6],
    pub de: [L; 6],
    pub u: [L; 6],
}

/// Command of channel `ch` for one flight (the scenario's controller, scaling
/// gains `g`): the kernel's own control law, for the deployable controller.
pub fn channel_command(
    fp: &FlightParams,
    g: &Gains,
    ch: usize,
    e: f32,
    de: f32,
    integ: f32,
) -> f32 {
    control(fp, &Shared, g, ch, e, de, integ)
}

/// Command of channel `ch` from its error, D signal and integral (docs/design.md §3
/// table), with the PID gains and ANFIS read through `ctl`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn control<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    ch: usize,
    e: L,
    de: L,
    integ: L,
) -> L {
    let [kp, ki, kd] = ctl.pid(fp, ch);
    let mode = fp.mode[ch];
    if mode == Mode::Pid {
        return o(kp * e + ki * integ) + kd * de;
    }
    let fam = CHANNEL_FAMILY[ch];
    let (ge, gd, gu) = (g[3 * fam], g[3 * fam + 1], g[3 * fam + 2]);
    let out = anfis_of(&|i| ctl.anfis(fp, fam, i), ge * e, gd * de);
    let u = c::<L>(CHANNEL_SIGN[ch]) * o(gu * out);
    // `mode` is the same for every lane: the shader's select(u, u + ki·∫e, mode == ANFIS_I).
    if mode == Mode::AnfisI {
        u + ki * integ
    } else {
        u
    }
}

/// The cascade on what was sensed: the prefilter (its state at the step's
/// start), then x, y → θ_d, φ_d; z → u_z; φ, θ, ψ → torques, every loop
/// every step.
#[inline(always)]
pub(crate) fn command<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    st: &FlightLanes<L>,
    sensed: &[L; 7],
    psi_ctrl: L,
) -> CascadeOut<L> {
    command_ticking(fp, ctl, g, st, sensed, psi_ctrl, true, true)
}

/// [`command`] with each loop at its own rate (the airframe path): the
/// position loop (x, y, z → θ_d, φ_d, u_z) on ticks k with k mod
/// `every_pos` = 0, then the attitude loop (φ, θ, ψ → torques) on its
/// ticks, each holding its output (`hold`) in between — the firmware's
/// order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn command_rated<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    st: &FlightLanes<L>,
    sensed: &[L; 7],
    psi_ctrl: L,
    k: u32,
) -> CascadeOut<L> {
    let (pos, att) = (k % fp.every_pos == 0, k % fp.every_att == 0);
    command_ticking(fp, ctl, g, st, sensed, psi_ctrl, pos, att)
}

/// The cascade with the position and attitude loops new where they tick
/// (`pos`, `att`) and held (`st.hold`) where they do not. Every channel's
/// error and D signal are formed every step (the record shows them).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn command_ticking<L: Lane, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    st: &FlightLanes<L>,
    sensed: &[L; 7],
    psi_ctrl: L,
    pos: bool,
    att: bool,
) -> CascadeOut<L> {
    let keep = c::<L>(fp.prefilter_keep);
    let qx = keep * st.pref[0];
    let qy = keep * st.pref[1];
    let qz = keep * st.pref[2];
    let qpsi = keep * st.pref[3];

    let n_filt = c::<L>(fp.n_filter);
    let ex = qx - sensed[0];
    let dex = n_filt * (ex - st.filt[0]);
    let ey = qy - sensed[1];
    let dey = n_filt * (ey - st.filt[1]);
    let ez = qz - sensed[2];
    let dez = -sensed[6];
    let (theta_d, phi_d, uz) = if pos {
        (
            control(fp, ctl, g, 0, ex, dex, st.integ[0]),
            control(fp, ctl, g, 1, ey, dey, st.integ[1]),
            control(fp, ctl, g, 2, ez, dez, st.integ[2]),
        )
    } else {
        (st.hold[0], st.hold[1], st.hold[2])
    };
    let ephi = phi_d - sensed[3];
    let dephi = n_filt * (ephi - st.filt[3]);
    let eth = theta_d - sensed[4];
    let deth = n_filt * (eth - st.filt[4]);
    let epsi = qpsi - psi_ctrl;
    let depsi = n_filt * (epsi - st.filt[5]);
    let (tau_phi, tau_theta, tau_psi) = if att {
        (
            control(fp, ctl, g, 3, ephi, dephi, st.integ[3]),
            control(fp, ctl, g, 4, eth, deth, st.integ[4]),
            control(fp, ctl, g, 5, epsi, depsi, st.integ[5]),
        )
    } else {
        (st.hold[3], st.hold[4], st.hold[5])
    };
    CascadeOut {
        q: [qx, qy, qz, qpsi],
        e: [ex, ey, ez, ephi, eth, epsi],
        de: [dex, dey, dez, dephi, deth, depsi],
        u: [theta_d, phi_d, uz, tau_phi, tau_theta, tau_psi],
    }
}

/// The cascade's own state after the step, in the flying lanes: the
/// integrators ∫e and the derivative filters, every loop by `dt`.
#[inline(always)]
pub(crate) fn update<L: Lane>(fp: &FlightParams, st: &mut FlightLanes<L>, cmd: &CascadeOut<L>) {
    update_ticking(st, cmd, Some(fp.dt), Some(fp.dt));
}

/// [`update`] at the loops' rates: a loop's integrators and filters step
/// by its own period on its ticks; every command is held for the next step.
#[inline(always)]
pub(crate) fn update_rated<L: Lane>(
    fp: &FlightParams,
    st: &mut FlightLanes<L>,
    cmd: &CascadeOut<L>,
    k: u32,
) {
    let pos = (k % fp.every_pos == 0).then_some(fp.dt_pos);
    let att = (k % fp.every_att == 0).then_some(fp.dt_att);
    update_ticking(st, cmd, pos, att);
    let live = st.flying;
    st.hold = each(|i| select(st.hold[i], cmd.u[i], live));
}

/// The integrators and derivative filters of the loops that ticked, each
/// by its own step (`pos`, `att`: the loop's dt, or `None`).
#[inline(always)]
fn update_ticking<L: Lane>(
    st: &mut FlightLanes<L>,
    cmd: &CascadeOut<L>,
    pos: Option<f32>,
    att: Option<f32>,
) {
    let live = st.flying;
    let keep_if = |new: L, old: L| select(old, new, live);
    let (es, des) = (cmd.e, cmd.de);
    // f ← f + dt·ė with ė = N·(e − f) from above: forward Euler of f' = N(e − f),
    // exact at DC. o(ė) keeps Mesa from seeing f + dt·N·(e − f), a lerp shape it
    // turns into flrp (rounded differently on llvmpipe). z has no filter.
    for (dt, channels, filtered) in [
        (pos, [0, 1, 2], [true, true, false]),
        (att, [3, 4, 5], [true; 3]),
    ] {
        let Some(dt) = dt else { continue };
        let dt = c::<L>(dt);
        for (i, f) in channels.into_iter().zip(filtered) {
            st.integ[i] = keep_if(st.integ[i] + dt * es[i], st.integ[i]);
            if f {
                st.filt[i] = keep_if(st.filt[i] + dt * o(des[i]), st.filt[i]);
            }
        }
    }
}
