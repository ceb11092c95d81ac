//! Where flights are flown. One interface, [`Backend`]: a batch of
//! (particle × scenario) pairs in, each pair's final [`FlightState`] (cost,
//! status, state) out. The CPU backend is the reference; the GPU backend
//! (`gpu`) must give the same bits on the software adapter (docs/design.md §8);
//! [`compare`] says how far two backends' results are apart, [`bench`] how
//! fast a backend flies. This layer knows the kernel, not the controllers.

pub mod bench;
pub mod compare;
pub mod cpu;
pub mod device;
pub mod gpu;
pub mod replay;
pub mod spirv;
pub mod wgsl_prelude;

use crate::kernel::controller::ParticleController;
use crate::kernel::flight::FlightState;
use crate::kernel::params::{FlightParams, Gains};
use anyhow::Result;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// A batch: every particle's gains flown in every scenario. Pair index =
/// particle × scenarios.len() + scenario.
pub struct Batch<'a> {
    pub scenarios: &'a [FlightParams],
    pub gains: &'a [Gains],
    /// Empty: every particle flies the scenario's PID gains and ANFIS (the
    /// paper's scaling space). Else one per particle, flown in place of the
    /// scenario's (the `pid` and `anfis` spaces).
    pub controllers: &'a [ParticleController],
    /// Empty: every flight flies to the end. Else one per pair (pair
    /// order): the flight may stop, `Pruned`, once its running weighted ITAE
    /// reaches it (+∞: never).
    pub thresholds: &'a [f32],
}

impl<'a> Batch<'a> {
    /// Every particle's gains in every scenario, with the scenarios' controllers.
    pub fn new(scenarios: &'a [FlightParams], gains: &'a [Gains]) -> Batch<'a> {
        Batch {
            scenarios,
            gains,
            controllers: &[],
            thresholds: &[],
        }
    }

    /// One controller per particle (there must be one per gain set).
    pub fn with_controllers(self, controllers: &'a [ParticleController]) -> Batch<'a> {
        Batch {
            controllers,
            ..self
        }
    }

    /// A pruning threshold per pair (there must be one per pair).
    pub fn with_thresholds(self, thresholds: &'a [f32]) -> Batch<'a> {
        Batch { thresholds, ..self }
    }

    /// Pair `pair`'s pruning threshold (+∞ without thresholds).
    pub fn threshold(&self, pair: usize) -> f32 {
        self.thresholds.get(pair).copied().unwrap_or(f32::INFINITY)
    }

    /// The controller particle `p` flies in scenario `fp`.
    pub fn scenario_for(&self, fp: &FlightParams, p: usize) -> FlightParams {
        match self.controllers.get(p) {
            Some(c) => c.apply(fp),
            None => *fp,
        }
    }

    /// The batch is well formed: one controller per particle, or none.
    pub fn check(&self) -> Result<()> {
        if !self.controllers.is_empty() && self.controllers.len() != self.gains.len() {
            anyhow::bail!(
                "{} controllers for {} particles (one each, or none)",
                self.controllers.len(),
                self.gains.len()
            );
        }
        if !self.thresholds.is_empty() && self.thresholds.len() != self.pairs() {
            anyhow::bail!(
                "{} pruning thresholds for {} flights (one each, or none)",
                self.thresholds.len(),
                self.pairs()
            );
        }
        if self.thresholds.iter().any(|t| t.is_nan()) {
            anyhow::bail!("a pruning threshold is NaN");
        }
        Ok(())
    }

    pub fn pairs(&self) -> usize {
        self.scenarios.len() * self.gains.len()
    }
}

/// What the swarm needs of a flight. Keep in sync with the `results` buffer
/// in shaders/flight.wgsl (vec4<u32>: cost bits, status, step, diverged_at).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FlightResult {
    pub cost: f32,
    pub status: u32,
    pub step: u32,
    pub diverged_at: u32,
}

const _: () = assert!(std::mem::size_of::<FlightResult>() == 16);

impl FlightResult {
    /// Steps actually flown: up to the divergence, else up to `step`.
    pub fn steps_flown(&self) -> u32 {
        crate::kernel::flight::steps_flown(self.status, self.step, self.diverged_at)
    }
}

impl From<&FlightState> for FlightResult {
    fn from(s: &FlightState) -> FlightResult {
        FlightResult {
            cost: s.cost,
            status: s.status,
            step: s.step,
            diverged_at: s.diverged_at,
        }
    }
}

pub trait Backend {
    /// A one-line description (device, threads).
    fn describe(&self) -> String;
    /// Flies every pair to the end and returns the final states.
    fn run(&mut self, batch: &Batch) -> Result<Vec<FlightState>>;
    /// Flies every pair and returns only what the swarm needs; the GPU reads
    /// back 16 bytes per flight instead of the 176-byte state.
    fn run_results(&mut self, batch: &Batch) -> Result<Vec<FlightResult>> {
        Ok(self.run(batch)?.iter().map(FlightResult::from).collect())
    }
    /// A flag a signal handler sets to a signal number: a batch in flight
    /// then stops early with [`crate::error::Interrupted`] (whose message
    /// the caller fills in). The CPU checks it per group of eight flights,
    /// the GPU between dispatches. `None` (the default) never stops.
    fn set_stop(&mut self, _flag: Option<Arc<AtomicUsize>>) {}
}

/// The error a backend returns when its stop flag was set mid-batch.
pub(crate) fn stopped(flag: &AtomicUsize) -> anyhow::Error {
    crate::error::Interrupted {
        signal: flag.load(Ordering::SeqCst) as i32,
        message: String::new(),
    }
    .into()
}
