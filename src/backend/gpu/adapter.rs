//! Which adapter: wgpu instances per API, the ranking of device types, the
//! summaries `quadtune adapters` prints, the choice `--adapter` makes.

use super::{GpuApi, GpuOptions};
use anyhow::{bail, Result};

pub(super) fn backends(api: Option<GpuApi>) -> wgpu::Backends {
    match api {
        None => wgpu::Backends::all(),
        Some(GpuApi::Vulkan) => wgpu::Backends::VULKAN,
        Some(GpuApi::Gl) => wgpu::Backends::GL,
        Some(GpuApi::Metal) => wgpu::Backends::METAL,
        Some(GpuApi::Dx12) => wgpu::Backends::DX12,
    }
}

pub(super) fn instance(api: Option<GpuApi>) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends(api);
    wgpu::Instance::new(desc)
}

/// Hardware first: discrete, integrated, virtual, then software.
pub(super) fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// One adapter's description (`quadtune adapters`, `verify --json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    /// The PCI bus id the driver reports ("0000:3b:00.0"; empty where it has
    /// none, e.g. a software adapter): the one safe key to a physical GPU
    /// (identical cards share a name; CUDA's indices are not Vulkan's).
    pub pci_bus_id: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
}

pub(super) fn summary(a: &wgpu::Adapter) -> AdapterSummary {
    let i = a.get_info();
    let l = a.limits();
    AdapterSummary {
        pci_bus_id: i.device_pci_bus_id.clone(),
        name: i.name,
        backend: format!("{:?}", i.backend).to_lowercase(),
        device_type: format!("{:?}", i.device_type),
        driver: i.driver,
        driver_info: i.driver_info,
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size as u64,
        max_buffer_size: l.max_buffer_size,
        max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
        max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
    }
}

/// Every adapter wgpu finds (for the chosen API, or all).
pub fn adapters(api: Option<GpuApi>) -> Vec<AdapterSummary> {
    let inst = instance(api);
    pollster::block_on(inst.enumerate_adapters(backends(api)))
        .iter()
        .map(summary)
        .collect()
}

pub(super) fn choose(opts: &GpuOptions) -> Result<wgpu::Adapter> {
    let inst = instance(opts.api);
    let mut all = pollster::block_on(inst.enumerate_adapters(backends(opts.api)));
    if all.is_empty() {
        bail!("no GPU adapter found (install a Vulkan driver, e.g. mesa-vulkan-drivers, or use --device cpu)");
    }
    if let Some(i) = opts.adapter_index {
        if i >= all.len() {
            bail!("adapter {i} does not exist ({} found)", all.len());
        }
        return Ok(all.swap_remove(i));
    }
    if opts.fallback {
        all.retain(|a| a.get_info().device_type == wgpu::DeviceType::Cpu);
        if all.is_empty() {
            bail!("no software (fallback) adapter found");
        }
    }
    if let Some(name) = &opts.adapter {
        let want = name.to_lowercase();
        let names: Vec<String> = all.iter().map(|a| a.get_info().name).collect();
        all.retain(|a| a.get_info().name.to_lowercase().contains(&want));
        if all.is_empty() {
            bail!(
                "no adapter matches --adapter {name:?} (found: {})",
                names.join(", ")
            );
        }
    }
    // Stable choice: best rank, then Vulkan before GL, then enumeration order.
    all.sort_by_key(|a| {
        let i = a.get_info();
        (
            rank(i.device_type),
            if i.backend == wgpu::Backend::Vulkan {
                0
            } else {
                1
            },
        )
    });
    Ok(all.remove(0))
}
