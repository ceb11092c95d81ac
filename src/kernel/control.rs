//! One channel's command: PID, or the scaled ANFIS(+I), per the scenario's
//! or the particle's controller. Shader section: `control`.

use super::anfis::anfis_of;
use super::controller::{ControlSource, Shared};
use super::fmath::o;
use super::lane::c;
use super::lane::Lane;
use super::params::{FlightParams, Gains, Mode};
use crate::channels::{CHANNEL_FAMILY, CHANNEL_SIGN};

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
