//! `quadtune simulate`: one flight, its metrics, trajectory and figures.

use super::options::ConfigOpt;
use crate::controllers::{config_gains, flight_params, Controller, Families};
use crate::deploy::{from_tune_output, Deployable};
use crate::error::{bad, bad_input};
use crate::fsutil::{ensure_dir, write_atomic};
use crate::kernel::flight::Status;
use crate::kernel::params::{FlightParams, Gains};
use crate::report::{figures, table, trajectory};
use crate::sim::metrics::StepMetrics;
use crate::sim::record::fly_recorded;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Controller on every channel. `pso-anfis-i`, `pso-pid` and `pso-anfis`
    /// are tuned ones: they need `--from`.
    #[arg(long, value_enum, default_value = "pid")]
    pub controller: Deployable,
    /// Fly the controller a `tune` wrote into this directory (the same
    /// `--from` as `export`): its gains and ANFIS, checked against the
    /// directory's results; the flight is the directory's config.toml, or
    /// `--config`, with `--scenario` and `--payload` over it.
    #[arg(long, value_name = "OUT", conflicts_with = "fis_dir")]
    pub from: Option<PathBuf>,
    /// Relative payload mass added during the flight (e.g. 0.15); overrides payload.delta.
    #[arg(long, allow_negative_numbers = true)]
    pub payload: Option<f64>,
    /// Time the payload is added, s; overrides payload.at.
    #[arg(long, value_name = "SECONDS")]
    pub payload_at: Option<f64>,
    /// Fly scenario K of a tune output OUT (its data/ensemble.json) or of an
    /// ensemble.json FILE: its true plant, wind, noise, initial offsets,
    /// payload and reference over the config (use the config the ensemble
    /// was drawn with).
    #[arg(long, value_name = "OUT:K|FILE:K")]
    pub scenario: Option<String>,
    /// Output directory for metrics.json, trajectory.csv and figures/.
    #[arg(long, default_value = "out/simulate")]
    pub out: PathBuf,
    /// Load the four ANFIS from this directory (`train-controllers --out`)
    /// instead of training them on the PID flight.
    #[arg(long, value_name = "DIR")]
    pub fis_dir: Option<PathBuf>,
    /// Write every N-th step to the CSV.
    #[arg(long, default_value_t = 10)]
    pub csv_every: usize,
}

#[derive(Serialize)]
struct MetricsJson<'a> {
    controller: &'a str,
    cost: f32,
    status: &'a str,
    channels: BTreeMap<&'a str, StepMetrics>,
}

/// The flight constants and gains of `a.controller` on `cfg`: a tuned
/// controller from `--from` (its PID gains, ANFIS and modes over `cfg`'s
/// flight), or one of the paper's from the config.
fn controller_on(a: &SimulateArgs, cfg: &crate::config::Config) -> Result<(FlightParams, Gains)> {
    if let Some(dir) = &a.from {
        let sel = from_tune_output(dir, a.controller, None)?;
        // The scenario, plant and nominal values are `cfg`'s; what the
        // controller is comes from the tune.
        let mut fp = flight_params(cfg, Controller::Pid, None).map_err(bad_input)?;
        fp.pid = sel.fp.pid;
        fp.anfis = sel.fp.anfis;
        fp.mode = sel.fp.mode;
        return Ok((fp, sel.gains));
    }
    let controller = match a.controller {
        Deployable::Pid => Controller::Pid,
        Deployable::Anfis => Controller::Anfis,
        Deployable::AnfisI => Controller::AnfisI,
        tuned => {
            return Err(bad(format!(
                "--controller {} is a tuned controller: name the tune output with --from OUT",
                tuned.key()
            )))
        }
    };
    let families = match (controller, &a.fis_dir) {
        (Controller::Pid, _) => None,
        (_, Some(dir)) => Some(Families::load_dir(dir).map_err(bad_input)?),
        (_, None) => Some(Families::train(cfg)?),
    };
    let params = flight_params(cfg, controller, families.as_ref()).map_err(bad_input)?;
    Ok((params, config_gains(cfg, controller)))
}

pub fn run(a: SimulateArgs) -> Result<()> {
    let mut cfg = match (&a.from, &a.config.config) {
        // The tune's own flight unless another config is named.
        (Some(dir), None) => {
            crate::config::Config::load(&dir.join("config.toml")).map_err(|e| {
                bad(format!(
                    "{}: not a tune output with a config.toml ({e:#})",
                    dir.display()
                ))
            })?
        }
        _ => a.config.load()?,
    };
    if let Some(spec) = &a.scenario {
        let s = crate::ensemble::Ensemble::pick(spec)?;
        cfg = s.apply(&cfg).map_err(bad_input)?;
        super::output::out(&format!("scenario {}\n", s.name));
    }
    let cfg = super::options::with_overrides(cfg, |cfg| {
        if let Some(d) = a.payload {
            cfg.payload.delta = d;
        }
        if let Some(t) = a.payload_at {
            cfg.payload.at = t;
        }
    })?;
    if a.csv_every == 0 {
        return Err(bad("--csv-every must be at least 1"));
    }
    let (params, gains) = controller_on(&a, &cfg)?;
    let name = a.controller.key();
    let name = name.as_str();
    let flight = fly_recorded(&params, &gains);
    let metrics = flight.metrics(&cfg);
    let status = flight.last.status().map_or("unknown", Status::name);
    super::output::out(&format!(
        "controller {name}: {status}, cost (weighted ITAE) {:.6}\n",
        flight.last.cost
    ));
    super::output::out(&table::channel_table(&metrics));
    ensure_dir(&a.out)?;
    let json = MetricsJson {
        controller: name,
        cost: flight.last.cost,
        status,
        channels: metrics.iter().cloned().collect(),
    };
    write_atomic(
        &a.out.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    trajectory::write_csv(&a.out.join("trajectory.csv"), &flight.samples, a.csv_every)?;
    let figs = crate::fsutil::outdir::folder(&a.out, crate::fsutil::outdir::FIGURES)?;
    figures::response_figures(&figs, &[(name, &flight)])?;
    figures::realism_figures(&figs, &flight)?;
    super::output::out(&format!("wrote {}\n", a.out.display()));
    Ok(())
}
