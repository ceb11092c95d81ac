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

use super::anfis_layout::{AnfisBlock, CONSEQUENTS, DE_CENTRES, DE_WIDTHS, E_CENTRES, E_WIDTHS};
use super::controller::{ControlSource, Shared};
use super::fmath::{exp, o, select, sincos, sqrt};
use super::lane::{each, each_of, Lane, Mask};
use super::noise::irwin_hall;
use super::params::{
    FlightParams, Gains, Mode, ITAE_BLOCK, PENALTY, PRUNE_EVERY, WIND_GUST, WIND_GUST_TIMING,
    WIND_MEAN, WIND_SINES,
};
use crate::channels::{CHANNEL_FAMILY, CHANNEL_SIGN};
use bytemuck::{Pod, Zeroable};

/// Where a flight is. Stored in [`FlightState::status`] as its `u32` code
/// (the shader's `FLYING`, `FINISHED`, `DIVERGED`, `PRUNED` are generated
/// from it: shaders/generated.wgsl).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Status {
    /// Steps remain to fly.
    Flying = 0,
    /// Reached the horizon inside the envelope; `cost` is its weighted ITAE.
    Finished = 1,
    /// Left the envelope (or its cost is not finite) at `diverged_at`;
    /// `cost` is the ranked penalty.
    Diverged = 2,
    /// Stopped at `step` (= `diverged_at`) because its running weighted
    /// ITAE, now in `cost`, reached the threshold it was handed: its final
    /// cost can only be at or above min(`cost`, PENALTY). Only a batch with
    /// thresholds (pruning) has such flights.
    Pruned = 3,
}

impl Status {
    /// The status with this code; `None` for a code no kernel writes.
    pub fn from_code(code: u32) -> Option<Status> {
        [
            Status::Flying,
            Status::Finished,
            Status::Diverged,
            Status::Pruned,
        ]
        .into_iter()
        .find(|s| *s as u32 == code)
    }

    /// Lower-case name, as reports write it.
    pub fn name(self) -> &'static str {
        match self {
            Status::Flying => "flying",
            Status::Finished => "finished",
            Status::Diverged => "diverged",
            Status::Pruned => "pruned",
        }
    }
}

impl PartialEq<Status> for u32 {
    fn eq(&self, s: &Status) -> bool {
        *self == *s as u32
    }
}

crate::kernel::wgsl::wgsl_struct! {
    /// State of one flight between chunks, declared here for both sides
    /// (`wgsl_struct!`: the shader's copy is generated).
    #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
    pub struct FlightState {
        /// The plant state in error coordinates: x̃ ỹ z̃ (m; position *relative
        /// to the raw reference*, x̃ = x − r_x(t), see the module docs), φ θ ψ
        /// (rad, ZYX Euler angles), vx vy vz (m/s, earth frame), p q r (rad/s,
        /// body rates).
        pub rel_state: [f32; 12],
        /// ∫e per channel x y z φ θ ψ (m·s or rad·s).
        pub integ: [f32; 6],
        /// Derivative-filter state per channel, in the channel's unit (z unused:
        /// its ė is −ż).
        pub filt: [f32; 6],
        /// Prefiltered reference minus the *next* step's raw reference, x y z ψ
        /// (m, rad).
        pub pref: [f32; 4],
        /// ITAE (s²·unit) of completed blocks, and of the current block, per channel.
        pub itae: [f32; 6],
        pub block: [f32; 6],
        /// Next step to fly.
        pub step: u32,
        /// A [`Status`] code.
        pub status: u32,
        /// Step at which the envelope was left (Diverged) or the flight was
        /// pruned (Pruned).
        pub diverged_at: u32,
        /// Weighted ITAE, s²·m (Finished), the ranked penalty (Diverged), or
        /// the running weighted ITAE when it stopped (Pruned).
        pub cost: f32,
        /// Rotor speeds ω₁…ω₄, rad/s, with motor lag (0 without: the rotors
        /// then follow their command at once).
        pub rotor: [f32; 4] => "vec4<f32>",
    }
}

const _: () = assert!(std::mem::size_of::<FlightState>() == 192);

impl FlightState {
    /// Its status; `None` for a code no kernel writes (a corrupted read-back).
    pub fn status(&self) -> Option<Status> {
        Status::from_code(self.status)
    }

    /// Steps actually flown: up to the divergence, else up to `step`.
    pub fn steps_flown(&self) -> u32 {
        steps_flown(self.status, self.step, self.diverged_at)
    }

    /// ITAE per channel x y z φ θ ψ so far (the closed blocks plus the open one).
    pub fn itae(&self) -> [f64; 6] {
        std::array::from_fn(|c| (self.itae[c] + self.block[c]) as f64)
    }
}

/// Steps a flight actually flew, from its status code, next step and
/// divergence step: a diverged flight stopped at `diverged_at`.
pub fn steps_flown(status: u32, step: u32, diverged_at: u32) -> u32 {
    if status == Status::Diverged {
        diverged_at
    } else {
        step
    }
}

/// `L::WIDTH` flights of one scenario flown in lockstep (one shared step).
/// A flight that leaves the envelope is frozen lane-wise by selects.
#[derive(Debug, Clone, Copy)]
pub struct FlightLanes<L: Lane> {
    pub rel_state: [L; 12],
    pub integ: [L; 6],
    pub filt: [L; 6],
    pub pref: [L; 4],
    pub itae: [L; 6],
    pub block: [L; 6],
    pub step: u32,
    pub flying: L::M,
    pub diverged: L::M,
    pub pruned: L::M,
    /// As f32: exact, since a flight has at most 2²⁴ steps.
    pub diverged_at: L,
    pub cost: L,
    pub rotor: [L; 4],
    /// Per lane: stop (`Pruned`) once the running weighted ITAE reaches
    /// this, checked every [`PRUNE_EVERY`] steps; +∞ (what `pack` sets)
    /// never stops, and with every lane at +∞ the check is not even made.
    pub threshold: L,
}

impl<L: Lane> FlightLanes<L> {
    /// Packs flights that are at the same step (one per lane).
    pub fn pack(states: &[FlightState]) -> FlightLanes<L> {
        assert!(states.len() == L::WIDTH, "one state per lane");
        let step = states[0].step;
        assert!(
            states
                .iter()
                .all(|s| s.step == step || s.status != Status::Flying),
            "lanes fly in lockstep"
        );
        let f = |get: &dyn Fn(&FlightState) -> f32| L::from_fn(|i| get(&states[i]));
        let arr =
            |get: &dyn Fn(&FlightState, usize) -> f32, j: usize| L::from_fn(|i| get(&states[i], j));
        // Masks come from comparisons, the only way the lane type makes them.
        let one_if =
            |status: Status| L::from_fn(|i| if states[i].status == status { 1.0 } else { 0.0 });
        let flying = one_if(Status::Flying).ge(L::splat(0.5));
        let diverged = one_if(Status::Diverged).ge(L::splat(0.5));
        let pruned = one_if(Status::Pruned).ge(L::splat(0.5));
        FlightLanes {
            rel_state: each(|j| arr(&|s, j| s.rel_state[j], j)),
            integ: each(|j| arr(&|s, j| s.integ[j], j)),
            filt: each(|j| arr(&|s, j| s.filt[j], j)),
            pref: each(|j| arr(&|s, j| s.pref[j], j)),
            itae: each(|j| arr(&|s, j| s.itae[j], j)),
            block: each(|j| arr(&|s, j| s.block[j], j)),
            step,
            flying,
            diverged,
            pruned,
            diverged_at: f(&|s| s.diverged_at as f32),
            cost: f(&|s| s.cost),
            rotor: each(|j| arr(&|s, j| s.rotor[j], j)),
            threshold: L::splat(f32::INFINITY),
        }
    }

    /// The same lanes with these pruning thresholds (one per lane).
    pub fn with_thresholds(self, threshold: L) -> FlightLanes<L> {
        FlightLanes { threshold, ..self }
    }

    /// Lane i as a [`FlightState`], exactly as the scalar kernel leaves it.
    pub fn unpack(&self, i: usize) -> FlightState {
        let status = if self.flying.lane(i) {
            Status::Flying
        } else if self.diverged.lane(i) {
            Status::Diverged
        } else if self.pruned.lane(i) {
            Status::Pruned
        } else {
            Status::Finished
        };
        let diverged_at = self.diverged_at.lane(i) as u32;
        FlightState {
            rel_state: self.rel_state.map(|v| v.lane(i)),
            integ: self.integ.map(|v| v.lane(i)),
            filt: self.filt.map(|v| v.lane(i)),
            pref: self.pref.map(|v| v.lane(i)),
            itae: self.itae.map(|v| v.lane(i)),
            block: self.block.map(|v| v.lane(i)),
            step: if status == Status::Diverged || status == Status::Pruned {
                diverged_at
            } else {
                self.step
            },
            status: status as u32,
            diverged_at,
            cost: self.cost.lane(i),
            rotor: self.rotor.map(|v| v.lane(i)),
        }
    }
}

/// What one step computed, for recording trajectories and training data.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample {
    /// Time at the step's start, s.
    pub t: f32,
    /// Plant state at the step's start in *absolute* coordinates: x y z (m),
    /// φ θ ψ (rad), vx vy vz (m/s), p q r (rad/s).
    pub state: [f32; 12],
    /// Raw references x y z (m), ψ (rad), and their prefiltered values.
    pub raw: [f32; 4],
    pub pref: [f32; 4],
    /// φ_d and θ_d from the outer loops, rad.
    pub phi_d: f32,
    pub theta_d: f32,
    /// Error, the signal of the D term (unit/s), and ∫e per channel.
    pub e: [f32; 6],
    pub de: [f32; 6],
    pub integ: [f32; 6],
    /// Channel commands: θ_d, φ_d (rad), z thrust without its m·g
    /// feed-forward (N), τφ, τθ, τψ (N·m).
    pub u: [f32; 6],
    /// T (N), τφ, τθ, τψ (N·m) after the actuator limits (and the lag).
    pub applied: [f32; 4],
    /// Rotor speeds ω₁…ω₄, rad/s: the lagging state, or the command.
    pub rotor: [f32; 4],
    /// The wind the step flies in, m/s, earth frame.
    pub wind: [f32; 3],
}

/// Receives every step's [`Sample`] of lane 0; `()` discards them (the batch path).
pub trait StepObserver {
    const ACTIVE: bool;
    fn sample(&mut self, s: &Sample);
}

impl StepObserver for () {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn sample(&mut self, _: &Sample) {}
}

impl<F: FnMut(&Sample)> StepObserver for F {
    const ACTIVE: bool = true;
    fn sample(&mut self, s: &Sample) {
        self(s)
    }
}

/// A kernel constant as a lane (every lane the same value).
#[inline(always)]
fn c<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// A flight at rest, hovering at the configured start.
pub fn init_state(fp: &FlightParams) -> FlightState {
    let mut st = FlightState::zeroed();
    st.rel_state[0] = fp.initial[0] - reference(fp, 0, 0.0);
    st.rel_state[1] = fp.initial[1] - reference(fp, 1, 0.0);
    st.rel_state[2] = fp.initial[2] - reference(fp, 2, 0.0);
    st.rel_state[5] = fp.initial[3];
    // φ, θ, vx, vy, vz, p, q, r.
    st.rel_state[3] = fp.initial_motion[0];
    st.rel_state[4] = fp.initial_motion[1];
    for i in 0..6 {
        st.rel_state[6 + i] = fp.initial_motion[2 + i];
    }
    // With motor lag the rotors start at the true plant's hover speed.
    if fp.inv_motor_tau != 0.0 {
        st.rotor = [fp.omega_hover; 4];
    }
    st.pref = [
        st.rel_state[0],
        st.rel_state[1],
        st.rel_state[2],
        fp.initial[3] - reference(fp, 3, 0.0),
    ];
    st
}

/// Raw reference of axis `i` (x, y, z, ψ) at time t (s).
#[inline(always)]
pub fn reference(fp: &FlightParams, i: usize, t: f32) -> f32 {
    let axis = &fp.reference[i];
    let stepped = select(0.0, 1.0, t >= axis[2]);
    let ramp = (t - axis[4]).max(0.0);
    let (sine, _) = sincos(axis[6] * t + axis[7]);
    o(o(axis[0] + axis[1] * stepped) + axis[3] * ramp) + axis[5] * sine
}

/// Exact increment r(t₁) − r(t₀) of axis `i` over step k (t₀ = k·dt,
/// t₁ = (k+1)·dt), computed without cancellation: the step's jump, the ramp's
/// slope·dt (or its part after ramp_at), and the sine's 2a·sin(ωdt/2)·cos(ω·t_mid + φ).
#[inline(always)]
pub fn reference_increment(fp: &FlightParams, i: usize, k: u32) -> f32 {
    let axis = &fp.reference[i];
    let t0 = o((k as f32) * fp.dt);
    let t1 = o(((k + 1) as f32) * fp.dt);
    let jump = axis[1] * (select(0.0, 1.0, t1 >= axis[2]) - select(0.0, 1.0, t0 >= axis[2]));
    let ramp = select(
        select(0.0, axis[3] * (t1 - axis[4]), t1 > axis[4]),
        axis[3] * fp.dt,
        t0 >= axis[4],
    );
    let t_mid = o(((k as f32) + 0.5) * fp.dt);
    let (_, cosine) = sincos(axis[6] * t_mid + axis[7]);
    o(jump + ramp) + axis[8] * cosine
}

/// The air a step flies through, held over the step like the control: the
/// wind w (m/s, earth frame) and c_d/m (1/s). `on` is false for the
/// paper's drag-free plant, whose lines are then exactly today's.
#[derive(Debug, Clone, Copy)]
pub struct Air {
    pub on: bool,
    pub wind: [f32; 3],
    pub cd_over_m: f32,
}

impl Air {
    /// No drag, no wind.
    pub const NONE: Air = Air {
        on: false,
        wind: [0.0; 3],
        cd_over_m: 0.0,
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
/// air held; with `air.on`, the drag c_d/m·(w − v) joins each v̇.
#[inline(always)]
fn deriv<L: Lane>(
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
    d
}

/// state + h·k, component by component.
#[inline(always)]
fn axpy<L: Lane>(state: &[L; 12], h: L, k: &[L; 12]) -> [L; 12] {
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

/// The controller's allocation (eq. 13–14): Ωs = Ma⁻¹U with the nominal
/// Ma, each ωᵢ² clamped to [0, ω_max²].
#[inline(always)]
fn omega_sq_command<L: Lane>(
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
/// eq. (13). Shared with the deployable controller (`deploy`).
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

/// What the true rotors produce (eq. 13, U = Ma·Ωs): T, τφ, τθ, τψ from ωᵢ².
#[inline(always)]
fn forces<L: Lane>(fp: &FlightParams, w: &[L; 4]) -> [L; 4] {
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
fn deriv_lag<L: Lane>(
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

/// Normalised membership values of one input's 3 Gaussian MFs, in the log
/// domain: exp(lᵢ − max l), so the largest is exactly 1 and far-out inputs
/// stay finite. `k(i)` is coefficient i of the block; the centres and widths
/// (1/(2σ²)) start at `centres` and `widths`.
#[inline(always)]
fn memberships<L: Lane>(x: L, k: &impl Fn(usize) -> L, centres: usize, widths: usize) -> [L; 3] {
    let d0 = x - k(centres);
    let d1 = x - k(centres + 1);
    let d2 = x - k(centres + 2);
    let l0 = -(o(d0 * d0) * k(widths));
    let l1 = -(o(d1 * d1) * k(widths + 1));
    let l2 = -(o(d2 * d2) * k(widths + 2));
    let m = l0.max(l1).max(l2);
    [exp(l0 - m), exp(l1 - m), exp(l2 - m)]
}

/// A 2-input, 3×3-rule first-order Sugeno ANFIS (kernel layout, see `anfis_layout`).
/// Weighted average Σ wᵢⱼ fᵢⱼ / Σ wᵢⱼ with wᵢⱼ = μᵢ(e)·νⱼ(ė), factored by rows.
#[inline(always)]
pub fn anfis<L: Lane>(block: &AnfisBlock, e: L, de: L) -> L {
    anfis_of(&|i| c::<L>(block[i]), e, de)
}

/// [`anfis`] with coefficient i of the block given by `k(i)` (the same in
/// every lane, or one particle's per lane).
#[inline(always)]
fn anfis_of<L: Lane>(k: &impl Fn(usize) -> L, e: L, de: L) -> L {
    let mu = memberships(e, k, E_CENTRES, E_WIDTHS);
    let nu = memberships(de, k, DE_CENTRES, DE_WIDTHS);
    // Rule r's consequent p·e + q·ė + r.
    let rule = |r: usize| {
        let at = CONSEQUENTS + 3 * r;
        o(k(at) * e + k(at + 1) * de) + k(at + 2)
    };
    let row0 = o(o(nu[0] * rule(0) + nu[1] * rule(1)) + nu[2] * rule(2));
    let row1 = o(o(nu[0] * rule(3) + nu[1] * rule(4)) + nu[2] * rule(5));
    let row2 = o(o(nu[0] * rule(6) + nu[1] * rule(7)) + nu[2] * rule(8));
    let num = o(o(mu[0] * row0 + mu[1] * row1) + mu[2] * row2);
    let den = o(o(mu[0] + mu[1]) + mu[2]) * o(o(nu[0] + nu[1]) + nu[2]);
    num / den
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
fn control<L: Lane, P: ControlSource<L>>(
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
    if fp.air != 0 || fp.noise != 0 || fp.inv_motor_tau != 0.0 {
        while st.flying.any() && st.step < end {
            step::<L, O, P, true>(fp, ctl, g, st, obs);
            if prune {
                prune_check(fp, st);
            }
        }
    } else {
        while st.flying.any() && st.step < end {
            step::<L, O, P, false>(fp, ctl, g, st, obs);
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
    o(o(
        o(o(o(wc(0) * itae(0) + wc(1) * itae(1)) + wc(2) * itae(2)) + wc(3) * itae(3))
            + wc(4) * itae(4),
    ) + wc(5) * itae(5))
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
    let out = st.flying & !inside(fp, &st.rel_state, st.rel_state[5] - c(rpsi));
    diverge(fp, st, out, fp.n_steps);
    let cost = weighted_itae(fp, st);
    let bad = st.flying & (cost.non_finite() | cost.ge(c(PENALTY)));
    diverge(fp, st, bad, fp.n_steps);
    st.cost = select(st.cost, cost, st.flying);
    st.flying = L::M::splat(false);
}

#[inline(always)]
fn step<L: Lane, O: StepObserver, P: ControlSource<L>, const REALISM: bool>(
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
    let out = st.flying & !inside(fp, &state, psi_rel);
    if out.any() {
        diverge(fp, st, out, k);
    }
    if !st.flying.any() {
        return;
    }
    // What the controller measures: the true x̃ ỹ z̃ φ θ ψ and ż, plus σ·n
    // when there is sensor noise (the same n for every lane: one scenario).
    let noise = REALISM && fp.noise != 0;
    let sensed: [L; 7] = if noise {
        let n = |ch: usize| {
            c::<L>(o(
                fp.noise_sigma[ch] * irwin_hall(fp.noise_seed, k, ch as u32)
            ))
        };
        let at = [0, 1, 2, 3, 4, 5, 8];
        each(|ch| o(state[at[ch]] + n(ch)))
    } else {
        [
            state[0], state[1], state[2], state[3], state[4], state[5], state[8],
        ]
    };
    let psi_ctrl = if noise { sensed[5] - c(rpsi) } else { psi_rel };
    // Prefilter (update, then use), as its distance to the raw reference.
    let keep = c::<L>(fp.prefilter_keep);
    let qx = keep * st.pref[0];
    let qy = keep * st.pref[1];
    let qz = keep * st.pref[2];
    let qpsi = keep * st.pref[3];

    let n_filt = c::<L>(fp.n_filter);
    let ex = qx - sensed[0];
    let dex = n_filt * (ex - st.filt[0]);
    let theta_d = control(fp, ctl, g, 0, ex, dex, st.integ[0]);
    let ey = qy - sensed[1];
    let dey = n_filt * (ey - st.filt[1]);
    let phi_d = control(fp, ctl, g, 1, ey, dey, st.integ[1]);
    let ez = qz - sensed[2];
    let dez = -sensed[6];
    let uz = control(fp, ctl, g, 2, ez, dez, st.integ[2]);
    let ephi = phi_d - sensed[3];
    let dephi = n_filt * (ephi - st.filt[3]);
    let tau_phi = control(fp, ctl, g, 3, ephi, dephi, st.integ[3]);
    let eth = theta_d - sensed[4];
    let deth = n_filt * (eth - st.filt[4]);
    let tau_theta = control(fp, ctl, g, 4, eth, deth, st.integ[4]);
    let epsi = qpsi - psi_ctrl;
    let depsi = n_filt * (epsi - st.filt[5]);
    let tau_psi = control(fp, ctl, g, 5, epsi, depsi, st.integ[5]);
    let thrust = c::<L>(o(fp.mass_ctrl * fp.g)) + uz;
    // A command that is not finite (an overflow in a flight about to leave
    // the envelope) ends the flight here, before it reaches the ω² clamp:
    // WGSL leaves min/max of NaN to the implementation (docs/design.md §13).
    let bad_cmd = st.flying
        & (theta_d.non_finite()
            | phi_d.non_finite()
            | uz.non_finite()
            | tau_phi.non_finite()
            | tau_theta.non_finite()
            | tau_psi.non_finite());
    if bad_cmd.any() {
        diverge(fp, st, bad_cmd, k);
        if !st.flying.any() {
            return;
        }
    }
    let live = st.flying;

    let omega_sq = omega_sq_command(fp, thrust, tau_phi, tau_theta, tau_psi);
    let lag = REALISM && fp.inv_motor_tau != 0.0;
    // Without lag the rotors are at their command; with it, at their state.
    let (u, omega_cmd) = if lag {
        let cmd = each_of(omega_sq, sqrt);
        (forces(fp, &each_of(st.rotor, |w| o(w * w))), cmd)
    } else {
        (forces(fp, &omega_sq), omega_sq)
    };
    let pay = t >= fp.t_payload;
    let inv_m_now = select(fp.inv_m, fp.inv_m_pay, pay);
    let inv_m = c(inv_m_now);
    let air = if REALISM && fp.air != 0 {
        Air {
            on: true,
            wind: [wind(fp, 0, t), wind(fp, 1, t), wind(fp, 2, t)],
            cd_over_m: o(fp.drag_translational * inv_m_now),
        }
    } else {
        Air::NONE
    };
    let inv_j = [
        c(select(fp.inv_jx, fp.inv_jx_pay, pay)),
        c(select(fp.inv_jy, fp.inv_jy_pay, pay)),
        c(select(fp.inv_jz, fp.inv_jz_pay, pay)),
    ];
    if O::ACTIVE {
        let raw = [
            reference(fp, 0, t),
            reference(fp, 1, t),
            reference(fp, 2, t),
            rpsi,
        ];
        let l0 = |v: L| v.lane(0);
        let mut abs = state.map(l0);
        abs[0] = raw[0] + abs[0];
        abs[1] = raw[1] + abs[1];
        abs[2] = raw[2] + abs[2];
        obs.sample(&Sample {
            t,
            state: abs,
            raw,
            pref: [
                raw[0] + l0(qx),
                raw[1] + l0(qy),
                raw[2] + l0(qz),
                rpsi + l0(qpsi),
            ],
            phi_d: l0(phi_d),
            theta_d: l0(theta_d),
            e: [ex, ey, ez, ephi, eth, epsi].map(l0),
            de: [dex, dey, dez, dephi, deth, depsi].map(l0),
            integ: st.integ.map(l0),
            u: [theta_d, phi_d, uz, tau_phi, tau_theta, tau_psi].map(l0),
            applied: u.map(l0),
            rotor: if lag {
                st.rotor.map(l0)
            } else {
                omega_sq.map(|w| sqrt(w).lane(0))
            },
            wind: air.wind,
        });
    }
    let (mut next, rotor_next) = if lag {
        rk4_lag(fp, &state, &st.rotor, &omega_cmd, inv_m, &inv_j, &air)
    } else {
        (rk4(fp, &state, &u, inv_m, &inv_j, &air), st.rotor)
    };
    let dx = reference_increment(fp, 0, k);
    let dy = reference_increment(fp, 1, k);
    let dz = reference_increment(fp, 2, k);
    let dpsi = reference_increment(fp, 3, k);
    next[0] = next[0] - c(dx);
    next[1] = next[1] - c(dy);
    next[2] = next[2] - c(dz);
    // A step whose result is not finite is not taken: the flight freezes
    // at its last finite state and counts as diverged after this step (the
    // step at which the envelope check would have found it), identically on
    // every backend.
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
    let keep_if = |new: L, old: L| select(old, new, live);
    st.rel_state = each(|i| keep_if(next[i], state[i]));

    let dt = c::<L>(fp.dt);
    let es = [ex, ey, ez, ephi, eth, epsi];
    st.integ = each(|i| keep_if(st.integ[i] + dt * es[i], st.integ[i]));
    // f ← f + dt·ė with ė = N·(e − f) from above: forward Euler of f' = N(e − f),
    // exact at DC. o(ė) keeps Mesa from seeing f + dt·N·(e − f), a lerp shape it
    // turns into flrp (rounded differently on llvmpipe). z has no filter.
    let des = [dex, dey, dez, dephi, deth, depsi];
    for i in [0, 1, 3, 4, 5] {
        st.filt[i] = keep_if(st.filt[i] + dt * o(des[i]), st.filt[i]);
    }
    let prefs = [qx - c(dx), qy - c(dy), qz - c(dz), qpsi - c(dpsi)];
    st.pref = each(|i| keep_if(prefs[i], st.pref[i]));

    // ITAE against the raw reference (φ, θ against their commands), left rule.
    let t_dt = c::<L>(o(t * fp.dt));
    let errs = [
        state[0],
        state[1],
        state[2],
        phi_d - state[3],
        theta_d - state[4],
        psi_rel,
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
    st.step = k + 1;
}
