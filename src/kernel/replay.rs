//! The replay kernel (docs/design.md §22): the CPU twin of
//! `shaders/replay.wgsl`. One call of [`replay`] flies one (hypothesis,
//! window) pair open loop: the airframe of the hypothesis's
//! [`FlightParams`] starts at the logged state of the window's first
//! sample and is driven by the logged motor commands, held over each
//! sample (a zero-order hold on the log's grid), `delay` samples late; the
//! result is the mean over the window's samples of the squared, scaled
//! errors against the log. No controller flies: the motors' commands are
//! the log's.
//!
//! Two kinds of window (multiple shooting, §22): an *attitude* window is a
//! fraction of a second, compared on the body rates and the attitude; a
//! *vertical* window is longer and compared on the velocity, with the
//! attitude and rates set back to the log's after every step (the open-loop
//! attitude would run away over it; what it measures is thrust, mass and
//! drag along the logged attitude).
//!
//! Written like the flight kernel (scalar f32 lanes, the same `airframe`
//! and `plant` functions, `o()` on every partial result) because the GPU
//! must reproduce it bit for bit.

use super::airframe::{actuate_commands, lag, rotor_target};
use super::fmath::o;
use super::lane::Lane;
use super::params::{FlightParams, PENALTY};
use super::plant::{rk4, Air};
use bytemuck::{Pod, Zeroable};

/// `ReplayWindow::kind` codes.
pub const ATTITUDE_WINDOW: u32 = 0;
pub const VERTICAL_WINDOW: u32 = 1;

crate::kernel::wgsl::wgsl_struct! {
    /// One sample of the replay grid (quadtune's frame: body FLU, earth z
    /// up; SI): the four motor commands in the airframe's command units,
    /// and the logged state x, y, z (m), φ, θ, ψ (rad, ψ unwrapped), vx,
    /// vy, vz (m/s), and the gyro's p, q, r (rad/s, its bias included).
    #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
    pub struct ReplaySample {
        pub cmd: [f32; 4],
        pub meas: [f32; 12],
    }
}

crate::kernel::wgsl::wgsl_struct! {
    /// One window: its first sample, its samples, its kind, and the
    /// samples before it over which the rotors' lag is run to find their
    /// state at the first (its segment holds them and the largest delay).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
    pub struct ReplayWindow {
        pub first: u32,
        pub len: u32,
        pub kind: u32,
        pub warm: u32,
    }
}

crate::kernel::wgsl::wgsl_struct! {
    /// What a hypothesis holds beyond its airframe's FlightParams: the
    /// input delay as whole samples `delay` and a fraction `delay_frac` of
    /// one (the held command of a step is blended with the one before it
    /// by that fraction: the step's average of the delayed hold), the
    /// gyro's bias (rad/s, then a pad), and 1/scale of the rate (rad/s),
    /// attitude (rad) and velocity (m/s) errors, then a pad.
    #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
    pub struct ReplayHypothesis {
        pub delay: u32,
        pub delay_frac: f32,
        pub pad: [u32; 2],
        pub bias: [f32; 4],
        pub inv_scale: [f32; 4],
    }
}

/// The command the rotors get at sample `at` (already delayed by the
/// whole samples): blended toward the one before by the fraction.
#[inline(always)]
fn delayed(samples: &[ReplaySample], at: usize, frac: f32) -> [f32; 4] {
    let now = samples[at].cmd;
    let before = samples[at - 1].cmd;
    std::array::from_fn(|i| o(now[i] + o(frac * o(before[i] - now[i]))))
}

/// The drag the hypothesis's airframe flies with (no wind: the log's
/// velocity is over the ground, and a calm day is assumed).
#[inline(always)]
fn still_air(fp: &FlightParams) -> Air {
    Air {
        on: fp.air != 0,
        wind: [0.0; 3],
        cd_over_m: o(fp.drag_translational * fp.inv_m),
        ..Air::NONE
    }
}

/// The mean squared scaled error of one window under one hypothesis; a
/// window whose prediction leaves the finite numbers costs [`PENALTY`].
pub fn replay(
    fp: &FlightParams,
    h: &ReplayHypothesis,
    w: &ReplayWindow,
    samples: &[ReplaySample],
) -> f32 {
    replay_observed(fp, h, w, samples, |_, _| {})
}

/// [`replay`], telling `seen` the predicted state after each step (the
/// window's sample j + 1 and the state; the rates as the gyro would read
/// them, bias included) — for reports; the cost is the same.
#[inline(always)]
pub fn replay_observed<F: FnMut(usize, &[f32; 12])>(
    fp: &FlightParams,
    h: &ReplayHypothesis,
    w: &ReplayWindow,
    samples: &[ReplaySample],
    mut seen: F,
) -> f32 {
    let first = w.first as usize;
    let delay = h.delay as usize;
    let air = still_air(fp);
    let inv_j = [fp.inv_jx, fp.inv_jy, fp.inv_jz];
    let mut state = samples[first].meas;
    for i in 0..3 {
        state[9 + i] = state[9 + i] - h.bias[i];
    }
    // The rotors settled at the warm-up's first command, then lagging
    // the commands up to the window's first sample.
    let warm = w.warm as usize;
    let frac = h.delay_frac;
    let mut rotor = rotor_target(fp, &delayed(samples, first - warm - delay, frac));
    for j in 0..warm {
        let target = rotor_target(fp, &delayed(samples, first - warm + j - delay, frac));
        rotor = lag(fp, &rotor, &target);
    }
    let vertical = w.kind == VERTICAL_WINDOW;
    let mut sum = 0.0f32;
    for j in 0..(w.len as usize - 1) {
        let cmd = delayed(samples, first + j - delay, frac);
        let (next, forces) = actuate_commands(fp, &cmd, &rotor);
        rotor = next;
        state = rk4(fp, &state, &forces, fp.inv_m, &inv_j, &air);
        let m = &samples[first + j + 1].meas;
        if vertical {
            let mut shown = state;
            for i in 0..3 {
                shown[3 + i] = m[3 + i];
                shown[9 + i] = m[9 + i];
            }
            seen(j + 1, &shown);
        } else {
            let mut shown = state;
            for i in 0..3 {
                shown[9 + i] = state[9 + i] + h.bias[i];
            }
            seen(j + 1, &shown);
        }
        if vertical {
            for i in 0..3 {
                state[3 + i] = m[3 + i];
                state[9 + i] = m[9 + i] - h.bias[i];
                let e = o(o(state[6 + i] - m[6 + i]) * h.inv_scale[2]);
                sum = o(sum + o(e * e));
            }
        } else {
            for i in 0..3 {
                let er = o(o(o(state[9 + i] + h.bias[i]) - m[9 + i]) * h.inv_scale[0]);
                let ea = o(o(state[3 + i] - m[3 + i]) * h.inv_scale[1]);
                sum = o(o(sum + o(er * er)) + o(ea * ea));
            }
        }
    }
    let cost = o(sum / ((w.len - 1) as f32));
    if cost.non_finite() || cost >= PENALTY {
        PENALTY
    } else {
        cost
    }
}
