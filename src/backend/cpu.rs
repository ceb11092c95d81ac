//! The CPU backend: the f32 kernel (`kernel::flight`) over all pairs in
//! parallel with rayon, the flights of a scenario in groups the vector units
//! fly in lockstep: sixteen per [`F32x16`] group with AVX-512, eight per
//! [`F32x8`] group with AVX2 (the widest the CPU has, chosen at run time).
//! Lane i of a group computes exactly what the scalar reference computes for
//! that flight, so the bits depend neither on the lane width nor on the
//! thread count (tested).

use super::{Backend, Batch};
use crate::kernel::controller::{ParticleController, PerLane};
use crate::kernel::flight::{
    advance, advance_lanes, advance_lanes_with, init_state, FlightLanes, FlightState,
};
use crate::kernel::lane::{F32x16, F32x8, Lane};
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
    /// Sixteen flights per group (AVX-512 when the CPU has it).
    Lanes16,
}

impl Width {
    /// The groups of `lanes` flights (1, 8 or 16).
    pub fn of(lanes: usize) -> Option<Width> {
        [Width::Scalar, Width::Lanes8, Width::Lanes16]
            .into_iter()
            .find(|w| w.lanes() == lanes)
    }

    /// Flights per group.
    pub fn lanes(self) -> usize {
        match self {
            Width::Scalar => 1,
            Width::Lanes8 => 8,
            Width::Lanes16 => 16,
        }
    }
}

pub struct CpuBackend {
    pool: rayon::ThreadPool,
    width: Width,
    stop: Option<Arc<AtomicUsize>>,
}

impl CpuBackend {
    /// `threads` = 0: one per core. Flies 8-lane groups: on this project's
    /// AMD EPYC (Zen 4, AVX-512 double-pumped) 16-lane AVX-512 groups flew
    /// at 0.7× the AVX2 rate (`bench --cpu-lanes 8,16`), so the wider type is
    /// there to be chosen (`Width::Lanes16`), not the default.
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

/// Flies `L::WIDTH` pairs of one scenario; `gains` and `out` have one entry
/// per lane, `ctl` one per lane or none (the scenario's controller).
#[inline(always)]
fn fly_group<L: Lane>(
    fp: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    out: &mut [FlightState],
) {
    let g: [L; 12] = std::array::from_fn(|d| L::from_fn(|i| gains[i][d]));
    let init = vec![init_state(fp); L::WIDTH];
    let mut l = FlightLanes::<L>::pack(&init);
    match ctl {
        None => advance_lanes(fp, &g, &mut l, fp.n_steps, &mut ()),
        Some(c) => {
            let per = PerLane::<L>::pack(c);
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
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    out: &mut [FlightState],
) {
    fly_group::<F32x8>(p, gains, ctl, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn fly16_avx512(
    p: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    out: &mut [FlightState],
) {
    fly_group::<F32x16>(p, gains, ctl, out)
}

/// Whether this CPU runs 16-lane AVX-512 groups.
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Flies one group of `width` (8 or 16) lanes with the widest instructions
/// the CPU has for it.
fn fly_dispatch(
    width: usize,
    p: &FlightParams,
    gains: &[Gains],
    ctl: Option<&[ParticleController]>,
    out: &mut [FlightState],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if width == 16 && has_avx512() {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            unsafe { fly16_avx512(p, gains, ctl, out) };
            return;
        }
        if width == 8 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { fly8_avx2(p, gains, ctl, out) };
            return;
        }
    }
    match width {
        16 => fly_group::<F32x16>(p, gains, ctl, out),
        _ => fly_group::<F32x8>(p, gains, ctl, out),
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
            Width::Lanes16 if has_avx512() => "16 lanes, avx512",
            Width::Lanes16 => "16 lanes",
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
                        let mut st = init_state(&fp);
                        advance(&fp, &batch.gains[p], &mut st, fp.n_steps, &mut ());
                        st
                    })
                    .collect()
            }));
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
                    let ctl: Option<Vec<ParticleController>> = (!batch.controllers.is_empty())
                        .then(|| (0..w).map(|i| batch.controllers[at(i)]).collect());
                    let mut out = vec![FlightState::zeroed(); w];
                    if !stopped_now() {
                        fly_dispatch(w, &batch.scenarios[sc], &gains, ctl.as_deref(), &mut out);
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
