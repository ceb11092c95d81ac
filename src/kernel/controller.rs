//! Per-particle controller parameters (docs/design.md §12's `pid` and `anfis` search
//! spaces): each particle brings its own PID gains and its own four ANFIS
//! instead of the scenario's.
//!
//! [`ParticleController`] is declared once, here; the shader's struct is
//! generated from it (shaders/generated.wgsl; `tests/gpu.rs` checks the
//! offsets against naga's). The shader copies a
//! particle's block over its function-local copy of the scenario's
//! `FlightParams` (`pid`, `anfis`) when the pipeline's `PER_PARTICLE`
//! override is on, so the controller code reads the same fields either way.
//! The CPU twin is [`ControlSource`]: the kernel's `control()` reads PID gains
//! and ANFIS coefficients through it, either from the scenario ([`Shared`],
//! compiled to exactly the code the paper's path always ran) or lane by lane
//! ([`PerLane`], eight particles of one scenario in lockstep).

use super::anfis_layout::{AnfisBlock, ANFIS_FLOATS, NO_ANFIS};
use super::lane::{each, Lane};
use super::params::FlightParams;
use bytemuck::{Pod, Zeroable};

crate::kernel::wgsl::wgsl_struct! {
    /// One particle's controller, declared here for both sides
    /// (`wgsl_struct!`: the shader's copy is generated).
    #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
    pub struct ParticleController {
        /// Per channel x, y, z, φ, θ, ψ: kp, ki, kd, pad (the layout of
        /// [`FlightParams::pid`]; signs as Table 4's, y mirrored).
        pub pid: [[f32; 4]; 6],
        /// Per family xy, z, att, yaw, in kernel layout (`anfis_layout`).
        pub anfis: [AnfisBlock; 4],
        /// The Crazyflie cascade's gains and thrust base (the layout of
        /// [`FlightParams::firmware`]).
        pub firmware: [[f32; 4]; 13],
    }
}

const _: () =
    assert!(std::mem::size_of::<ParticleController>() == 4 * (24 + 4 * ANFIS_FLOATS + 52));

impl ParticleController {
    /// The scenario's own controller (what a particle without one flies).
    pub fn of(fp: &FlightParams) -> ParticleController {
        ParticleController {
            pid: fp.pid,
            anfis: fp.anfis,
            firmware: fp.firmware,
        }
    }

    /// `fp` with this controller in place of its own: what the shader flies,
    /// and what the CPU's one-flight path flies.
    pub fn apply(&self, fp: &FlightParams) -> FlightParams {
        FlightParams {
            pid: self.pid,
            anfis: self.anfis,
            firmware: self.firmware,
            ..*fp
        }
    }
}

impl Default for ParticleController {
    fn default() -> Self {
        ParticleController {
            pid: [[0.0; 4]; 6],
            anfis: [NO_ANFIS; 4],
            firmware: [[0.0; 4]; 13],
        }
    }
}

/// Where `control()` reads its PID gains and ANFIS coefficients.
pub trait ControlSource<L: Lane> {
    /// kp, ki, kd of channel `ch`.
    fn pid(&self, fp: &FlightParams, ch: usize) -> [L; 3];
    /// Coefficient `i` of family `fam`'s ANFIS block.
    fn anfis(&self, fp: &FlightParams, fam: usize, i: usize) -> L;
    /// Row `row` of the Crazyflie block ([`FlightParams::firmware`]).
    fn firmware(&self, fp: &FlightParams, row: usize) -> [L; 4];
}

/// The scenario's controller, the same in every lane (the paper's path).
pub struct Shared;

impl<L: Lane> ControlSource<L> for Shared {
    #[inline(always)]
    fn pid(&self, fp: &FlightParams, ch: usize) -> [L; 3] {
        let [kp, ki, kd, _] = fp.pid[ch];
        [L::splat(kp), L::splat(ki), L::splat(kd)]
    }
    #[inline(always)]
    fn anfis(&self, fp: &FlightParams, fam: usize, i: usize) -> L {
        L::splat(fp.anfis[fam][i])
    }
    #[inline(always)]
    fn firmware(&self, fp: &FlightParams, row: usize) -> [L; 4] {
        fp.firmware[row].map(L::splat)
    }
}

/// One controller per lane.
pub struct PerLane<L: Lane> {
    pub pid: [[L; 3]; 6],
    pub anfis: [[L; ANFIS_FLOATS]; 4],
    pub firmware: [[L; 4]; 13],
}

impl<L: Lane> PerLane<L> {
    /// Lane i flies `ctl[i]`; `ctl` has `L::WIDTH` entries.
    pub fn pack(ctl: &[ParticleController]) -> PerLane<L> {
        assert!(ctl.len() == L::WIDTH, "one controller per lane");
        PerLane {
            pid: each(|ch| each(|k| L::from_fn(|i| ctl[i].pid[ch][k]))),
            anfis: each(|f| each(|j| L::from_fn(|i| ctl[i].anfis[f][j]))),
            firmware: each(|r| each(|k| L::from_fn(|i| ctl[i].firmware[r][k]))),
        }
    }
}

impl<L: Lane> ControlSource<L> for PerLane<L> {
    #[inline(always)]
    fn pid(&self, _: &FlightParams, ch: usize) -> [L; 3] {
        self.pid[ch]
    }
    #[inline(always)]
    fn anfis(&self, _: &FlightParams, fam: usize, i: usize) -> L {
        self.anfis[fam][i]
    }
    #[inline(always)]
    fn firmware(&self, _: &FlightParams, row: usize) -> [L; 4] {
        self.firmware[row]
    }
}
