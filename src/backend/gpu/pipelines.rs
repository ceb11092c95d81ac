//! The flight pipelines: one per set of shader overrides a batch needs
//! (realism terms, per-particle controllers, pruning), and the bind-group
//! layout entries.

use super::{Kernel, ShaderPath, FLIGHT_WGSL};
use crate::backend::Batch;
use anyhow::Result;
use std::borrow::Cow;

/// Realism terms a batch flies with, as bits of a pipeline index.
pub(super) const AIR: usize = 1;
pub(super) const NOISE: usize = 2;
pub(super) const LAG: usize = 4;
/// Not a realism term: the particles fly their own controllers.
pub(super) const PER_PARTICLE: usize = 8;
/// Nor this: the flights carry pruning thresholds.
pub(super) const PRUNE: usize = 16;
/// Some scenario flies the airframe path.
pub(super) const AIRFRAME: usize = 32;
/// Some scenario flies the Crazyflie cascade.
pub(super) const CRAZYFLIE: usize = 64;
/// Some scenario flies PX4's cascade.
pub(super) const PX4: usize = 128;
/// Pipelines there can be: one per set of the bits above.
pub(super) const PIPELINES: usize = 256;

/// The terms any scenario of `batch` uses, and its controllers.
pub(super) fn terms(batch: &Batch) -> usize {
    let own = if batch.controllers.is_empty() {
        0
    } else {
        PER_PARTICLE
    } | if batch.thresholds.is_empty() {
        0
    } else {
        PRUNE
    };
    batch.scenarios.iter().fold(own, |t, p| {
        t | if p.air != 0 || p.impulse_on != 0 {
            AIR
        } else {
            0
        } | if p.noise != 0 { NOISE } else { 0 }
            | if p.inv_motor_tau != 0.0 { LAG } else { 0 }
            | if p.airframe != 0 { AIRFRAME } else { 0 }
            | if p.cascade == crate::kernel::params::CRAZYFLIE {
                CRAZYFLIE
            } else {
                0
            }
            | if p.cascade == crate::kernel::params::PX4 {
                PX4
            } else {
                0
            }
    })
}

/// The flight pipeline with the shader's overrides set from `terms`, the
/// kernel variant and the workgroup size; on the SPIR-V path a module of
/// its own (the passthrough has no specialisation), its float results
/// declared NoContraction.
pub(super) fn build_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    terms: usize,
    kernel: Kernel,
    path: ShaderPath,
    workgroup: u32,
) -> Result<wgpu::ComputePipeline> {
    let on = |bit: usize| if terms & bit != 0 { 1.0 } else { 0.0 };
    let constants = [
        ("AIR", on(AIR)),
        ("NOISE", on(NOISE)),
        ("LAG", on(LAG)),
        ("PER_PARTICLE", on(PER_PARTICLE)),
        ("PRUNE", on(PRUNE)),
        ("AIRFRAME", on(AIRFRAME)),
        ("CRAZYFLIE", on(CRAZYFLIE)),
        ("PX4", on(PX4)),
        ("OPAQUE", if kernel == Kernel::Exact { 1.0 } else { 0.0 }),
        ("WORKGROUP_SIZE", workgroup as f64),
    ];
    let own;
    let (module, constants): (&wgpu::ShaderModule, &[(&str, f64)]) = match path {
        ShaderPath::Wgsl => (module, &constants),
        ShaderPath::SpirvNoContraction => {
            let (words, _) = crate::backend::spirv::flight_spirv(
                FLIGHT_WGSL,
                &constants,
                kernel != Kernel::Fast,
            )?;
            let entry = [wgpu::PassthroughShaderEntryPoint {
                name: Cow::Borrowed("main"),
                workgroup_size: (workgroup, 1, 1),
            }];
            // SAFETY: the words are naga's own SPIR-V output for a module it
            // validated, plus NoContraction decorations (a valid SPIR-V
            // annotation, `backend::spirv` tests its placement); its
            // bindings are the ones the explicit layout declares.
            own = unsafe {
                device.create_shader_module_passthrough(wgpu::ShaderModuleDescriptorPassthrough {
                    label: Some("flight.spv"),
                    entry_points: Cow::Borrowed(&entry),
                    spirv: Some(Cow::Owned(words)),
                    ..Default::default()
                })
            };
            (&own, &[])
        }
    };
    Ok(
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("flight"),
            layout: Some(layout),
            module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            cache: None,
        }),
    )
}

/// The constants block every kernel reads (`@binding(3)`, a uniform).
pub(super) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(super) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}
