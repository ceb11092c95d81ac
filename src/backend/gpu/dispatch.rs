//! Flying a batch on the GPU: the batch's bindings written once, its pairs
//! in chunks of one dispatch grid, each flown in dispatches of
//! `chunk_steps` steps with the flights still flying compacted between
//! them, and read back; then the results put back in the batch's pair
//! order and checked complete.

use super::buffers::{CONTROLLER, PARAMS, RESULT, STATE};
use super::pipelines::{build_pipeline, terms};
use super::{Dispatch, GpuBackend};
use crate::backend::Batch;
use crate::kernel::flight::Status;
use anyhow::{anyhow, bail, Result};

impl GpuBackend {
    /// Flies the whole batch in pair chunks; returns the read-back bytes.
    pub(super) fn fly(&mut self, batch: &Batch, full: bool) -> Result<Vec<u8>> {
        let pairs = batch.pairs();
        if pairs == 0 {
            return Ok(Vec::new());
        }
        batch.check()?;
        // The largest per-particle binding: the gains, or the controllers.
        let per_particle = if batch.controllers.is_empty() {
            48
        } else {
            CONTROLLER
        };
        let gains_bytes = batch.gains.len() as u64 * per_particle;
        let params_bytes = batch.scenarios.len() as u64 * PARAMS;
        if gains_bytes.max(params_bytes) > self.max_binding {
            return Err(crate::error::bad(format!(
                "{} particles × {} scenarios exceed {}'s {} MiB storage binding (at most {} particles); split the swarm or use --device cpu",
                batch.gains.len(),
                batch.scenarios.len(),
                self.info.name,
                self.max_binding >> 20,
                self.max_binding / per_particle
            )));
        }
        if pairs > u32::MAX as usize {
            bail!("{pairs} flights exceed one batch (at most {})", u32::MAX);
        }
        let chunk = self.pairs_per_dispatch().min(pairs);
        self.ensure_buffers(batch.scenarios.len(), batch.gains.len(), chunk);
        let b = self.buffers.as_ref().expect("allocated above");
        self.queue
            .write_buffer(&b.params, 0, bytemuck::cast_slice(batch.scenarios));
        self.queue
            .write_buffer(&b.gains, 0, bytemuck::cast_slice(batch.gains));
        if !batch.controllers.is_empty() {
            self.queue
                .write_buffer(&b.controllers, 0, bytemuck::cast_slice(batch.controllers));
        }
        let n_steps = batch.scenarios.iter().map(|p| p.n_steps).max().unwrap_or(0);
        let mut out = Vec::with_capacity(
            pairs
                * if full {
                    STATE as usize
                } else {
                    RESULT as usize
                },
        );
        let mut first = 0;
        while first < pairs {
            let n = chunk.min(pairs - first);
            out.extend(self.run_chunk(batch, first, n, n_steps, full)?);
            first += n;
        }
        Ok(out)
    }

    /// Flies slots [first, first + n) and reads back their final states
    /// (`full`) or only their results, as raw bytes.
    ///
    /// One dispatch of `chunk_steps` steps at a time: after each, the
    /// results are read back and the slots still flying are compacted into
    /// the `live` list the next dispatch's invocations fly, so a flight
    /// that stopped early (pruned, diverged) gives its invocation back
    /// instead of idling in its SIMD group until the group's last flight
    /// ends — the host-side twin of the CPU's repacking (docs/pruning.md).
    pub(super) fn run_chunk(
        &mut self,
        batch: &Batch,
        first: usize,
        n: usize,
        n_steps: u32,
        full: bool,
    ) -> Result<Vec<u8>> {
        let t = terms(batch);
        if self.pipelines[t].is_none() {
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            let p = build_pipeline(
                &self.device,
                &self.module,
                &self.pipeline_layout,
                t,
                self.kernel,
                self.shader_path,
                self.workgroup,
            )?;
            if let Some(e) = pollster::block_on(scope.pop()) {
                bail!("the flight shader does not build with realism terms {t:#b}: {e}");
            }
            self.pipelines[t] = Some(p);
        }
        let b = self
            .buffers
            .as_ref()
            .expect("buffers are allocated before a chunk");
        if !batch.thresholds.is_empty() {
            // Slot s = scenario × particles + particle is pair
            // particle × scenarios + scenario.
            let (np, ns) = (batch.gains.len(), batch.scenarios.len());
            let thr: Vec<f32> = (first..first + n)
                .map(|slot| batch.thresholds[(slot % np) * ns + slot / np])
                .collect();
            self.queue
                .write_buffer(&b.thresholds, 0, bytemuck::cast_slice(&thr));
        }
        let dispatches = n_steps.div_ceil(self.chunk_steps).max(1);
        // Zeroed states (step 0) are initialised by the shader itself, so no
        // initial state crosses the bus.
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("clear"),
            });
        enc.clear_buffer(&b.states, 0, Some(n as u64 * STATE));
        self.queue.submit([enc.finish()]);
        let mut live: Vec<u32> = (0..n as u32).collect();
        self.queue
            .write_buffer(&b.live, 0, bytemuck::cast_slice(&live));
        for d in 0..dispatches {
            // The stop flag is read between dispatches (a signal handler sets it).
            if let Some(f) = self.stop.as_deref() {
                if f.load(std::sync::atomic::Ordering::SeqCst) != 0 {
                    return Err(crate::backend::stopped(f));
                }
            }
            // After the last dispatch nothing is left to compact.
            let read = (d + 1 < dispatches).then_some(n);
            let results = self.dispatch_once(t, first, live.len(), batch.gains.len(), read)?;
            if read.is_none() {
                break;
            }
            // The slots still flying, in slot order (the read-back results
            // are one `FlightResult` per slot of the chunk).
            let res: &[crate::backend::FlightResult] = bytemuck::cast_slice(&results);
            let flying: Vec<u32> = live
                .iter()
                .copied()
                .filter(|&l| res[l as usize].status == Status::Flying)
                .collect();
            if flying.is_empty() {
                break;
            }
            if self.compact && flying.len() < live.len() {
                live = flying;
                self.queue
                    .write_buffer(&b.live, 0, bytemuck::cast_slice(&live));
            }
        }
        let bytes = n as u64 * if full { STATE } else { RESULT };
        let src = if full { &b.states } else { &b.results };
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(src, 0, &b.readback, 0, bytes);
        self.queue.submit([enc.finish()]);
        read_back(&self.device, &b.readback, bytes)
    }

    /// One dispatch of `chunk_steps` steps over the first `count` entries
    /// of the `live` list; with `read` = Some(n), returns the chunk's first
    /// n results read back (one `FlightResult` per slot), else nothing.
    fn dispatch_once(
        &self,
        t: usize,
        first: usize,
        count: usize,
        particles: usize,
        read: Option<usize>,
    ) -> Result<Vec<u8>> {
        let pipeline = self.pipelines[t].as_ref().expect("built by run_chunk");
        let b = self.buffers.as_ref().expect("allocated");
        let d = Dispatch {
            first_slot: first as u32,
            count: count as u32,
            particles: particles as u32,
            steps: self.chunk_steps,
        };
        self.queue
            .write_buffer(&b.uniform, 0, bytemuck::bytes_of(&d));
        let groups = (count as u32).div_ceil(self.workgroup);
        let gx = groups.min(self.max_groups);
        let gy = groups.div_ceil(gx);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("flight"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("chunk"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &b.bind_group, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        let bytes = read.unwrap_or(0) as u64 * RESULT;
        if bytes > 0 {
            enc.copy_buffer_to_buffer(&b.results, 0, &b.readback, 0, bytes);
        }
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            bail!("GPU dispatch failed: {e}");
        }
        if bytes == 0 {
            return Ok(Vec::new());
        }
        read_back(&self.device, &b.readback, bytes)
    }
}

/// The first `bytes` of a mappable buffer, after the GPU is done with it
/// (the flight and the replay backends' readback).
pub(super) fn read_back(device: &wgpu::Device, buf: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>> {
    let slice = buf.slice(..bytes);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: None,
        })
        .map_err(|e| anyhow!("waiting for the GPU failed: {e}"))?;
    rx.recv()
        .map_err(|_| anyhow!("GPU readback was dropped"))?
        .map_err(|e| anyhow!("GPU readback failed: {e}"))?;
    let out: Vec<u8> = {
        let view = slice
            .get_mapped_range()
            .map_err(|e| anyhow!("GPU readback failed: {e}"))?;
        view.to_vec()
    };
    buf.unmap();
    Ok(out)
}

/// After the last dispatch no flight may still be flying: one that is means
/// the driver cut a dispatch short.
pub(super) fn check_complete(
    batch: &Batch,
    flights: impl Iterator<Item = (u32, u32)>,
) -> Result<()> {
    for (i, (status, step)) in flights.enumerate() {
        if status == Status::Flying {
            let p = &batch.scenarios[i % batch.scenarios.len()];
            bail!(
                "GPU dispatch was cut short: flight {i} stopped at step {step} of {} (the driver limits loop iterations; lower the dispatch chunk)",
                p.n_steps
            );
        }
    }
    Ok(())
}

/// Slot-ordered results (scenario-major) → the batch's pair order
/// (particle-major: pair = particle × scenarios + scenario).
pub(super) fn slots_to_pairs<T: Copy>(slots: &[T], particles: usize, scenarios: usize) -> Vec<T> {
    (0..particles * scenarios)
        .map(|pair| slots[(pair % scenarios) * particles + pair / scenarios])
        .collect()
}
