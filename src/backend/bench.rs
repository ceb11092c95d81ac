//! Throughput measurement: particle-steps per second (one RK4 step plus one
//! controller evaluation for one particle) of a backend on a batch of
//! ANFIS+I flights with gains spread around the trained controller.

use super::{Backend, Batch};
use crate::kernel::flight::{advance_lanes, init_state, FlightLanes};
use crate::kernel::lane::{op_counts, reset_counts, Counted};
use crate::kernel::params::{FlightParams, Gains};
use anyhow::Result;
use serde::Serialize;
use std::time::Instant;

/// One measurement.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    pub device: String,
    pub threads: usize,
    pub particles: usize,
    /// Scenarios every particle flies (1 unless an ensemble batch).
    pub scenarios: usize,
    pub steps: u32,
    pub seconds: f64,
    /// particles × scenarios / seconds.
    pub flights_per_s: f64,
    /// Steps actually flown (diverged flights stop early).
    pub particle_steps: u64,
    pub particle_steps_per_s: f64,
}

/// Gains in [0.5, 1.5]: almost every flight survives the whole horizon.
pub fn bench_swarm(n: usize, seed: u64) -> Vec<Gains> {
    super::compare::random_swarm(n, seed, 0.5, 1.5)
        .into_iter()
        .enumerate()
        .map(|(i, g)| {
            if i % 10 == 3 || i % 10 == 7 {
                [1.0; 12]
            } else {
                g
            }
        })
        .collect()
}

/// Times one batch of every particle in every scenario (after one small
/// warm-up batch).
pub fn measure(
    backend: &mut dyn Backend,
    threads: usize,
    scenarios: &[FlightParams],
    particles: usize,
) -> Result<Record> {
    let gains = bench_swarm(particles, 7);
    backend.run(&Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &scenarios[..1],
        gains: &gains[..particles.min(64)],
    })?;
    let t = Instant::now();
    let results = backend.run_results(&Batch {
        controllers: &[],
        thresholds: &[],
        scenarios,
        gains: &gains,
    })?;
    let seconds = t.elapsed().as_secs_f64();
    let flown: u64 = results.iter().map(|r| r.steps_flown() as u64).sum();
    Ok(Record {
        device: backend.describe(),
        threads,
        particles,
        scenarios: scenarios.len(),
        steps: scenarios[0].n_steps,
        seconds,
        flights_per_s: results.len() as f64 / seconds.max(1e-12),
        particle_steps: flown,
        particle_steps_per_s: flown as f64 / seconds.max(1e-12),
    })
}

/// Lane operations of one particle-step of `params` (add/sub, mul, div,
/// other), counted over `steps` steps of one flight with unit gains. The
/// per-step scalar work shared by every flight of a scenario (time,
/// references) is not included.
pub fn ops_per_step(params: &FlightParams, steps: u32) -> [f64; 4] {
    let g = [Counted(1.0); 12];
    let mut l = FlightLanes::<Counted>::pack(&[init_state(params)]);
    reset_counts();
    let steps = steps.min(params.n_steps).max(1);
    advance_lanes(params, &g, &mut l, steps, &mut ());
    op_counts().map(|v| v as f64 / steps as f64)
}
