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
use crate::kernel::controller::ParticleController;
use crate::kernel::flight::{FlightState, Status};
use crate::kernel::params::FlightParams;
use anyhow::{anyhow, bail, Context, Result};
use bytemuck::{Pod, Zeroable};
use std::borrow::Cow;

mod adapter;
mod pipelines;
pub use adapter::{adapters, AdapterSummary};
use adapter::{choose, summary};
use pipelines::{build_pipeline, storage_entry, terms};

/// The shader source, embedded.
pub const FLIGHT_WGSL: &str = concat!(
    include_str!("../../../shaders/generated.wgsl"),
    include_str!("../../../shaders/flight.wgsl")
);
/// Invocations per workgroup (the shader's `WORKGROUP_SIZE`, generated from this).
pub const WORKGROUP: u32 = 64;

crate::kernel::wgsl::wgsl_struct! {
    /// Per-dispatch uniform, declared here for both sides (`wgsl_struct!`).
    ///
    /// Invocations fly *slots* in scenario-major order (slot = scenario ×
    /// particles + particle): neighbouring invocations, which share a SIMD
    /// group, fly one scenario, so its branches (payload, gust, realism) and its
    /// divergences are shared. The host puts the results back in the batch's
    /// particle-major pair order.
    #[derive(Debug, Clone, Copy, Pod, Zeroable)]
    pub struct Dispatch {
        pub first_slot: u32,
        pub slots: u32,
        pub particles: u32,
        pub steps: u32,
    }
}

/// Slot-ordered results (scenario-major) → the batch's pair order
/// (particle-major: pair = particle × scenarios + scenario).
fn slots_to_pairs<T: Copy>(slots: &[T], particles: usize, scenarios: usize) -> Vec<T> {
    (0..particles * scenarios)
        .map(|pair| slots[(pair % scenarios) * particles + pair / scenarios])
        .collect()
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
        }
    }
}

/// Buffers sized for one pair chunk, kept between batches.
struct Buffers {
    params: wgpu::Buffer,
    gains: wgpu::Buffer,
    controllers: wgpu::Buffer,
    states: wgpu::Buffer,
    results: wgpu::Buffer,
    /// One pruning threshold per slot of a chunk.
    thresholds: wgpu::Buffer,
    readback: wgpu::Buffer,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    scenarios_cap: usize,
    particles_cap: usize,
    pairs_cap: usize,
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
    pipelines: [Option<wgpu::ComputePipeline>; 32],
    layout: wgpu::BindGroupLayout,
    buffers: Option<Buffers>,
    chunk_steps: u32,
    /// Most pairs one binding of the state buffer holds.
    max_pairs: usize,
    max_groups: u32,
    /// Largest storage binding, bytes.
    max_binding: u64,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicUsize>>,
    pub kernel: Kernel,
    pub shader_path: ShaderPath,
}

const STATE: u64 = std::mem::size_of::<FlightState>() as u64;
const PARAMS: u64 = std::mem::size_of::<FlightParams>() as u64;
const RESULT: u64 = std::mem::size_of::<FlightResult>() as u64;
const CONTROLLER: u64 = std::mem::size_of::<ParticleController>() as u64;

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
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("quadtune"),
            required_features: if passthrough {
                wgpu::Features::PASSTHROUGH_SHADERS
            } else {
                wgpu::Features::empty()
            },
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .with_context(|| format!("cannot open the GPU device {}", info.name))?;
        // Errors are caught with error scopes below; anything else is logged, never a panic.
        device.on_uncaptured_error(std::sync::Arc::new(|e| {
            eprintln!("quadtune: GPU error: {e}")
        }));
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
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("flight"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = build_pipeline(&device, &module, &pl, 0, opts.kernel, shader_path)?;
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
            .min(self.max_groups as usize * self.max_groups as usize * WORKGROUP as usize)
    }

    fn ensure_buffers(&mut self, scenarios: usize, particles: usize, pairs: usize) {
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
            ],
        });
        self.buffers = Some(Buffers {
            params,
            gains,
            controllers,
            states,
            results,
            thresholds,
            readback,
            uniform,
            bind_group,
            scenarios_cap: sc,
            particles_cap: pc,
            pairs_cap: qc,
        });
    }

    /// Flies slots [first, first + n) and reads back their final states
    /// (`full`) or only their results, as raw bytes.
    fn run_chunk(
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
            )?;
            if let Some(e) = pollster::block_on(scope.pop()) {
                bail!("the flight shader does not build with realism terms {t:#b}: {e}");
            }
            self.pipelines[t] = Some(p);
        }
        let pipeline = self.pipelines[t].as_ref().expect("built above");
        let b = self
            .buffers
            .as_ref()
            .expect("buffers are allocated before a chunk");
        let d = Dispatch {
            first_slot: first as u32,
            slots: n as u32,
            particles: batch.gains.len() as u32,
            steps: self.chunk_steps,
        };
        self.queue
            .write_buffer(&b.uniform, 0, bytemuck::bytes_of(&d));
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
        let groups = (n as u32).div_ceil(WORKGROUP);
        let gx = groups.min(self.max_groups);
        let gy = groups.div_ceil(gx);
        let dispatches = n_steps.div_ceil(self.chunk_steps).max(1);
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("flight"),
            });
        // Zeroed states (step 0) are initialised by the shader itself, so no
        // initial state crosses the bus.
        enc.clear_buffer(&b.states, 0, Some(n as u64 * STATE));
        for _ in 0..dispatches {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("chunk"),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &b.bind_group, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        let bytes = n as u64 * if full { STATE } else { RESULT };
        let src = if full { &b.states } else { &b.results };
        enc.copy_buffer_to_buffer(src, 0, &b.readback, 0, bytes);
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            bail!("GPU dispatch failed: {e}");
        }
        let slice = b.readback.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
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
        b.readback.unmap();
        Ok(out)
    }
}

/// After the last dispatch no flight may still be flying: one that is means
/// the driver cut a dispatch short.
fn check_complete(batch: &Batch, flights: impl Iterator<Item = (u32, u32)>) -> Result<()> {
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

impl GpuBackend {
    /// Flies the whole batch in pair chunks; returns the read-back bytes.
    fn fly(&mut self, batch: &Batch, full: bool) -> Result<Vec<u8>> {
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
            if let Some(f) = self.stop.as_deref() {
                if f.load(std::sync::atomic::Ordering::SeqCst) != 0 {
                    return Err(super::stopped(f));
                }
            }
            let n = chunk.min(pairs - first);
            out.extend(self.run_chunk(batch, first, n, n_steps, full)?);
            first += n;
        }
        Ok(out)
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
