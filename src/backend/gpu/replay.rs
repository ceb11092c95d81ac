//! Identification's replay kernel on the GPU (`shaders/replay.wgsl`, after
//! the prelude and `shaders/flight.wgsl`, whose airframe and RK4 functions
//! it calls): one invocation per (hypothesis, window) pair. Device,
//! pipeline and the log's buffers are built once ([`GpuReplayer::new`]);
//! each batch writes its hypotheses and reads back one f32 per pair. It
//! takes the WGSL path (exactness from `o()`, as `--shader wgsl`).

use super::adapter::{choose, summary};
use super::pipelines::{storage_entry, uniform_entry};
use super::{AdapterSummary, Dispatch, GpuOptions, WORKGROUP};
use crate::backend::replay::{ReplayBatch, Replayer};
use crate::kernel::params::FlightParams;
use crate::kernel::replay::{ReplayHypothesis, ReplayWindow};
use anyhow::{bail, Result};
use std::borrow::Cow;

/// The replay shader's source, embedded.
pub const REPLAY_WGSL: &str = concat!(
    include_str!("../../../shaders/generated.wgsl"),
    include_str!("../../../shaders/flight.wgsl"),
    include_str!("../../../shaders/replay.wgsl")
);

pub struct GpuReplayer {
    pub info: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    /// The log's windows and samples, uploaded by the first batch and kept
    /// while they are the same.
    log: Option<(Vec<ReplayWindow>, usize, wgpu::Buffer, wgpu::Buffer)>,
    max_groups: u32,
}

impl GpuReplayer {
    pub fn new(opts: &GpuOptions) -> Result<GpuReplayer> {
        let adapter = choose(opts)?;
        let info = summary(&adapter);
        let limits = adapter.limits();
        let (device, queue) = super::open_device(&adapter, &info, wgpu::Features::empty())?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("replay.wgsl"),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(REPLAY_WGSL)),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("replay"),
            entries: &[
                uniform_entry(3),
                storage_entry(10, true),
                storage_entry(11, true),
                storage_entry(12, true),
                storage_entry(13, true),
                storage_entry(14, false),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("replay"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("replay"),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("replay"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[("OPAQUE", 1.0)],
                ..Default::default()
            },
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            bail!("the replay shader does not build on {}: {e}", info.name);
        }
        Ok(GpuReplayer {
            info,
            device,
            queue,
            layout,
            pipeline,
            log: None,
            max_groups: limits.max_compute_workgroups_per_dimension.max(1),
        })
    }

    fn storage(&self, label: &str, bytes: &[u8], extra: wgpu::BufferUsages) -> wgpu::Buffer {
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (bytes.len() as u64).max(16),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | extra,
            mapped_at_creation: false,
        });
        self.queue.write_buffer(&buf, 0, bytes);
        buf
    }
}

impl Replayer for GpuReplayer {
    fn replay(&mut self, b: &ReplayBatch) -> Result<Vec<f32>> {
        let pairs = b.params.len() * b.windows.len();
        if pairs == 0 {
            return Ok(Vec::new());
        }
        let same = matches!(&self.log, Some((w, n, _, _)) if w.as_slice() == b.windows && *n == b.samples.len());
        if !same {
            let w = self.storage(
                "windows",
                bytemuck::cast_slice(b.windows),
                wgpu::BufferUsages::empty(),
            );
            let s = self.storage(
                "samples",
                bytemuck::cast_slice(b.samples),
                wgpu::BufferUsages::empty(),
            );
            self.log = Some((b.windows.to_vec(), b.samples.len(), w, s));
        }
        let params = self.storage(
            "params",
            bytemuck::cast_slice::<FlightParams, u8>(b.params),
            wgpu::BufferUsages::empty(),
        );
        let hyps = self.storage(
            "hypotheses",
            bytemuck::cast_slice::<ReplayHypothesis, u8>(b.hypotheses),
            wgpu::BufferUsages::empty(),
        );
        let bytes = (pairs * 4) as u64;
        let costs = self.storage("costs", &vec![0u8; pairs * 4], wgpu::BufferUsages::COPY_SRC);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("replay readback"),
            size: bytes.max(16),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let (_, _, windows, samples) = self.log.as_ref().expect("uploaded above");
        let dispatch = Dispatch {
            first_slot: 0,
            count: pairs as u32,
            particles: b.windows.len() as u32,
            steps: 1,
        };
        let uniform = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("replay dispatch"),
            size: std::mem::size_of::<Dispatch>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.queue
            .write_buffer(&uniform, 0, bytemuck::bytes_of(&dispatch));
        fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            }
        }
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("replay"),
            layout: &self.layout,
            entries: &[
                entry(3, &uniform),
                entry(10, &params),
                entry(11, &hyps),
                entry(12, windows),
                entry(13, samples),
                entry(14, &costs),
            ],
        });
        let groups = (pairs as u32).div_ceil(WORKGROUP);
        let gx = groups.min(self.max_groups);
        let gy = groups.div_ceil(gx);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("replay"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("replay"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        enc.copy_buffer_to_buffer(&costs, 0, &readback, 0, bytes);
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            bail!("GPU replay failed: {e}");
        }
        Ok(bytemuck::pod_collect_to_vec(&super::dispatch::read_back(
            &self.device,
            &readback,
            bytes,
        )?))
    }

    fn describe(&self) -> String {
        format!(
            "gpu: {} ({}, {}; replay kernel, WGSL and o())",
            self.info.name, self.info.backend, self.info.device_type
        )
    }
}
