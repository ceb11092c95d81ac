//! Where identification's replays are flown ([`crate::kernel::replay`]):
//! a batch of (hypothesis × window) pairs in, one cost per pair out, in
//! hypothesis-major order. The CPU replayer is the reference; the GPU one
//! (`gpu::replay`) gives the same bits on the software adapter
//! (tests/gpu.rs).

use crate::kernel::params::FlightParams;
use crate::kernel::replay::{replay, ReplayHypothesis, ReplaySample, ReplayWindow};
use anyhow::Result;
use rayon::prelude::*;

/// One replay batch: every hypothesis (its airframe's FlightParams and its
/// extras) over every window of the samples. Pair = hypothesis ×
/// windows.len() + window.
pub struct ReplayBatch<'a> {
    pub params: &'a [FlightParams],
    pub hypotheses: &'a [ReplayHypothesis],
    pub windows: &'a [ReplayWindow],
    pub samples: &'a [ReplaySample],
}

impl ReplayBatch<'_> {
    /// Replay steps a batch flies (each window's samples but its first, per
    /// hypothesis): what "particle-steps" counts for identification.
    pub fn steps(&self) -> u64 {
        let per: u64 = self.windows.iter().map(|w| w.len as u64 - 1).sum();
        per * self.params.len() as u64
    }
}

/// Flies replay batches.
pub trait Replayer {
    /// One cost per pair, hypothesis-major.
    fn replay(&mut self, batch: &ReplayBatch) -> Result<Vec<f32>>;
    /// "cpu: 2 threads", "gpu: llvmpipe (…)".
    fn describe(&self) -> String;
}

/// The reference: every pair on the CPU, in parallel with rayon.
pub struct CpuReplayer;

impl Replayer for CpuReplayer {
    fn replay(&mut self, b: &ReplayBatch) -> Result<Vec<f32>> {
        let nw = b.windows.len();
        Ok((0..b.params.len() * nw)
            .into_par_iter()
            .map(|p| {
                let h = p / nw;
                replay(
                    &b.params[h],
                    &b.hypotheses[h],
                    &b.windows[p % nw],
                    b.samples,
                )
            })
            .collect())
    }

    fn describe(&self) -> String {
        format!("cpu: {} threads", rayon::current_num_threads())
    }
}
