//! The CPU backend: the f32 kernel (`kernel::flight`) over all pairs in
//! parallel with rayon, the flights of a scenario in groups the vector units
//! fly in lockstep: eight per [`F32x8`] group, compiled for AVX2 where the
//! CPU has it (checked at run time). Lane i of a group computes exactly what
//! the scalar reference computes for that flight, so the bits depend
//! neither on the lane width nor on the thread count (tested).
//!
//! There is no 16-lane AVX-512 type any more: as written (arrays of lanes,
//! masks as lane words) it flew at half the 8-lane rate on both AVX-512
//! CPUs it was measured on (Zen 4: 6.3 vs 15.2 M particle-steps/s; an Intel
//! Xeon: 5.2 vs 11.0 on one thread), its 512-bit values moving through
//! memory. Making it pay needs mask registers and inlined lane operations,
//! checked on an AVX-512 machine, which this project's machines are not;
//! so there is no such type: it would only cost build time and be slower
//! where it runs.

use super::{Backend, Batch};
use crate::kernel::controller::{ParticleController, PerLane};
use crate::kernel::flight::{
    advance_lanes, advance_lanes_with, init_state, FlightLanes, FlightState,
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
    /// Eight flights per group (AVX2 when the CPU has it).
    Lanes8,
}

impl Width {
    /// The groups of `lanes` flights (1 or 8).
    pub fn of(lanes: usize) -> Option<Width> {
        [Width::Scalar, Width::Lanes8]
            .into_iter()
            .find(|w| w.lanes() == lanes)
    }

    /// Flights per group.
    pub fn lanes(self) -> usize {
        match self {
            Width::Scalar => 1,
            Width::Lanes8 => 8,
        }
    }
}

pub struct CpuBackend {
    pool: rayon::ThreadPool,
    width: Width,
    stop: Option<Arc<AtomicUsize>>,
    /// Steps a pruning batch's lane groups fly between repackings.
    repack_steps: u32,
}

impl CpuBackend {
    /// `threads` = 0: one per core. Flies 8-lane groups.
    pub fn new(threads: usize) -> Result<CpuBackend> {
        CpuBackend::with_width(threads, Width::Lanes8)
    }

    pub fn with_width(threads: usize, width: Width) -> Result<CpuBackend> {
        crate::limits::admit_threads("--threads", threads).map_err(crate::error::bad_input)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("cannot start CPU threads")?;
        Ok(CpuBackend {
            pool,
            width,
            stop: None,
            repack_steps: REPACK_STEPS,
        })
    }

    /// Repack a pruning batch's flights every `steps` steps (at least 1;
    /// `bench --tune --repack-steps` measures the period). The bits do not
    /// depend on it.
    pub fn with_repack_steps(mut self, steps: u32) -> CpuBackend {
        self.repack_steps = steps.max(1);
        self
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
}

/// Flies `L::WIDTH` flights of one scenario for up to `steps` steps from
/// `states` (one per lane, all at the same step or ended; written back);
/// `gains` and `thr` have one entry per lane, `ctl` one per lane or none
/// (the scenario's controller).
#[inline(always)]
fn fly_group<L: Lane>(
    fp: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    thr: &[f32],
    states: &mut [FlightState],
    steps: u32,
) {
    let g: [L; 12] = std::array::from_fn(|d| L::from_fn(|i| gains[i][d]));
    let mut l = FlightLanes::<L>::pack(states).with_thresholds(L::from_fn(|i| thr[i]));
    match ctl {
        None => advance_lanes(fp, &g, &mut l, steps, &mut ()),
        Some(c) => {
            let per = PerLane::<L>::pack(c);
            advance_lanes_with(fp, &per, &g, &mut l, steps, &mut ())
        }
    }
    for (i, o) in states.iter_mut().enumerate() {
        *o = l.unpack(i);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fly8_avx2(
    p: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    thr: &[f32],
    states: &mut [FlightState],
    steps: u32,
) {
    fly_group::<F32x8>(p, gains, ctl, thr, states, steps)
}

/// Flies one group of 8 lanes with the widest instructions the CPU has
/// for it.
fn fly_dispatch(
    p: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    thr: &[f32],
    states: &mut [FlightState],
    steps: u32,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { fly8_avx2(p, gains, ctl, thr, states, steps) };
            return;
        }
    }
    fly_group::<F32x8>(p, gains, ctl, thr, states, steps)
}

/// Steps a pruning batch's lane groups fly before they are repacked, by
/// default (docs/measurements.md, "Pruning that pays": the period measured).
pub const REPACK_STEPS: u32 = 1000;

impl CpuBackend {
    /// A batch with pruning thresholds: every scenario's flights in groups
    /// of 8, flown `repack_steps` ([`REPACK_STEPS`]) at a time; between chunks the flights
    /// still flying are packed into full groups again, so a flight that
    /// was pruned (or diverged) frees its lane instead of idling it until
    /// its group ends. A flight's bits do not depend on its group or on
    /// the chunking (its whole state is its `FlightState`).
    fn run_repacked(&mut self, batch: &Batch) -> Result<Vec<FlightState>> {
        let (ns, np) = (batch.scenarios.len(), batch.gains.len());
        let w = self.width.lanes();
        let mut states: Vec<FlightState> = (0..batch.pairs())
            .map(|pair| init_state(&batch.scenarios[pair % ns]))
            .collect();
        let stop = self.stop.as_deref();
        let period = self.repack_steps;
        loop {
            let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
            for sc in 0..ns {
                let flying: Vec<usize> = (0..np)
                    .map(|p| p * ns + sc)
                    .filter(|&q| states[q].status == crate::kernel::flight::Status::Flying)
                    .collect();
                groups.extend(flying.chunks(w).map(|c| (sc, c.to_vec())));
            }
            if groups.is_empty() {
                return Ok(states);
            }
            if let Some(f) = stop.filter(|f| f.load(Ordering::Relaxed) != 0) {
                return Err(super::stopped(f));
            }
            let now = &states;
            let flown: Vec<(Vec<usize>, Vec<FlightState>)> = self.pool.install(|| {
                groups
                    .into_par_iter()
                    .map(|(sc, pairs)| {
                        // A short group is padded by repeating its last flight.
                        let at = |i: usize| pairs[i.min(pairs.len() - 1)];
                        let gains: Vec<Gains> = (0..w).map(|i| batch.gains[at(i) / ns]).collect();
                        let thr: Vec<f32> = (0..w).map(|i| batch.threshold(at(i))).collect();
                        let ctl: Option<Vec<ParticleController>> = (!batch.controllers.is_empty())
                            .then(|| (0..w).map(|i| batch.controllers[at(i) / ns]).collect());
                        let mut st: Vec<FlightState> = (0..w).map(|i| now[at(i)]).collect();
                        let fp = &batch.scenarios[sc];
                        fly_dispatch(fp, &gains, ctl.as_deref(), &thr, &mut st, period);
                        (pairs, st)
                    })
                    .collect()
            });
            for (pairs, st) in flown {
                for (q, s) in pairs.into_iter().zip(st) {
                    states[q] = s;
                }
            }
        }
    }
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
        // With fewer than three particles most of a lane group would fly
        // copies (validation flies one controller over many scenarios): one
        // flight at a time is then faster, with the same bits.
        if self.width == Width::Scalar || n_particles < 3 {
            return Ok(self.pool.install(|| {
                (0..batch.pairs())
                    .into_par_iter()
                    .map(|pair| {
                        let p = pair / n_scenarios;
                        let fp = batch.scenario_for(&batch.scenarios[pair % n_scenarios], p);
                        let init = FlightLanes::<f32>::pack(&[init_state(&fp)]);
                        let mut l = init.with_thresholds(batch.threshold(pair));
                        advance_lanes(&fp, &batch.gains[p], &mut l, fp.n_steps, &mut ());
                        l.unpack(0)
                    })
                    .collect()
            }));
        }
        if !batch.thresholds.is_empty() {
            return self.run_repacked(batch);
        }
        // Groups of `w` particles of one scenario; the last group of each
        // scenario is padded by repeating its last particle (results dropped).
        let w = self.width.lanes();
        let groups_per = n_particles.div_ceil(w);
        let stop = self.stop.as_deref();
        let stopped_now = || stop.is_some_and(|f| f.load(Ordering::Relaxed) != 0);
        let results: Vec<(usize, usize, Vec<FlightState>)> = self.pool.install(|| {
            (0..n_scenarios * groups_per)
                .into_par_iter()
                .map(|gi| {
                    let (sc, grp) = (gi / groups_per, gi % groups_per);
                    let first = grp * w;
                    let at = |i: usize| (first + i).min(n_particles - 1);
                    let gains: Vec<Gains> = (0..w).map(|i| batch.gains[at(i)]).collect();
                    let thr = vec![f32::INFINITY; w];
                    let ctl: Option<Vec<ParticleController>> = (!batch.controllers.is_empty())
                        .then(|| (0..w).map(|i| batch.controllers[at(i)]).collect());
                    let fp = &batch.scenarios[sc];
                    let mut out = vec![init_state(fp); w];
                    if !stopped_now() {
                        fly_dispatch(fp, &gains, ctl.as_deref(), &thr, &mut out, fp.n_steps);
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
