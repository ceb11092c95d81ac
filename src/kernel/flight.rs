//! The closed-loop flight kernel: the CPU twin of `shaders/flight.wgsl`.
//!
//! One call of [`advance`] flies one (particle, scenario) pair — or, through
//! [`advance_lanes`], eight pairs of one scenario in lockstep — for up to a
//! chunk of steps: references and prefilter, the cascade (x, y → θ_d, φ_d;
//! z → T; φ, θ, ψ → torques) with PID or scaled ANFIS(+I) per channel,
//! actuator mixing with ω² clamped, one RK4 step with the input held, the
//! filters and integrators, ITAE, and the flight envelope. It is written the
//! way the shader is written — f32 lanes (`kernel::lane`: scalar for the
//! reference, 8 wide for speed), no loops inside a step, the same operations
//! in the same order, `select` for branches, the hand-written `fmath`
//! functions — because the GPU must reproduce it bit for bit. Values that are
//! the same for every flight of a scenario (time, references, payload switch)
//! are computed once in scalar f32, exactly as the shader computes them per
//! invocation. Change one, change the other (keep in sync).
//!
//! Discretisation (documented choices, docs/design.md §3): the prefilter, the
//! derivative filters and the integrators are forward Euler, updated once per
//! step after the control is computed from the values at the step's start;
//! the prefilter takes the step's new raw reference before it is used.
//!
//! Error coordinates. Positions never appear on the right-hand side of
//! eq. (15), so the kernel integrates x̃ = x − r(t) instead of x (and keeps
//! the prefilter as its distance to the reference), subtracting each step's
//! exact reference increment. Late in a flight the tracking error is ~1e-4 m
//! while x is ~0.1 m: in absolute f32 coordinates its ulp (7e-9 m) would
//! swamp the error and its filtered derivative, and the f32 ITAE would drift
//! 1e-3 from the f64 model; in error coordinates it keeps full precision.

use super::airframe;
use super::cascades::paper::{self, CascadeOut};
use super::cascades::{self, crazyflie, px4, Tick};
use super::controller::{ControlSource, Shared};
use super::fmath::{o, select, sqrt};
use super::lane::{each, each_of, Lane, Mask};
use super::noise::noisy;
use super::params::{
    FlightParams, Gains, ATTITUDE, ITAE_BLOCK, PAPER, PENALTY, POSITION, PRUNE_EVERY, PX4, VELOCITY,
};

pub use super::anfis::*;
pub use super::cascades::paper::channel_command;
pub(crate) use super::lane::c;
pub use super::mixer::*;
pub use super::plant::*;
pub use super::reference::*;
pub use super::state::*;

/// Lanes inside the flight envelope (docs/design.md §1); `epsi` is ψ − r_ψ.
#[inline(always)]
fn inside<L: Lane>(fp: &FlightParams, state: &[L; 12], epsi: L) -> L::M {
    let mut bad = L::M::splat(false);
    for v in state {
        bad = bad | v.non_finite();
    }
    let tilt = c::<L>(fp.tilt_bound);
    let pos = c::<L>(fp.pos_bound);
    !bad & state[3].abs().lt(tilt)
        & state[4].abs().lt(tilt)
        & state[0].abs().le(pos)
        & state[1].abs().le(pos)
        & state[2].abs().le(pos)
        & epsi.abs().le(c(fp.yaw_bound))
}

/// The errors of the four tracked axes at the flight's level (the cost's
/// x, y, z, ψ channels and the penalties' axes), measured − setpoint:
/// position (x̃, ỹ, z̃, ψ − r_ψ), velocity (v − r, ψ − r_ψ), attitude
/// (φ − r_x, θ − r_y, ż, ψ − r_ψ), rate (p − r_x, q − r_y, ż, r − r_ψ);
/// and the yaw error the envelope bounds (none at the rate level, where
/// the heading is free). `psi_rel` is ψ − r_ψ.
#[inline(always)]
fn tracked<L: Lane>(fp: &FlightParams, state: &[L; 12], t: f32, psi_rel: L) -> ([L; 4], L) {
    if fp.level == POSITION {
        return ([state[0], state[1], state[2], psi_rel], psi_rel);
    }
    let r = |i: usize| c::<L>(reference(fp, i, t));
    if fp.level == VELOCITY {
        (
            [state[6] - r(0), state[7] - r(1), state[8] - r(2), psi_rel],
            psi_rel,
        )
    } else if fp.level == ATTITUDE {
        (
            [state[3] - r(0), state[4] - r(1), state[8], psi_rel],
            psi_rel,
        )
    } else {
        let e = [
            state[9] - r(0),
            state[10] - r(1),
            state[8],
            state[11] - r(3),
        ];
        (e, c(0.0))
    }
}

/// Marks the lanes in `m` as diverged at step k with the ranked penalty.
#[inline(always)]
fn diverge<L: Lane>(fp: &FlightParams, st: &mut FlightLanes<L>, m: L::M, k: u32) {
    let cost = PENALTY * o(2.0 - o((k as f32) / (fp.n_steps as f32)));
    st.diverged = st.diverged | m;
    st.flying = st.flying & !m;
    st.diverged_at = select(st.diverged_at, c(k as f32), m);
    st.cost = select(st.cost, c(cost), m);
}

/// Flies up to `steps` steps of one flight; finishes it (cost) when the
/// horizon is reached. A flight that is not flying is left as it is.
pub fn advance<O: StepObserver>(
    fp: &FlightParams,
    g: &Gains,
    st: &mut FlightState,
    steps: u32,
    obs: &mut O,
) {
    if st.status != Status::Flying {
        return;
    }
    let mut l = FlightLanes::<f32>::pack(std::slice::from_ref(st));
    advance_lanes(fp, g, &mut l, steps, obs);
    *st = l.unpack(0);
}

/// [`advance`] for `L::WIDTH` flights of one scenario in lockstep, with one
/// gain set per lane.
#[inline(always)]
pub fn advance_lanes<L: Lane, O: StepObserver>(
    fp: &FlightParams,
    g: &[L; 12],
    st: &mut FlightLanes<L>,
    steps: u32,
    obs: &mut O,
) {
    advance_lanes_with(fp, &Shared, g, st, steps, obs)
}

/// [`advance_lanes`] with the PID gains and ANFIS read through `ctl`
/// (one controller per lane: the `pid` and `anfis` search spaces).
#[inline(always)]
pub fn advance_lanes_with<L: Lane, O: StepObserver, P: ControlSource<L>>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    st: &mut FlightLanes<L>,
    steps: u32,
    obs: &mut O,
) {
    let end = st.step.saturating_add(steps).min(fp.n_steps);
    // Lanes without a threshold never reach one: the check is left out (the
    // twin of the shader's PRUNE flag), so unpruned batches run what they ran.
    let prune = st.threshold.lt(c(f32::INFINITY)).any();
    // The paper's plant gets a step compiled without the realism terms (the
    // twin of the shader's `override` flags), so it runs the code it always ran.
    if fp.cascade != PAPER {
        while st.flying.any() && st.step < end {
            step::<L, O, P, true, true, true>(fp, ctl, g, st, obs);
            if prune {
                prune_check(fp, st);
            }
        }
    } else if fp.airframe != 0 {
        while st.flying.any() && st.step < end {
            step::<L, O, P, true, true, false>(fp, ctl, g, st, obs);
            if prune {
                prune_check(fp, st);
            }
        }
    } else if fp.air != 0 || fp.noise != 0 || fp.inv_motor_tau != 0.0 || fp.impulse_on != 0 {
        while st.flying.any() && st.step < end {
            step::<L, O, P, true, false, false>(fp, ctl, g, st, obs);
            if prune {
                prune_check(fp, st);
            }
        }
    } else {
        while st.flying.any() && st.step < end {
            step::<L, O, P, false, false, false>(fp, ctl, g, st, obs);
            if prune {
                prune_check(fp, st);
            }
        }
    }
    if st.flying.any() && st.step == fp.n_steps {
        finish(fp, st);
    }
}

/// The weighted ITAE so far: a finished flight's cost, and the running
/// cost pruning compares. Every term is non-negative and f32 rounding is
/// monotone, so it never decreases from one step to the next.
#[inline(always)]
fn weighted_itae<L: Lane>(fp: &FlightParams, st: &FlightLanes<L>) -> L {
    let w = &fp.weights;
    let itae = |ch: usize| st.itae[ch] + st.block[ch];
    let wc = |ch: usize| c::<L>(w[ch]);
    let cost = o(o(
        o(o(o(wc(0) * itae(0) + wc(1) * itae(1)) + wc(2) * itae(2)) + wc(3) * itae(3))
            + wc(4) * itae(4),
    ) + wc(5) * itae(5));
    if fp.penalties != 0 {
        o(cost + penalty(fp, st))
    } else {
        cost
    }
}

/// The cost penalties so far (`[cost.penalties]`, a firmware cascade's):
/// the overshoot weight times each stepped axis's overshoot past its
/// allowance, plus the weighted time saturated or over-tilted; with their
/// weights, the stepped axes' rise times and their oscillations (swings
/// after the first). Each term only grows over a flight, so the running
/// cost still never decreases.
#[inline(always)]
fn penalty<L: Lane>(fp: &FlightParams, st: &FlightLanes<L>) -> L {
    let mut over = c::<L>(0.0);
    for i in 0..4 {
        let [sign, allow, _, _] = fp.overshoot[i];
        if sign != 0.0 {
            over = over + (st.firmware[OVERSHOOT + i] - c(allow)).max(c(0.0));
        }
    }
    let base = o(o(over * c(fp.penalty[0])) + st.firmware[PENALTY_TIME]);
    let [w_rise, w_osc, _, _] = fp.penalty_step;
    if w_rise == 0.0 && w_osc == 0.0 {
        return base;
    }
    let (mut rise, mut swings) = (c::<L>(0.0), c::<L>(0.0));
    for i in 0..4 {
        if fp.overshoot[i][0] != 0.0 {
            rise = rise + st.firmware[RISE + i];
            swings = swings + (st.firmware[CROSSINGS + i].abs() - c(1.0)).max(c(0.0));
        }
    }
    o(base + o(o(rise * c(w_rise)) + swings * c(w_osc)))
}

/// One step's part of the penalties, in the lanes still flying: each
/// stepped axis's progress peak (its largest sign·error from its step
/// on: the overshoot past the new setpoint), the time while that peak is
/// between 10 % and 90 % of the step (rise), the swings of sign·error past
/// ±allowance, alternating sides (oscillation); and the weights·dt of a
/// saturated mixer and of |φ| or |θ| over the tilt limit (the step's
/// start state, as the ITAE's left rule has it). `errs` are the tracked
/// axes' errors ([`tracked`]).
#[inline(always)]
fn penalize<L: Lane>(
    fp: &FlightParams,
    st: &mut FlightLanes<L>,
    t: f32,
    saturated: L::M,
    state: &[L; 12],
    errs: &[L; 4],
) {
    let live = st.flying;
    for (i, e) in errs.iter().enumerate() {
        let [sign, allow, lo, hi] = fp.overshoot[i];
        if sign != 0.0 && t >= fp.reference[i][2] {
            let v = c::<L>(sign) * *e;
            let slot = OVERSHOOT + i;
            let peak = st.firmware[slot].max(v);
            st.firmware[slot] = select(st.firmware[slot], peak, live);
            let rising = c::<L>(lo).le(peak) & peak.lt(c(hi));
            let rise = st.firmware[RISE + i] + select(c(0.0), c(fp.dt), rising);
            st.firmware[RISE + i] = select(st.firmware[RISE + i], rise, live);
            let n = st.firmware[CROSSINGS + i];
            let up = c::<L>(allow).lt(v) & n.le(c(0.0));
            let down = v.lt(c(-allow)) & c::<L>(0.0).lt(n);
            let n = select(select(n, -n - c(1.0), down), c::<L>(1.0) - n, up);
            st.firmware[CROSSINGS + i] = select(st.firmware[CROSSINGS + i], n, live);
        }
    }
    let [_, w_sat, w_tilt, limit] = fp.penalty;
    let tilted = c::<L>(limit).lt(state[3].abs().max(state[4].abs()));
    let add = select(c::<L>(0.0), c(w_sat), saturated) + select(c::<L>(0.0), c(w_tilt), tilted);
    let slot = PENALTY_TIME;
    st.firmware[slot] = select(st.firmware[slot], st.firmware[slot] + add, live);
}

/// Every [`PRUNE_EVERY`] steps before the horizon: the flying lanes whose
/// running cost reached their threshold stop, `Pruned`, with that cost.
#[inline(always)]
fn prune_check<L: Lane>(fp: &FlightParams, st: &mut FlightLanes<L>) {
    if st.step % PRUNE_EVERY != 0 || st.step >= fp.n_steps || !st.flying.any() {
        return;
    }
    let running = weighted_itae(fp, st);
    let m = st.flying & running.ge(st.threshold);
    if m.any() {
        st.pruned = st.pruned | m;
        st.flying = st.flying & !m;
        st.diverged_at = select(st.diverged_at, c(st.step as f32), m);
        st.cost = select(st.cost, running, m);
    }
}

#[inline(always)]
fn finish<L: Lane>(fp: &FlightParams, st: &mut FlightLanes<L>) {
    let t = o((fp.n_steps as f32) * fp.dt);
    let rpsi = reference(fp, 3, t);
    let (_, yaw) = tracked(fp, &st.rel_state, t, st.rel_state[5] - c(rpsi));
    let out = st.flying & !inside(fp, &st.rel_state, yaw);
    diverge(fp, st, out, fp.n_steps);
    let cost = weighted_itae(fp, st);
    let bad = st.flying & (cost.non_finite() | cost.ge(c(PENALTY)));
    diverge(fp, st, bad, fp.n_steps);
    st.cost = select(st.cost, cost, st.flying);
    st.flying = L::M::splat(false);
}

/// What the plant is driven with over one step (the mixer's output and the
/// step's payload, wind and drag).
struct Drive<L> {
    /// ω² commanded by the mixer, clamped.
    omega_sq: [L; 4],
    /// The rotors lag their command (`plant.motor_tau` > 0).
    lag: bool,
    /// The airframe path's rotor outputs after this step's lag (they are
    /// the step's new rotor state).
    airframe_rotor: Option<[L; 4]>,
    /// Thrust and torques the rotors apply now.
    u: [L; 4],
    /// What the rotors are commanded: ω² without lag, ω with it.
    omega_cmd: [L; 4],
    inv_m: L,
    inv_j: [L; 3],
    air: Air,
}

/// One step of every flying lane, by phase: the envelope, `sense`, `cascade`,
/// the command check, `drive`, the observer's sample, `integrate`,
/// `accumulate` (the shader's `step` is the same phases in the same order).
#[inline(always)]
fn step<
    L: Lane,
    O: StepObserver,
    P: ControlSource<L>,
    const REALISM: bool,
    const AIRFRAME: bool,
    const FIRMWARE: bool,
>(
    fp: &FlightParams,
    ctl: &P,
    g: &[L; 12],
    st: &mut FlightLanes<L>,
    obs: &mut O,
) {
    let k = st.step;
    let t = o((k as f32) * fp.dt);
    let state = st.rel_state;
    let rpsi = reference(fp, 3, t);
    // ψ in error coordinates (ψ is integrated absolutely; the others relative).
    let psi_rel = state[5] - c(rpsi);
    let (errs, yaw) = tracked(fp, &state, t, psi_rel);
    let out = st.flying & !inside(fp, &state, yaw);
    if out.any() {
        diverge(fp, st, out, k);
    }
    if !st.flying.any() {
        return;
    }
    let noise = REALISM && fp.noise != 0;
    let sensed = sense(fp, &state, k, noise);
    let psi_ctrl = if noise { sensed[5] - c(rpsi) } else { psi_rel };
    let (cmd, tick) = if FIRMWARE {
        let r = [
            reference(fp, 0, t),
            reference(fp, 1, t),
            reference(fp, 2, t),
            rpsi,
        ];
        let (cmd, tick) = if fp.cascade == PX4 {
            px4::command(fp, ctl, st, &state, &sensed, &r, k)
        } else {
            crazyflie::command(fp, ctl, st, &state, &sensed, &r, k)
        };
        (cmd, Some(tick))
    } else if AIRFRAME {
        (
            paper::command_rated(fp, ctl, g, st, &sensed, psi_ctrl, k),
            None,
        )
    } else {
        (paper::command(fp, ctl, g, st, &sensed, psi_ctrl), None)
    };
    // A command that is not finite (an overflow in a flight about to leave
    // the envelope) ends the flight here, before it reaches the ω² clamp:
    // WGSL leaves min/max of NaN to the implementation (docs/design.md §13).
    let mut bad_cmd = tick.as_ref().map_or(L::M::splat(false), |t| t.bad);
    for u in cmd.u {
        bad_cmd = bad_cmd | u.non_finite();
    }
    let bad_cmd = st.flying & bad_cmd;
    if bad_cmd.any() {
        diverge(fp, st, bad_cmd, k);
        if !st.flying.any() {
            return;
        }
    }
    let motors = tick.as_ref().map(|t| &t.motors);
    let drive = drive::<L, REALISM, AIRFRAME>(fp, st, t, &cmd.u, motors);
    if O::ACTIVE {
        sample(fp, obs, t, rpsi, &state, &cmd, &drive, st);
    }
    let d = integrate(fp, st, &state, &drive, k);
    accumulate::<L, AIRFRAME>(fp, st, t, k, &cmd, tick.as_ref(), &d, &state, &errs);
    st.step = k + 1;
}

/// What the controller measures: the true x̃ ỹ z̃ φ θ ψ and ż, plus σ·n
/// when there is sensor noise (the same n for every lane: one scenario).
#[inline(always)]
fn sense<L: Lane>(fp: &FlightParams, state: &[L; 12], k: u32, noise: bool) -> [L; 7] {
    if noise {
        let at = [0, 1, 2, 3, 4, 5, 8];
        each(|ch| {
            noisy(
                state[at[ch]],
                fp.noise_sigma[ch],
                fp.noise_seed,
                k,
                ch as u32,
            )
        })
    } else {
        [
            state[0], state[1], state[2], state[3], state[4], state[5], state[8],
        ]
    }
}

/// The mixer on the commands (or the firmware's own motor commands), the
/// rotors (at their command, or lagging it), and the step's payload, wind
/// and drag.
#[inline(always)]
fn drive<L: Lane, const REALISM: bool, const AIRFRAME: bool>(
    fp: &FlightParams,
    st: &FlightLanes<L>,
    t: f32,
    u: &[L; 6],
    motors: Option<&[L; 4]>,
) -> Drive<L> {
    let thrust = c::<L>(o(fp.mass_ctrl * fp.g)) + u[2];
    let (omega_sq, lag, applied, omega_cmd, airframe_rotor) = if let Some(m) = motors {
        let (next, applied) = airframe::actuate_commands(fp, m, &st.rotor);
        (next, false, applied, next, Some(next))
    } else if AIRFRAME {
        let (next, applied) = airframe::actuate(fp, &[thrust, u[3], u[4], u[5]], &st.rotor);
        (next, false, applied, next, Some(next))
    } else {
        let omega_sq = omega_sq_command(fp, thrust, u[3], u[4], u[5]);
        let lag = REALISM && fp.inv_motor_tau != 0.0;
        // Without lag the rotors are at their command; with it, at their state.
        let (applied, omega_cmd) = if lag {
            let cmd = each_of(omega_sq, sqrt);
            (forces(fp, &each_of(st.rotor, |w| o(w * w))), cmd)
        } else {
            (forces(fp, &omega_sq), omega_sq)
        };
        (omega_sq, lag, applied, omega_cmd, None)
    };
    let pay = t >= fp.t_payload;
    let inv_m_now = select(fp.inv_m, fp.inv_m_pay, pay);
    let mut air = if REALISM && fp.air != 0 {
        Air {
            on: true,
            wind: [wind(fp, 0, t), wind(fp, 1, t), wind(fp, 2, t)],
            cd_over_m: o(fp.drag_translational * inv_m_now),
            ..Air::NONE
        }
    } else {
        Air::NONE
    };
    let [tx, ty, tz, from, until, ..] = fp.impulse;
    if REALISM && fp.impulse_on != 0 && t >= from && t < until {
        air.kick = true;
        air.torque = [tx, ty, tz];
    }
    Drive {
        omega_sq,
        lag,
        airframe_rotor,
        u: applied,
        omega_cmd,
        inv_m: c(inv_m_now),
        inv_j: [
            c(select(fp.inv_jx, fp.inv_jx_pay, pay)),
            c(select(fp.inv_jy, fp.inv_jy_pay, pay)),
            c(select(fp.inv_jz, fp.inv_jz_pay, pay)),
        ],
        air,
    }
}

/// Lane 0's step for the observer (a recorded flight), in absolute coordinates.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sample<L: Lane, O: StepObserver>(
    fp: &FlightParams,
    obs: &mut O,
    t: f32,
    rpsi: f32,
    state: &[L; 12],
    cmd: &CascadeOut<L>,
    drive: &Drive<L>,
    st: &FlightLanes<L>,
) {
    let raw = [
        reference(fp, 0, t),
        reference(fp, 1, t),
        reference(fp, 2, t),
        rpsi,
    ];
    let l0 = |v: L| v.lane(0);
    let mut abs = state.map(l0);
    if fp.level == POSITION {
        abs[0] = raw[0] + abs[0];
        abs[1] = raw[1] + abs[1];
        abs[2] = raw[2] + abs[2];
    }
    let q = cmd.q.map(l0);
    obs.sample(&Sample {
        t,
        state: abs,
        raw,
        pref: [raw[0] + q[0], raw[1] + q[1], raw[2] + q[2], rpsi + q[3]],
        phi_d: l0(cmd.u[1]),
        theta_d: l0(cmd.u[0]),
        e: cmd.e.map(l0),
        de: cmd.de.map(l0),
        integ: st.integ.map(l0),
        u: cmd.u.map(l0),
        applied: drive.u.map(l0),
        rotor: if let Some(r) = drive.airframe_rotor {
            r.map(l0)
        } else if drive.lag {
            st.rotor.map(l0)
        } else {
            drive.omega_sq.map(|w| sqrt(w).lane(0))
        },
        wind: drive.air.wind,
    });
}

/// One RK4 step with the input held, back in error coordinates; a lane whose
/// result is not finite does not take it (it freezes at its last finite state
/// and counts as diverged after this step — the step at which the envelope
/// check would have found it — identically on every backend). Returns the
/// step's reference increments x, y, z, ψ.
#[inline(always)]
fn integrate<L: Lane>(
    fp: &FlightParams,
    st: &mut FlightLanes<L>,
    state: &[L; 12],
    drive: &Drive<L>,
    k: u32,
) -> [f32; 4] {
    let live = st.flying;
    let (mut next, rotor_next) = if drive.lag {
        rk4_lag(
            fp,
            state,
            &st.rotor,
            &drive.omega_cmd,
            drive.inv_m,
            &drive.inv_j,
            &drive.air,
        )
    } else {
        (
            rk4(fp, state, &drive.u, drive.inv_m, &drive.inv_j, &drive.air),
            drive.airframe_rotor.unwrap_or(st.rotor),
        )
    };
    let d = [
        reference_increment(fp, 0, k),
        reference_increment(fp, 1, k),
        reference_increment(fp, 2, k),
        reference_increment(fp, 3, k),
    ];
    // Below the position level the position is flown absolutely.
    if fp.level == POSITION {
        next[0] = next[0] - c(d[0]);
        next[1] = next[1] - c(d[1]);
        next[2] = next[2] - c(d[2]);
    }
    let mut bad_next = L::M::splat(false);
    for v in next.iter().chain(rotor_next.iter()) {
        bad_next = bad_next | v.non_finite();
    }
    let bad_next = live & bad_next;
    if bad_next.any() {
        diverge(fp, st, bad_next, k + 1);
    }
    let live = st.flying;
    st.rotor = each(|i| select(st.rotor[i], rotor_next[i], live));
    st.rel_state = each(|i| select(state[i], next[i], live));
    d
}

/// The lanes still flying update their integrators, derivative filters and
/// prefilter (forward Euler, from the step's start), and the ITAE against
/// the raw reference (φ, θ against their commands), left rule, in blocks.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn accumulate<L: Lane, const AIRFRAME: bool>(
    fp: &FlightParams,
    st: &mut FlightLanes<L>,
    t: f32,
    k: u32,
    cmd: &CascadeOut<L>,
    tick: Option<&Tick<L>>,
    d: &[f32; 4],
    state: &[L; 12],
    tracked: &[L; 4],
) {
    if let Some(tick) = tick {
        cascades::update(st, tick);
        if fp.penalties != 0 {
            penalize(fp, st, t, tick.saturated, state, tracked);
        }
    } else if AIRFRAME {
        paper::update_rated(fp, st, cmd, k);
    } else {
        paper::update(fp, st, cmd);
    }
    let live = st.flying;
    let keep_if = |new: L, old: L| select(old, new, live);
    let q = cmd.q;
    let prefs = [
        q[0] - c(d[0]),
        q[1] - c(d[1]),
        q[2] - c(d[2]),
        q[3] - c(d[3]),
    ];
    st.pref = each(|i| keep_if(prefs[i], st.pref[i]));

    let t_dt = c::<L>(o(t * fp.dt));
    let errs = [
        tracked[0],
        tracked[1],
        tracked[2],
        cmd.u[1] - state[3],
        cmd.u[0] - state[4],
        tracked[3],
    ];
    let block: [L; 6] = each(|i| st.block[i] + t_dt * errs[i].abs());
    if (k + 1) % ITAE_BLOCK == 0 {
        for i in 0..6 {
            st.itae[i] = keep_if(st.itae[i] + block[i], st.itae[i]);
            st.block[i] = keep_if(c(0.0), st.block[i]);
        }
    } else {
        for i in 0..6 {
            st.block[i] = keep_if(block[i], st.block[i]);
        }
    }
}
