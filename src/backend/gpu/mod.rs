//! The GPU backend: `shaders/flight.wgsl` on wgpu, one invocation per
//! (particle, scenario) pair. Device, pipeline and bind-group layout are
//! built once; buffers are kept and reused across batches (grown only when a
//! batch needs more). A flight is dispatched in chunks of `chunk_steps` steps
//! with its state kept in a storage buffer — llvmpipe stops an invocation
//! after ~65,535 loop iterations, and short dispatches keep OS watchdogs
//! quiet — and pairs beyond one binding (or one dispatch) are chunked too.
//! After the last dispatch every flight must have finished or diverged: a
//! flight still flying means a dispatch was cut short, which is an error.

use super::{Backend, Batch, FlightResult};
use crate::kernel::flight::FlightState;
use anyhow::{bail, Context, Result};
use bytemuck::{Pod, Zeroable};
use std::borrow::Cow;

mod adapter;
mod buffers;
mod dispatch;
mod pipelines;
pub mod replay;
pub use adapter::{adapters, AdapterSummary};
use adapter::{choose, summary};
use buffers::{Buffers, STATE};
use dispatch::{check_complete, slots_to_pairs};
use pipelines::{build_pipeline, storage_entry, uniform_entry};

/// The shader source, embedded.
pub const FLIGHT_WGSL: &str = concat!(
    include_str!("../../../shaders/generated.wgsl"),
    include_str!("../../../shaders/flight.wgsl")
);
/// Invocations per workgroup by default (the shader's `WORKGROUP_SIZE`
/// override, generated from this); the replay kernel's always.
pub const WORKGROUP: u32 = 64;
/// Invocations per workgroup on a software (CPU-type) adapter: one 8-wide
/// SIMD batch of llvmpipe's 256-bit vectors. Its workgroups are shared out
/// over CPU threads, so a small dispatch — a pruning round, the compacted
/// tail of a chunk — of 64-invocation groups leaves threads idle
/// (docs/measurements.md, "Pruning that pays").
pub const SOFTWARE_WORKGROUP: u32 = 8;

crate::kernel::wgsl::wgsl_struct! {
    /// Per-dispatch uniform, declared here for both sides (`wgsl_struct!`).
    ///
    /// Invocations fly *slots* in scenario-major order (slot = scenario ×
    /// particles + particle): neighbouring invocations, which share a SIMD
    /// group, fly one scenario, so its branches (payload, gust, realism) and its
    /// divergences are shared. The host puts the results back in the batch's
    /// particle-major pair order. `count` invocations fly: in the flight
    /// kernel invocation i flies the chunk's slot `live[i]`, the slots still
    /// flying in slot order; in the replay kernel the chunk's pairs.
    #[derive(Debug, Clone, Copy, Pod, Zeroable)]
    pub struct Dispatch {
        pub first_slot: u32,
        pub count: u32,
        pub particles: u32,
        pub steps: u32,
    }
}

const _: () = assert!(std::mem::size_of::<Dispatch>() == 16);

/// `--backend`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GpuApi {
    Vulkan,
    Gl,
    Metal,
    Dx12,
}

/// Which flight kernel the GPU runs (docs/design.md §13; `--kernel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// Bit-identical to the CPU: `o()` on every partial result, and on
    /// Vulkan with SPIR-V passthrough every float result also declared
    /// `NoContraction` (the default).
    Exact,
    /// `NoContraction` alone, no `o()` (Vulkan with passthrough only): the
    /// declaration without the trick, to measure whether it is enough.
    Declared,
    /// Neither: the driver may reassociate and fuse; speed over bits.
    Fast,
}

impl Kernel {
    pub fn key(self) -> &'static str {
        match self {
            Kernel::Exact => "exact",
            Kernel::Declared => "declared",
            Kernel::Fast => "fast",
        }
    }
}

/// How the shader reaches the driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShaderPath {
    /// WGSL through wgpu's own naga → SPIR-V/GLSL/MSL/HLSL translation.
    Wgsl,
    /// naga's SPIR-V, every float result decorated NoContraction, through
    /// wgpu's SPIR-V passthrough (`backend::spirv`).
    SpirvNoContraction,
}

/// Which shader path to take (`--shader`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShaderChoice {
    /// SPIR-V passthrough with NoContraction wherever Vulkan has it (the
    /// declaration hardware drivers need), WGSL elsewhere.
    Auto,
    /// WGSL through wgpu (exactness from `o()` alone).
    Wgsl,
}

/// How to pick and drive the adapter.
#[derive(Debug, Clone)]
pub struct GpuOptions {
    /// The kernel variant (default exact).
    pub kernel: Kernel,
    /// The shader path (default auto).
    pub shader: ShaderChoice,
    /// Exactly this adapter: its place in [`adapters`]`(api)` (`verify
    /// --all-adapters`); the other choices then do not apply.
    pub adapter_index: Option<usize>,
    /// Case-insensitive part of the adapter's name (`quadtune adapters` lists them).
    pub adapter: Option<String>,
    pub api: Option<GpuApi>,
    /// Use the software (CPU-type) adapter only: llvmpipe / lavapipe.
    pub fallback: bool,
    /// Steps per dispatch.
    pub chunk_steps: u32,
    /// Caps the pairs per dispatch below the adapter's limit (tests use it to
    /// exercise the chunking); `None` = as many as one binding holds.
    pub max_pairs_per_dispatch: Option<usize>,
    /// Caps the workgroups per grid dimension below the adapter's limit
    /// (tests use it to exercise the 2-D grid); `None` = the adapter's limit.
    pub max_workgroups_per_dimension: Option<u32>,
    /// Invocations per workgroup; `None` = [`SOFTWARE_WORKGROUP`] on a
    /// CPU-type adapter, [`WORKGROUP`] elsewhere. The bits do not depend on it.
    pub workgroup: Option<u32>,
    /// Compact the flights still flying between dispatches (default on;
    /// off only to measure what compaction gives: `--no-compact`).
    pub compact: bool,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            kernel: Kernel::Exact,
            shader: ShaderChoice::Auto,
            adapter_index: None,
            adapter: None,
            api: None,
            fallback: false,
            chunk_steps: 2000,
            max_pairs_per_dispatch: None,
            max_workgroups_per_dimension: None,
            workgroup: None,
            compact: true,
        }
    }
}

pub struct GpuBackend {
    pub info: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    /// One pipeline per set of realism terms a batch uses and whether its
    /// particles bring their own controllers (`terms` bits), built on first
    /// use: the shader's `override` flags turn the unused code off, so the
    /// paper's plant runs the code it always ran.
    pipelines: [Option<wgpu::ComputePipeline>; pipelines::PIPELINES],
    layout: wgpu::BindGroupLayout,
    buffers: Option<Buffers>,
    chunk_steps: u32,
    /// Most pairs one binding of the state buffer holds.
    max_pairs: usize,
    max_groups: u32,
    /// Invocations per workgroup.
    workgroup: u32,
    compact: bool,
    /// Largest storage binding, bytes.
    max_binding: u64,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>,
    pub kernel: Kernel,
    pub shader_path: ShaderPath,
}

/// The adapter's device with all its limits and `features`; errors are
/// caught with error scopes, anything else is logged, never a panic.
pub(super) fn open_device(
    adapter: &wgpu::Adapter,
    info: &AdapterSummary,
    features: wgpu::Features,
) -> Result<(wgpu::Device, wgpu::Queue)> {
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("quadtune"),
        required_features: features,
        required_limits: adapter.limits(),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .with_context(|| format!("cannot open the GPU device {}", info.name))?;
    device.on_uncaptured_error(std::sync::Arc::new(|e| {
        eprintln!("quadtune: GPU error: {e}")
    }));
    Ok((device, queue))
}

impl GpuBackend {
    pub fn new(opts: &GpuOptions) -> Result<GpuBackend> {
        if opts.chunk_steps == 0 {
            bail!("the GPU dispatch chunk must be at least one step");
        }
        let adapter = choose(opts)?;
        let info = summary(&adapter);
        let limits = adapter.limits();
        let available = adapter.get_info().backend == wgpu::Backend::Vulkan
            && adapter
                .features()
                .contains(wgpu::Features::PASSTHROUGH_SHADERS);
        let passthrough = available
            && match (opts.kernel, opts.shader) {
                (Kernel::Declared, _) => true,
                (Kernel::Fast, _) | (_, ShaderChoice::Wgsl) => false,
                (Kernel::Exact, ShaderChoice::Auto) => true,
            };
        if opts.kernel == Kernel::Declared && !passthrough {
            return Err(crate::error::bad(format!(
                "--kernel declared needs Vulkan with SPIR-V passthrough; {} ({}) has none",
                info.name, info.backend
            )));
        }
        let shader_path = if passthrough {
            ShaderPath::SpirvNoContraction
        } else {
            ShaderPath::Wgsl
        };
        let features = if passthrough {
            wgpu::Features::PASSTHROUGH_SHADERS
        } else {
            wgpu::Features::empty()
        };
        let software = adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let workgroup = opts.workgroup.unwrap_or(if software {
            SOFTWARE_WORKGROUP
        } else {
            WORKGROUP
        });
        let most = limits
            .max_compute_invocations_per_workgroup
            .min(limits.max_compute_workgroup_size_x);
        if workgroup == 0 || workgroup > most {
            return Err(crate::error::bad(format!(
                "--workgroup {workgroup}: {} runs 1 to {most} invocations per workgroup",
                info.name
            )));
        }
        let (device, queue) = open_device(&adapter, &info, features)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("flight.wgsl"),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(FLIGHT_WGSL)),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("flight"),
            entries: &[
                storage_entry(0, true),
                storage_entry(1, true),
                storage_entry(2, false),
                storage_entry(4, false),
                storage_entry(5, true),
                storage_entry(6, true),
                storage_entry(7, true),
                uniform_entry(3),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("flight"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = build_pipeline(
            &device,
            &module,
            &pl,
            0,
            opts.kernel,
            shader_path,
            workgroup,
        )?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            bail!("the flight shader does not build on {}: {e}", info.name);
        }
        let binding = (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        let mut max_pairs = ((binding / STATE) as usize).max(1);
        if let Some(cap) = opts.max_pairs_per_dispatch {
            max_pairs = max_pairs.min(cap.max(1));
        }
        Ok(GpuBackend {
            info,
            device,
            queue,
            module,
            pipeline_layout: pl,
            pipelines: std::array::from_fn(|t| (t == 0).then(|| pipeline.clone())),
            layout,
            buffers: None,
            chunk_steps: opts.chunk_steps,
            max_pairs,
            workgroup,
            compact: opts.compact,
            max_binding: binding,
            stop: None,
            kernel: opts.kernel,
            shader_path,
            max_groups: opts
                .max_workgroups_per_dimension
                .unwrap_or(u32::MAX)
                .min(limits.max_compute_workgroups_per_dimension)
                .max(1),
        })
    }

    /// How exactness is obtained here.
    pub fn shader_path(&self) -> ShaderPath {
        self.shader_path
    }

    /// Invocations per workgroup.
    pub fn workgroup(&self) -> u32 {
        self.workgroup
    }

    /// "SPIR-V passthrough, NoContraction, o()" and the like.
    pub fn shader_description(&self) -> String {
        let path = match self.shader_path {
            ShaderPath::Wgsl => "WGSL",
            ShaderPath::SpirvNoContraction if self.kernel == Kernel::Fast => "SPIR-V passthrough",
            ShaderPath::SpirvNoContraction => "SPIR-V passthrough with NoContraction",
        };
        let o = if self.kernel == Kernel::Exact {
            " and o()"
        } else {
            ", no o()"
        };
        format!("{path}{o}")
    }

    /// Most pairs flown per dispatch (one state binding, one 2-D grid).
    pub fn pairs_per_dispatch(&self) -> usize {
        self.max_pairs
            .min(self.max_groups as usize * self.max_groups as usize * self.workgroup as usize)
    }
}

impl Backend for GpuBackend {
    fn set_stop(&mut self, flag: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>) {
        self.stop = flag;
    }

    fn describe(&self) -> String {
        format!(
            "gpu: {} ({}, {}; {} kernel, {})",
            self.info.name,
            self.info.backend,
            self.info.device_type,
            self.kernel.key(),
            self.shader_description()
        )
    }

    fn run(&mut self, batch: &Batch) -> Result<Vec<FlightState>> {
        let bytes = self.fly(batch, true)?;
        let slots: Vec<FlightState> = bytemuck::pod_collect_to_vec(&bytes);
        let states = slots_to_pairs(&slots, batch.gains.len(), batch.scenarios.len());
        check_complete(batch, states.iter().map(|s| (s.status, s.step)))?;
        Ok(states)
    }

    fn run_results(&mut self, batch: &Batch) -> Result<Vec<FlightResult>> {
        let bytes = self.fly(batch, false)?;
        let slots: Vec<FlightResult> = bytemuck::pod_collect_to_vec(&bytes);
        let out = slots_to_pairs(&slots, batch.gains.len(), batch.scenarios.len());
        check_complete(batch, out.iter().map(|o| (o.status, o.step)))?;
        Ok(out)
    }
}
