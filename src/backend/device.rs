//! `--device`: which backend a command flies on, and the fallback from the
//! GPU to the CPU.

use super::{cpu, gpu, Backend};
use anyhow::Result;

/// `--device`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Device {
    Cpu,
    Gpu,
    /// The GPU when an adapter exists, otherwise the CPU (said in one line).
    Auto,
}

/// Builds the backend for `device`. `threads` = 0 uses every core. With
/// `Auto`, a GPU that cannot be opened is reported in one line on stderr and
/// the CPU is used; with `Gpu` it is an error (exit status 2).
pub fn select(
    device: Device,
    threads: usize,
    gpu: &gpu::GpuOptions,
) -> Result<Box<dyn Backend + Send>> {
    // Refused whichever device runs: a wrong count should not wait for the
    // day the GPU is missing to be found.
    crate::limits::admit_threads("--threads", threads).map_err(crate::error::bad_input)?;
    match device {
        Device::Cpu => Ok(Box::new(cpu::CpuBackend::new(threads)?)),
        Device::Gpu => match gpu::GpuBackend::new(gpu) {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => Err(crate::error::bad(format!("--device gpu: {e:#}"))),
        },
        Device::Auto => match gpu::GpuBackend::new(gpu) {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => {
                eprintln!("quadtune: no usable GPU ({e:#}); running on the CPU");
                Ok(Box::new(cpu::CpuBackend::new(threads)?))
            }
        },
    }
}

/// The replayer for `device`: the CPU, the GPU (an error when none opens),
/// or the GPU when one opens and else the CPU (said in one line).
pub fn select_replayer(
    device: Device,
    gpu: &gpu::GpuOptions,
) -> Result<Box<dyn super::replay::Replayer>> {
    match device {
        Device::Cpu => Ok(Box::new(super::replay::CpuReplayer)),
        Device::Gpu => match gpu::replay::GpuReplayer::new(gpu) {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => Err(crate::error::bad(format!("--device gpu: {e:#}"))),
        },
        Device::Auto => match gpu::replay::GpuReplayer::new(gpu) {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => {
                eprintln!("quadtune: no usable GPU ({e:#}); replaying on the CPU");
                Ok(Box::new(super::replay::CpuReplayer))
            }
        },
    }
}
