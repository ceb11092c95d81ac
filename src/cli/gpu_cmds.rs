//! `quadtune adapters` and `quadtune verify`.

use super::options::ConfigOpt;
use super::output::out;
use crate::backend::compare::Comparison;
use crate::backend::cpu::CpuBackend;
use crate::backend::gpu::AdapterSummary;
use crate::backend::gpu::{self, GpuApi, GpuBackend};
use crate::error::{bad, bad_input};
use crate::fsutil::canonical_json;
use crate::tune::verify;
use anyhow::Result;
use serde::Serialize;

#[derive(Debug, clap::Args)]
pub struct AdaptersArgs {
    /// Only this API.
    #[arg(long, value_enum)]
    pub backend: Option<GpuApi>,
    /// JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn adapters(a: AdaptersArgs) -> Result<()> {
    let list = gpu::adapters(a.backend);
    if a.json {
        out(&(serde_json::to_string_pretty(&list)? + "\n"));
        return Ok(());
    }
    if list.is_empty() {
        out("no GPU adapters found (on Debian: apt-get install mesa-vulkan-drivers libvulkan1)\n");
    }
    for (i, s) in list.iter().enumerate() {
        out(&format!(
            "{i}: {} [{} {}] driver {} {} | max storage binding {} MiB, max buffer {} MiB, {} workgroups/dim, {} invocations/workgroup\n",
            s.name,
            s.backend,
            s.device_type,
            s.driver,
            s.driver_info,
            s.max_storage_buffer_binding_size >> 20,
            s.max_buffer_size >> 20,
            s.max_compute_workgroups_per_dimension,
            s.max_compute_invocations_per_workgroup
        ));
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    #[arg(long, default_value_t = 500)]
    pub particles: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
    /// Fly the first N training scenarios `[ensemble]` draws instead of the
    /// tuning scenarios (with `--preset robust`: every realism term on).
    #[arg(long, value_name = "N")]
    pub ensemble: Option<usize>,
    /// The search space the random particles come from: scaling (the
    /// paper's gains), pid or anfis (each particle its own controller);
    /// crazyflie (random firmware gains). Default: the cascade's first
    /// (scaling on the paper's, crazyflie on the Crazyflie's).
    #[arg(long, value_enum)]
    pub space: Option<crate::config::SpaceKind>,
    /// A controller instead of a space: the space its tuned form is tuned
    /// in (`crazyflie`: random firmware gains around the config's).
    #[arg(long, value_enum, conflicts_with = "space")]
    pub controller: Option<crate::controllers::Controller>,
    /// Every adapter wgpu finds, one after the other (a conformance report;
    /// `--adapter`, `--backend` and `--fallback-adapter` then do not apply).
    #[arg(long)]
    pub all_adapters: bool,
    #[command(flatten)]
    pub gpu: super::options::GpuOpt,
}

/// One adapter's line of `verify --all-adapters`.
#[derive(Serialize)]
struct Conformance {
    adapter: AdapterSummary,
    kernel: &'static str,
    /// How exactness was obtained (or "none" when the adapter failed).
    shader: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    comparison: Option<Comparison>,
    /// Why the adapter could not be verified.
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

/// The verify workload of `a` on the CPU reference and `g`.
fn fly(
    a: &VerifyArgs,
    cfg: &crate::config::Config,
    cpu: &mut CpuBackend,
    g: &mut GpuBackend,
) -> Result<Comparison> {
    verify::verify(
        cfg,
        space_of(a, cfg)?,
        a.particles,
        a.seed,
        a.ensemble,
        cpu,
        g,
    )
}

/// The space verify's particles come from: `--controller`'s, else
/// `--space`, else the one the config's cascade is tuned in.
fn space_of(a: &VerifyArgs, cfg: &crate::config::Config) -> Result<crate::config::SpaceKind> {
    use crate::config::{Cascade, SpaceKind};
    Ok(match (a.controller, a.space) {
        (Some(c), _) => c
            .tuned_form()?
            .entry()
            .tuned_in
            .expect("a tuned form has a space"),
        (None, Some(s)) => s,
        (None, None) if cfg.controller.cascade == Cascade::Paper => SpaceKind::Scaling,
        (None, None) => crate::controllers::Controller::default_for(cfg.controller.cascade)
            .tuned_form()?
            .entry()
            .tuned_in
            .expect("a tuned form has a space"),
    })
}

fn all_adapters(a: &VerifyArgs, cfg: &crate::config::Config) -> Result<()> {
    let list = crate::backend::gpu::adapters(None);
    if list.is_empty() {
        return Err(bad("verify --all-adapters: no GPU adapter found"));
    }
    let mut cpu = CpuBackend::new(0)?;
    let mut rows = Vec::new();
    for (i, adapter) in list.into_iter().enumerate() {
        let mut opts = a.gpu.options()?;
        opts.adapter_index = Some(i);
        let kernel = opts.kernel.key();
        let row = match GpuBackend::new(&opts) {
            Ok(mut g) => match fly(a, cfg, &mut cpu, &mut g) {
                Ok(c) => Conformance {
                    adapter,
                    kernel,
                    shader: g.shader_description(),
                    comparison: Some(c),
                    error: None,
                },
                Err(e) => Conformance {
                    adapter,
                    kernel,
                    shader: g.shader_description(),
                    comparison: None,
                    error: Some(format!("{e:#}")),
                },
            },
            Err(e) => Conformance {
                adapter,
                kernel,
                shader: "none".into(),
                comparison: None,
                error: Some(format!("{e:#}")),
            },
        };
        rows.push(row);
    }
    if a.json {
        out(&(canonical_json(&rows)? + "\n"));
        return Ok(());
    }
    out("| adapter | driver | backend | kernel | shader | flights | bit-identical | max ULP | max rel. diff | divergence agrees |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &rows {
        let d = &r.adapter;
        let driver = format!("{} {}", d.driver, d.driver_info).trim().to_string();
        match (&r.comparison, &r.error) {
            (Some(c), _) => out(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {:e} | {} |\n",
                d.name,
                driver,
                d.backend,
                r.kernel,
                r.shader,
                c.pairs,
                c.bit_identical,
                c.max_ulp,
                c.max_rel_diff,
                c.divergence_agree
            )),
            (None, e) => out(&format!(
                "| {} | {} | {} | {} | {} | — | — | — | — | failed: {} |\n",
                d.name,
                driver,
                d.backend,
                r.kernel,
                r.shader,
                e.as_deref().unwrap_or("").replace('|', "/")
            )),
        }
    }
    Ok(())
}

/// `verify --json`: the comparison and the adapter it ran on.
#[derive(Serialize)]
struct VerifyReport<'a> {
    #[serde(flatten)]
    comparison: &'a Comparison,
    adapter: &'a AdapterSummary,
}

pub fn verify_cmd(a: VerifyArgs) -> Result<()> {
    let cfg = a.config.load()?;
    crate::limits::admit_swarm(
        "--particles",
        a.particles,
        a.ensemble.unwrap_or(cfg.tune.scenarios.len()),
        crate::channels::SCALING_GAINS,
    )
    .map_err(bad_input)?;
    if a.ensemble == Some(0) {
        return Err(bad("--ensemble must be at least 1"));
    }
    if a.all_adapters {
        return all_adapters(&a, &cfg);
    }
    let opts = a.gpu.options()?;
    let mut g =
        GpuBackend::new(&opts).map_err(|e| bad(format!("verify needs a GPU adapter: {e:#}")))?;
    let mut cpu = CpuBackend::new(0)?;
    let c = fly(&a, &cfg, &mut cpu, &mut g)?;
    if a.json {
        let report = VerifyReport {
            comparison: &c,
            adapter: &g.info,
        };
        out(&(canonical_json(&report)? + "\n"));
    } else {
        out(&format!(
            "adapter: {} ({})\n{}/{} flights bit-identical ({} {} particles × {} scenarios, {} diverged)\nmax ULP {}  max relative difference {:e}  divergence flags agree: {} ({} pairs differ)  max cost difference among flights finished on both: {:e}\n",
            g.info.name, g.shader_description(), c.bit_identical, c.pairs, c.particles, space_of(&a, &cfg)?, c.scenarios, c.diverged, c.max_ulp, c.max_rel_diff, c.divergence_agree, c.divergence_disagree, c.max_cost_rel_diff_finished
        ));
    }
    Ok(())
}
