//! `quadtune bench`: particle-steps per second on the CPU (1 thread and all
//! threads) and the GPU, side by side in one run, with the GPU/CPU ratio.

use super::options::ConfigOpt;
use super::output::out;
use crate::backend::bench::{measure, Record};
use crate::backend::cpu::{CpuBackend, Width};
use crate::backend::device::Device;
use crate::backend::gpu::GpuBackend;
use crate::controllers::Families;
use crate::error::{bad, bad_input};
use crate::tune::bench::{bench_params, ensemble_bench_params};
use anyhow::Result;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Particle counts, comma-separated.
    #[arg(long, default_value = "500,5000,50000", value_delimiter = ',')]
    pub particles: Vec<usize>,
    /// Fly every particle in N scenarios drawn from `[ensemble]` (e.g. with
    /// `--preset robust`: every realism term on) instead of the one default flight.
    #[arg(long, value_name = "N")]
    pub ensemble: Option<usize>,
    /// Steps per flight.
    #[arg(long, default_value_t = 1000)]
    pub steps: u32,
    /// Which devices: cpu (1 thread and all), gpu, or auto (both, the GPU when present).
    #[arg(long, value_enum, default_value = "auto")]
    pub device: Device,
    /// Largest particle count the 1-thread CPU is timed on (it is the slowest).
    #[arg(long, default_value_t = 50_000)]
    pub single_thread_max: usize,
    #[arg(long)]
    pub json: bool,
    /// Also draw throughput against particle count into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<std::path::PathBuf>,
    /// Instead of a kernel batch, time the default `tune`'s whole swarm
    /// phase (the config's PSO or CMA-ES, every flight it flies, steps
    /// actually flown) on each path, with pruning off and then on; with
    /// `[ensemble]` on (`--preset robust`), the robust swarm's.
    #[arg(long)]
    pub tune: bool,
    /// With --tune: steps the CPU path flies between repackings of a
    /// pruning batch's lane groups (the GPU path's period is --chunk-steps).
    #[arg(long, value_name = "STEPS", default_value_t = crate::backend::cpu::REPACK_STEPS)]
    pub repack_steps: u32,
    #[command(flatten)]
    pub gpu: super::options::GpuOpt,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let cfg = a.config.load()?;
    if a.particles.is_empty() {
        return Err(bad("--particles: give at least one count"));
    }
    let n_scenarios = a.ensemble.unwrap_or(1);
    if n_scenarios == 0 {
        return Err(bad("--ensemble must be at least 1"));
    }
    for &n in &a.particles {
        crate::limits::admit_swarm(
            "--particles",
            n,
            n_scenarios,
            crate::channels::SCALING_GAINS,
        )
        .map_err(bad_input)?;
    }
    crate::limits::admit_steps("--steps", a.steps as u64).map_err(bad_input)?;
    // The paper cascade's ANFIS, trained once; a firmware cascade has none
    // (its particles fly its defaults: the same work per step).
    let paper = cfg.controller.cascade == crate::config::Cascade::Paper;
    if a.tune && !paper {
        return Err(bad(format!(
            "bench --tune times the paper cascade's swarm; the {} cascade's swarm rate is in its tune's run.json (particle_steps over swarm_s)",
            cfg.controller.cascade
        )));
    }
    let fam = if paper {
        Some(Families::train(&cfg)?)
    } else {
        None
    };
    let params = match a.ensemble {
        Some(n) => ensemble_bench_params(&cfg, fam.as_ref(), n, a.steps).map_err(bad_input)?,
        None => vec![bench_params(&cfg, fam.as_ref(), a.steps)?],
    };
    // One GPU backend per `--kernel` variant, measured side by side.
    let mut gpus: Vec<GpuBackend> = Vec::new();
    if a.device != Device::Cpu {
        for &k in &a.gpu.kernel {
            let opts = a.gpu.options_for(k)?;
            match GpuBackend::new(&opts) {
                Ok(g) => gpus.push(g),
                Err(e) if a.device == Device::Auto => {
                    eprintln!(
                        "quadtune: no usable GPU for the {} kernel ({e:#}); not benchmarked",
                        k.key()
                    );
                }
                Err(e) => return Err(bad(format!("--device gpu: {e:#}"))),
            }
        }
    }
    // The CPU backend's one vector width (8 lanes: AVX2 where present).
    let widths = [Width::Lanes8];
    if a.tune {
        let fam = fam.as_ref().expect("the paper cascade trains its ANFIS");
        if a.repack_steps == 0 {
            return Err(bad("--repack-steps must be at least 1"));
        }
        return tune_phase(
            &cfg,
            fam,
            &widths,
            a.repack_steps,
            &mut gpus,
            a.device,
            a.json,
        );
    }
    let mut ones = widths
        .iter()
        .map(|w| CpuBackend::with_width(1, *w))
        .collect::<Result<Vec<_>>>()?;
    let mut alls = widths
        .iter()
        .map(|w| CpuBackend::with_width(0, *w))
        .collect::<Result<Vec<_>>>()?;
    let all_threads = alls[0].threads();
    let mut records: Vec<Record> = Vec::new();
    if !a.json {
        out(&format!(
            "{:<100}{:>9}{:>8}{:>12}{:>10}{:>16}{:>12}\n",
            "device", "threads", "steps", "particles", "scenarios", "M steps/s", "flights/s"
        ));
    }
    for &n in &a.particles {
        let mut row: Vec<Record> = Vec::new();
        if a.device != Device::Gpu {
            for (one, all) in ones.iter_mut().zip(alls.iter_mut()) {
                if n <= a.single_thread_max {
                    row.push(measure(one, 1, &params, n)?);
                }
                row.push(measure(all, all_threads, &params, n)?);
            }
        }
        for g in gpus.iter_mut() {
            row.push(measure(g, 0, &params, n)?);
        }
        if !a.json {
            for r in &row {
                out(&format!(
                    "{:<100}{:>9}{:>8}{:>12}{:>10}{:>16.2}{:>12.0}\n",
                    r.device,
                    r.threads,
                    r.steps,
                    r.particles,
                    r.scenarios,
                    r.particle_steps_per_s / 1e6,
                    r.flights_per_s
                ));
            }
            let cpu = row
                .iter()
                .find(|r| r.device.starts_with("cpu") && r.threads == all_threads);
            for g in row.iter().filter(|r| r.device.starts_with("gpu")) {
                if let Some(c) = cpu {
                    out(&format!(
                        "  GPU / CPU ({} threads) = {:.2}×  ({})\n",
                        c.threads,
                        g.particle_steps_per_s / c.particle_steps_per_s,
                        g.device
                    ));
                }
            }
        }
        records.extend(row);
    }
    let ops = crate::backend::bench::ops_per_step(&params[0], 1000);
    let flops = ops[0] + ops[1] + ops[2];
    if a.json {
        out(&(serde_json::to_string_pretty(&records)? + "\n"));
    } else {
        out(&format!(
            "one particle-step: {flops:.0} flops ({:.0} add/sub, {:.0} mul, {:.0} div) + {:.0} other lane ops (min/max/abs/floor/compare/select)\n",
            ops[0], ops[1], ops[2], ops[3]
        ));
        if let Some(best) = records
            .iter()
            .map(|r| r.particle_steps_per_s)
            .reduce(f64::max)
        {
            out(&format!(
                "best rate above = {:.1} GFLOP/s\n",
                best * flops / 1e9
            ));
        }
    }
    if let Some(path) = &a.plot {
        plot(path, &records)?;
    }
    Ok(())
}

fn plot(path: &std::path::Path, records: &[Record]) -> Result<()> {
    use crate::report::plots::{line_chart, Series};
    let mut names: Vec<String> = Vec::new();
    for r in records {
        let key = format!("{} ({} thr)", r.device, r.threads);
        if !names.contains(&key) {
            names.push(key);
        }
    }
    let series: Vec<Series> = names
        .iter()
        .map(|n| Series {
            name: n,
            points: records
                .iter()
                .filter(|r| &format!("{} ({} thr)", r.device, r.threads) == n)
                .map(|r| ((r.particles as f64).log10(), r.particle_steps_per_s / 1e6))
                .collect(),
            thin: false,
        })
        .collect();
    line_chart(
        path,
        "Throughput against swarm size",
        "log10(particles)",
        "M particle-steps/s",
        &series,
    )
}

/// `bench --tune`: the default `tune`'s swarm phase — the config's
/// optimiser over the paper's scaling gains, every flight it flies — timed
/// on the CPU backend (every core) and each GPU
/// kernel, with the particle-steps actually flown.
fn tune_phase(
    cfg: &crate::config::Config,
    fam: &Families,
    widths: &[Width],
    repack_steps: u32,
    gpus: &mut [GpuBackend],
    device: Device,
    json: bool,
) -> Result<()> {
    use crate::backend::Backend;
    let mut backends: Vec<Box<dyn Backend>> = Vec::new();
    if device != Device::Gpu {
        for w in widths {
            backends.push(Box::new(
                CpuBackend::with_width(0, *w)?.with_repack_steps(repack_steps),
            ));
        }
    }
    // With `[ensemble]` on (e.g. `--preset robust`) the robust swarm's
    // problem: the paper's gains on the training ensemble.
    let spec = crate::tune::SwarmSpec {
        space: crate::config::SpaceKind::Scaling,
        scenarios: if cfg.ensemble.training > 0 {
            crate::tune::Scenarios::Robust(cfg.ensemble.training)
        } else {
            crate::tune::Scenarios::Nominal
        },
        optimizer: cfg.tune.optimizer,
    };
    let params = if cfg.ensemble.training > 0 {
        let ens = crate::ensemble::sample::ensemble(cfg)?;
        let training = ens.of_split(crate::ensemble::Split::Training);
        crate::tune::problem::scenario_params(cfg, Some(fam), spec.controller(), &training)?
    } else {
        crate::tune::problem::tuning_scenarios(cfg, fam)?
    };
    let mut rows = Vec::new();
    // Pruning off, then on, on each backend in turn: the same swarm (the
    // best cost printed must agree), fewer steps flown.
    let mut fly = |b: &mut dyn Backend, prune: bool| -> Result<(f64, u64)> {
        let mut c = cfg.clone();
        c.tune.prune = prune;
        let t = std::time::Instant::now();
        let mut p = crate::tune::problem::TuneProblem::on(params.clone(), &c, b);
        let st = crate::tune::search::swarm(
            &c,
            &mut p,
            &spec,
            None,
            &crate::tune::RunOptions::default(),
            &mut [],
        )?;
        let secs = t.elapsed().as_secs_f64();
        let prune_key = if prune { "on" } else { "off" };
        let r = serde_json::json!({
            "device": p.backend.describe(),
            "prune": prune_key,
            "seconds": secs,
            "flights": p.evaluations,
            "pruned": p.pruned,
            "particle_steps": p.steps_flown,
            "particle_steps_per_s": p.steps_flown as f64 / secs.max(1e-12),
            "best_cost": st.best_cost,
        });
        if !json {
            out(&format!(
                "{:<90} prune {:<3} {:>8.2} s {:>8} flights {:>13} steps flown {:>8.2} M/s  best {:.6}\n",
                p.backend.describe(),
                prune_key,
                secs,
                p.evaluations,
                p.steps_flown,
                p.steps_flown as f64 / secs.max(1e-12) / 1e6,
                st.best_cost
            ));
        }
        rows.push(r);
        Ok((secs, p.steps_flown))
    };
    let mut both = |b: &mut dyn Backend| -> Result<()> {
        let (t_off, s_off) = fly(b, false)?;
        let (t_on, s_on) = fly(b, true)?;
        if !json {
            out(&format!(
                "  pruning: {:.2}× fewer particle-steps, {:.2}× less wall time\n",
                s_off as f64 / (s_on as f64).max(1.0),
                t_off / t_on.max(1e-12)
            ));
        }
        Ok(())
    };
    for b in backends.iter_mut() {
        both(b.as_mut())?;
    }
    for g in gpus.iter_mut() {
        both(g)?;
    }
    if json {
        out(&(serde_json::to_string_pretty(&rows)? + "\n"));
    }
    Ok(())
}
