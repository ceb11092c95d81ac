//! The GPU backend's buffers: sized for one pair chunk, kept between
//! batches and grown (never shrunk) when a batch needs more, with the one
//! bind group over them.

use super::GpuBackend;
use crate::backend::FlightResult;
use crate::kernel::controller::ParticleController;
use crate::kernel::flight::FlightState;
use crate::kernel::params::FlightParams;

pub(super) const STATE: u64 = std::mem::size_of::<FlightState>() as u64;
pub(super) const PARAMS: u64 = std::mem::size_of::<FlightParams>() as u64;
pub(super) const RESULT: u64 = std::mem::size_of::<FlightResult>() as u64;
pub(super) const CONTROLLER: u64 = std::mem::size_of::<ParticleController>() as u64;

/// Buffers sized for one pair chunk, kept between batches.
pub(super) struct Buffers {
    pub(super) params: wgpu::Buffer,
    pub(super) gains: wgpu::Buffer,
    pub(super) controllers: wgpu::Buffer,
    pub(super) states: wgpu::Buffer,
    pub(super) results: wgpu::Buffer,
    /// One pruning threshold per slot of a chunk.
    pub(super) thresholds: wgpu::Buffer,
    /// The chunk's slots still flying (the dispatch's invocations).
    pub(super) live: wgpu::Buffer,
    pub(super) readback: wgpu::Buffer,
    pub(super) uniform: wgpu::Buffer,
    pub(super) bind_group: wgpu::BindGroup,
    pub(super) scenarios_cap: usize,
    pub(super) particles_cap: usize,
    pub(super) pairs_cap: usize,
}

impl GpuBackend {
    pub(super) fn ensure_buffers(&mut self, scenarios: usize, particles: usize, pairs: usize) {
        if let Some(b) = &self.buffers {
            if b.scenarios_cap >= scenarios && b.particles_cap >= particles && b.pairs_cap >= pairs
            {
                return;
            }
        }
        let (sc, pc, qc) = match &self.buffers {
            Some(b) => (
                b.scenarios_cap.max(scenarios),
                b.particles_cap.max(particles),
                b.pairs_cap.max(pairs),
            ),
            None => (scenarios, particles, pairs),
        };
        let buf = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let params = buf("params", sc as u64 * PARAMS, U::STORAGE | U::COPY_DST);
        let gains = buf("gains", pc as u64 * 48, U::STORAGE | U::COPY_DST);
        // At least one element: the binding is there even when unused.
        let controllers = buf(
            "controllers",
            pc.max(1) as u64 * CONTROLLER,
            U::STORAGE | U::COPY_DST,
        );
        let states = buf(
            "states",
            qc as u64 * STATE,
            U::STORAGE | U::COPY_DST | U::COPY_SRC,
        );
        let results = buf("results", qc as u64 * RESULT, U::STORAGE | U::COPY_SRC);
        let thresholds = buf("thresholds", qc as u64 * 4, U::STORAGE | U::COPY_DST);
        let live = buf("live", qc as u64 * 4, U::STORAGE | U::COPY_DST);
        let readback = buf("readback", qc as u64 * STATE, U::MAP_READ | U::COPY_DST);
        let uniform = buf("dispatch", 16, U::UNIFORM | U::COPY_DST);
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("flight"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: gains.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: results.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: controllers.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: thresholds.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: live.as_entire_binding(),
                },
            ],
        });
        self.buffers = Some(Buffers {
            params,
            gains,
            controllers,
            states,
            results,
            thresholds,
            live,
            readback,
            uniform,
            bind_group,
            scenarios_cap: sc,
            particles_cap: pc,
            pairs_cap: qc,
        });
    }
}
