//! The CPU backend: the f32 kernel (`kernel::flight`) over all pairs in
//! parallel with rayon, eight flights of a scenario per [`F32x8`] group so
//! the vector units fly them in lockstep (AVX2 when the CPU has it, chosen at
//! run time). Lane i of a group computes exactly what the scalar reference
//! computes for that flight, so the bits depend neither on the lane width
//! nor on the thread count (tested).

use super::{Backend, Batch};
use crate::kernel::controller::{ParticleController, PerLane};
use crate::kernel::flight::{
    advance, advance_lanes, advance_lanes_with, init_state, FlightLanes, FlightState,
};
use crate::kernel::lane::{F32x8, Lane};
use crate::kernel::params::{FlightParams, Gains};
use anyhow::{Context, Result};
use bytemuck::Zeroable;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// How the CPU backend flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Width {
    /// One flight at a time (the plain reference).
    Scalar,
    /// Eight flights per group.
    Lanes8,
}

pub struct CpuBackend {
    pool: rayon::ThreadPool,
    width: Width,
    stop: Option<Arc<AtomicUsize>>,
}

impl CpuBackend {
    /// `threads` = 0: one per core. Flies 8-wide.
    pub fn new(threads: usize) -> Result<CpuBackend> {
        CpuBackend::with_width(threads, Width::Lanes8)
    }

    pub fn with_width(threads: usize, width: Width) -> Result<CpuBackend> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("cannot start CPU threads")?;
        Ok(CpuBackend {
            pool,
            width,
            stop: None,
        })
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
}

/// Flies eight pairs of one scenario; `gains` and `out` have 8 entries,
/// `ctl` 8 or none (the scenario's controller).
#[inline(always)]
fn fly8(
    fp: &FlightParams,
    gains: &[Gains; 8],
    ctl: Option<&[ParticleController; 8]>,
    out: &mut [FlightState; 8],
) {
    let g: [F32x8; 12] = std::array::from_fn(|d| F32x8::from_fn(|i| gains[i][d]));
    let init = init_state(fp);
    let mut l = FlightLanes::<F32x8>::pack(&[init; 8]);
    match ctl {
        None => advance_lanes(fp, &g, &mut l, fp.n_steps, &mut ()),
        Some(c) => {
            let per = PerLane::<F32x8>::pack(c);
            advance_lanes_with(fp, &per, &g, &mut l, fp.n_steps, &mut ())
        }
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = l.unpack(i);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fly8_avx2(
    p: &FlightParams,
    gains: &[Gains; 8],
    ctl: Option<&[ParticleController; 8]>,
    out: &mut [FlightState; 8],
) {
    fly8(p, gains, ctl, out)
}

fn fly8_dispatch(
    p: &FlightParams,
    gains: &[Gains; 8],
    ctl: Option<&[ParticleController; 8]>,
    out: &mut [FlightState; 8],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { fly8_avx2(p, gains, ctl, out) };
        return;
    }
    fly8(p, gains, ctl, out)
}

impl Backend for CpuBackend {
    fn set_stop(&mut self, flag: Option<Arc<AtomicUsize>>) {
        self.stop = flag;
    }

    fn describe(&self) -> String {
        let w = match self.width {
            Width::Scalar => "scalar",
            Width::Lanes8
                if cfg!(target_arch = "x86_64") && std::arch::is_x86_feature_detected!("avx2") =>
            {
                "8 lanes, avx2"
            }
            Width::Lanes8 => "8 lanes",
        };
        format!("cpu ({} threads, {w})", self.threads())
    }

    fn run(&mut self, batch: &Batch) -> Result<Vec<FlightState>> {
        batch.check()?;
        let n_scenarios = batch.scenarios.len();
        let n_particles = batch.gains.len();
        // With fewer than three particles most of a group of eight would fly
        // copies (validation flies one controller over many scenarios): one
        // flight at a time is then faster, with the same bits.
        if self.width == Width::Scalar || n_particles < 3 {
            return Ok(self.pool.install(|| {
                (0..batch.pairs())
                    .into_par_iter()
                    .map(|pair| {
                        let p = pair / n_scenarios;
                        let fp = batch.scenario_for(&batch.scenarios[pair % n_scenarios], p);
                        let mut st = init_state(&fp);
                        advance(&fp, &batch.gains[p], &mut st, fp.n_steps, &mut ());
                        st
                    })
                    .collect()
            }));
        }
        // Groups of eight particles of one scenario; the last group of each
        // scenario is padded by repeating its last particle (results dropped).
        let groups_per = n_particles.div_ceil(8);
        let stop = self.stop.as_deref();
        let stopped_now = || stop.is_some_and(|f| f.load(Ordering::Relaxed) != 0);
        let results: Vec<(usize, usize, [FlightState; 8])> = self.pool.install(|| {
            (0..n_scenarios * groups_per)
                .into_par_iter()
                .map(|gi| {
                    let (sc, grp) = (gi / groups_per, gi % groups_per);
                    let first = grp * 8;
                    let at = |i: usize| (first + i).min(n_particles - 1);
                    let gains: [Gains; 8] = std::array::from_fn(|i| batch.gains[at(i)]);
                    let ctl: Option<[ParticleController; 8]> = (!batch.controllers.is_empty())
                        .then(|| std::array::from_fn(|i| batch.controllers[at(i)]));
                    let mut out = [FlightState::zeroed(); 8];
                    if !stopped_now() {
                        fly8_dispatch(&batch.scenarios[sc], &gains, ctl.as_ref(), &mut out);
                    }
                    (sc, first, out)
                })
                .collect()
        });
        if let Some(f) = stop.filter(|_| stopped_now()) {
            return Err(super::stopped(f));
        }
        let mut states = vec![FlightState::zeroed(); batch.pairs()];
        for (sc, first, out) in results {
            for (i, st) in out.iter().enumerate() {
                if first + i < n_particles {
                    states[(first + i) * n_scenarios + sc] = *st;
                }
            }
        }
        Ok(states)
    }
}
