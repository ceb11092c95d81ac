//! Admission before allocation: every size a user controls is checked
//! against an explicit limit, and the big ones against an estimate of the
//! memory they need, before anything of that size is allocated — so a typo
//! (`--particles 5000000000`) is a one-line error, not an allocation
//! failure that aborts the process.
//!
//! The limits are far above what the paper needs (500 particles, 1
//! scenario, 30,000 steps, 9 rules) and chosen so every count fits the
//! kernel's and the GPU's integer types.

use anyhow::{bail, Result};

/// Steps per flight: the lane kernel keeps step numbers exactly in f32.
pub const MAX_STEPS: u32 = 1 << 24;
/// Particles of one swarm.
pub const MAX_PARTICLES: usize = 1 << 24;
/// Scenarios every particle flies.
pub const MAX_SCENARIOS: usize = 1 << 16;
/// (particle × scenario) flights of one batch: the GPU indexes them in u32.
pub const MAX_PAIRS: usize = u32::MAX as usize;
/// Rules of a grid-partition ANFIS (Π mᵢ over the inputs).
pub const MAX_RULES: usize = 1 << 16;
/// Inputs of an ANFIS.
pub const MAX_INPUTS: usize = 64;
/// Training epochs.
pub const MAX_EPOCHS: usize = 1_000_000;
/// Size of a CSV data file read into memory.
pub const MAX_CSV_BYTES: u64 = 1 << 30;
/// Size of a config file.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Size of a `.fis` or FIS JSON file.
pub const MAX_FIS_BYTES: u64 = 1 << 26;
/// CPU threads one backend starts (`--threads`; 0 = one per core).
pub const MAX_THREADS: usize = 1024;
/// Size of a checkpoint (a 2²⁴-particle swarm in 12 dimensions is ~10 GB).
pub const MAX_CHECKPOINT_BYTES: u64 = 1 << 35;

/// Host memory a swarm batch needs per (particle × scenario) flight: the
/// 176-byte final state the CPU backend collects and its 16-byte result,
/// or the GPU's 416 bytes of buffers, with room for the host's copies.
pub const BYTES_PER_FLIGHT: u64 = 640;
/// Per drawn scenario held for a batch: its flight constants (the plant,
/// the cascade's gains, four packed ANFIS) and its flight's buffers.
pub const BYTES_PER_SCENARIO: u64 = 8 * 1024;
/// Per particle and search dimension: position, velocity, personal best.
pub const BYTES_PER_PARTICLE_DIM: u64 = 3 * 8;
/// Per particle besides: three vectors' headers, costs, gains.
pub const BYTES_PER_PARTICLE: u64 = 3 * 24 + 2 * 8 + 48;

/// Bytes of memory the system can give this process now, when it says so
/// (Linux: `MemAvailable` in /proc/meminfo); `None` elsewhere.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// Refuses `what` when it needs more than 80 % of the available memory.
pub fn admit_memory(what: &str, bytes: u64) -> Result<()> {
    if let Some(avail) = available_memory() {
        let allowed = avail / 10 * 8;
        if bytes > allowed {
            bail!(
                "{what} needs about {} of memory; this machine has {} available (at most {} may be used)",
                gib(bytes),
                gib(avail),
                gib(allowed)
            );
        }
    }
    Ok(())
}

/// A swarm of `particles` in `dims` dimensions, each flying `scenarios`
/// flights per iteration: counts within their limits, memory available.
/// `option` names what the user set (e.g. "pso.particles (--particles)").
pub fn admit_swarm(option: &str, particles: usize, scenarios: usize, dims: usize) -> Result<()> {
    if particles == 0 {
        bail!("{option} must be at least 1");
    }
    if particles > MAX_PARTICLES {
        bail!("{option} is {particles}; at most {MAX_PARTICLES} particles are allowed");
    }
    if scenarios > MAX_SCENARIOS {
        bail!("{scenarios} scenarios; at most {MAX_SCENARIOS} are allowed");
    }
    let pairs = particles.saturating_mul(scenarios);
    if pairs > MAX_PAIRS {
        bail!(
            "{option} = {particles} × {scenarios} scenarios gives {pairs} flights per iteration; at most {MAX_PAIRS} are allowed"
        );
    }
    let bytes = (pairs as u64)
        .saturating_mul(BYTES_PER_FLIGHT)
        .saturating_add(
            (particles as u64)
                .saturating_mul(BYTES_PER_PARTICLE + BYTES_PER_PARTICLE_DIM * dims as u64),
        );
    admit_memory(
        &format!("{option} = {particles} × {scenarios} scenarios"),
        bytes,
    )
}

/// Π mᵢ without overflow; `None` past `usize`.
pub fn rule_count(mfs: impl IntoIterator<Item = usize>) -> Option<usize> {
    mfs.into_iter().try_fold(1usize, |a, m| a.checked_mul(m))
}

/// An ANFIS with `mfs[i]` MFs on input i, trained on `rows` rows: its rule
/// count, and the least-squares matrix (rows × rules·(inputs+1) f64, about
/// three copies in the SVD) in memory. `option` names the MF setting.
pub fn admit_anfis(option: &str, mfs: &[usize], rows: usize) -> Result<usize> {
    if mfs.len() > MAX_INPUTS {
        bail!("{} inputs; at most {MAX_INPUTS} are allowed", mfs.len());
    }
    let rules = match rule_count(mfs.iter().copied()) {
        Some(r) if r <= MAX_RULES => r,
        r => bail!(
            "{option}: {} MFs over {} inputs give {} rules; at most {MAX_RULES} are allowed",
            mfs.iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join("×"),
            mfs.len(),
            r.map_or("more than 2^64".to_string(), |r| r.to_string())
        ),
    };
    let params = (rules as u64).saturating_mul(mfs.len() as u64 + 1);
    let bytes = (rows as u64).saturating_mul(params).saturating_mul(8 * 3);
    admit_memory(
        &format!("{option}: least squares over {rows} rows × {params} parameters"),
        bytes,
    )?;
    Ok(rules)
}

/// Training epochs within their limit.
pub fn admit_epochs(option: &str, epochs: usize) -> Result<()> {
    if epochs == 0 {
        bail!("{option} must be at least 1");
    }
    if epochs > MAX_EPOCHS {
        bail!("{option} is {epochs}; at most {MAX_EPOCHS} epochs are allowed");
    }
    Ok(())
}

/// A CPU thread count within its limit (0 = one per core).
pub fn admit_threads(option: &str, threads: usize) -> Result<()> {
    if threads > MAX_THREADS {
        bail!("{option} is {threads}; at most {MAX_THREADS} CPU threads are allowed (0 = one per core)");
    }
    Ok(())
}

/// Steps of a flight within their limit.
pub fn admit_steps(option: &str, steps: u64) -> Result<()> {
    if steps == 0 {
        bail!("{option} must be at least 1 step");
    }
    if steps > MAX_STEPS as u64 {
        bail!("{option} gives {steps} steps; at most 2^24 = {MAX_STEPS} are allowed");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_counts_never_overflow() {
        assert_eq!(rule_count([3, 3]), Some(9));
        assert_eq!(rule_count([10; 30]), None);
        assert_eq!(rule_count(std::iter::empty()), Some(1));
    }

    #[test]
    fn sizes_past_their_limits_are_refused_with_the_option_named() {
        let e = admit_swarm("--particles", MAX_PARTICLES + 1, 1, 12).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--particles is 16777217; at most"),
            "{e}"
        );
        let e = admit_swarm("--particles", 1 << 20, MAX_SCENARIOS, 12).unwrap_err();
        assert!(e.to_string().contains("flights per iteration"), "{e}");
        let e = admit_anfis("--mfs", &[50; 6], 100).unwrap_err();
        assert!(
            e.to_string().contains("give more than 2^64 rules")
                || e.to_string().contains("rules; at most 65536"),
            "{e}"
        );
        assert_eq!(admit_anfis("--mfs", &[3, 3], 100).unwrap(), 9);
        assert!(admit_steps("sim.horizon / sim.dt", (MAX_STEPS as u64) + 1).is_err());
        assert!(admit_epochs("--epochs", MAX_EPOCHS + 1).is_err());
        assert!(admit_swarm("--particles", 500, 1, 12).is_ok());
    }

    #[test]
    fn memory_beyond_the_machine_is_refused() {
        if available_memory().is_some() {
            let e = admit_memory("a test", u64::MAX).unwrap_err();
            assert!(e.to_string().starts_with("a test needs about"), "{e}");
        }
        assert!(admit_memory("a test", 1024).is_ok());
    }
}
