//! A flight's state between chunks and as the lanes fly it: [`Status`],
//! [`FlightState`] (shared with the shader), [`FlightLanes`], the recorded
//! [`Sample`], and the start of a flight ([`init_state`]). Shader section: `state`.

use super::fmath::select;
use super::lane::{each, Lane, Mask};
use super::params::{FlightParams, POSITION};
use super::reference::reference;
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

/// Slots of `FlightState::firmware`: a firmware cascade's own state, then
/// the cost penalties' running values, which the cascades carry and never
/// read (`kernel::flight`'s `penalize`): the largest overshoot of x, y, z,
/// ψ past its new setpoint (4 slots from `OVERSHOOT`: the running peak of
/// sign·(measured − setpoint) from the step on, from −[`PEAK_START`]),
/// the weighted time saturated or over-tilted (`PENALTY_TIME`), each
/// axis's time between 10 % and 90 % of its step (`RISE`) and its signed
/// count of swings past the band (`CROSSINGS`: |n| swings, n > 0 when the
/// last was above the setpoint).
pub const FIRMWARE_SLOTS: usize = 72;
pub const OVERSHOOT: usize = 59;
pub const PENALTY_TIME: usize = 63;
pub const RISE: usize = 64;
pub const CROSSINGS: usize = 68;
/// Where the overshoot slots start: below every step's −|step|, so the
/// running peak is the progress itself (the overshoot penalty reads only
/// its part past the allowance, so it is what a peak from 0 gave).
pub const PEAK_START: f32 = 1.0e30;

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
        /// The cascade's commands θ_d, φ_d, u_z, τφ, τθ, τψ as its loops
        /// last set them, held between their ticks (airframe path), 2 pads.
        pub hold: [f32; 8],
        /// A firmware cascade's state, in its own layout
        /// (`kernel::cascades::crazyflie`'s or `::px4`'s: integrals,
        /// filters, the setpoints and commands its loops hold), and in the
        /// last slots from [`OVERSHOOT`] the cost penalties' running values;
        /// zeros on the paper's cascade.
        pub firmware: [f32; FIRMWARE_SLOTS],
        /// Rotor speeds ω₁…ω₄, rad/s, with motor lag (0 without: the rotors
        /// then follow their command at once); on the airframe path each
        /// rotor's output in its motor model's unit (ω, or the linear command).
        pub rotor: [f32; 4] => "vec4<f32>",
    }
}

const _: () = assert!(std::mem::size_of::<FlightState>() == 512);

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
    pub hold: [L; 6],
    /// The Crazyflie cascade's state ([`FlightState::firmware`]).
    pub firmware: [L; FIRMWARE_SLOTS],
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
            hold: each(|j| arr(&|s, j| s.hold[j], j)),
            firmware: each(|j| arr(&|s, j| s.firmware[j], j)),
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
            hold: {
                let mut h = [0.0; 8];
                for (d, v) in h.iter_mut().zip(&self.hold) {
                    *d = v.lane(i);
                }
                h
            },
            firmware: self.firmware.map(|v| v.lane(i)),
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

/// A flight at rest, hovering at the configured start.
pub fn init_state(fp: &FlightParams) -> FlightState {
    let mut st = FlightState::zeroed();
    // Below the position level the position is flown absolutely.
    let r = |i: usize| select(reference(fp, i, 0.0), 0.0, fp.level != POSITION);
    st.rel_state[0] = fp.initial[0] - r(0);
    st.rel_state[1] = fp.initial[1] - r(1);
    st.rel_state[2] = fp.initial[2] - r(2);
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
    // On the airframe path the rotors start at the true vehicle's hover.
    if fp.airframe != 0 {
        st.rotor = fp.rotor_hover;
    }
    st.pref = [
        st.rel_state[0],
        st.rel_state[1],
        st.rel_state[2],
        fp.initial[3] - reference(fp, 3, 0.0),
    ];
    if fp.penalties != 0 {
        for i in 0..4 {
            st.firmware[OVERSHOOT + i] = -PEAK_START;
        }
    }
    st
}
