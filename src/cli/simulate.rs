//! `quadtune simulate`: one flight, its metrics, trajectory and figures.

use super::options::ConfigOpt;
use super::output::out;
use crate::controllers::Controller;
use crate::engine::simulate;
use crate::error::bad;
use crate::fsutil::{ensure_dir, write_atomic};
use crate::report::{figures, table, trajectory};
use crate::sim::metrics::StepMetrics;
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub config: ConfigOpt,
    /// Controller on every channel (default: the cascade's own, `pid` on
    /// the paper's, `crazyflie` on the Crazyflie's). `pso-anfis-i`,
    /// `pso-pid`, `pso-anfis` and `pso-crazyflie` are tuned ones: they need
    /// `--from`. A controller flies its own cascade.
    #[arg(long, value_enum)]
    pub controller: Option<Controller>,
    /// Fly the controller a `tune` wrote into this directory (the same
    /// `--from` as `export`): its gains and ANFIS, checked against the
    /// directory's results; the flight is the directory's config.toml, or
    /// `--config`, with `--scenario` and `--payload` over it.
    #[arg(long, value_name = "OUT", conflicts_with = "fis_dir")]
    pub from: Option<PathBuf>,
    /// With `--from` a firmware tune: fly its robust swarm's gains instead
    /// of the nominal swarm's.
    #[arg(long, requires = "from")]
    pub robust: bool,
    /// A firmware's parameter file over the config: a cflib one
    /// (crazyflie_params.yaml, as cflib's ParamFileManager or `export
    /// --format crazyflie` writes it: its stored values over
    /// `[crazyflie]`), or a QGroundControl one (`.params`, as QGC or
    /// `export --format px4` writes it: its values over `[px4]`).
    #[arg(long, value_name = "FILE", conflicts_with = "from")]
    pub params: Option<PathBuf>,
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

pub fn run(a: SimulateArgs) -> Result<()> {
    if a.csv_every == 0 {
        return Err(bad("--csv-every must be at least 1"));
    }
    // With --from, the tune's own flight unless --config names another.
    let given = (a.from.is_none() || a.config.config.is_some())
        .then(|| a.config.load())
        .transpose()?;
    let mut cfg = simulate::flight_config(a.from.as_deref(), given)?;
    if let Some(file) = &a.params {
        if file.extension().is_some_and(|e| e == "params") {
            for (name, v) in
                crate::export::qgc::read_params_file(file).map_err(crate::error::bad_input)?
            {
                cfg.px4.set(&name, v);
            }
        } else {
            for (name, v) in
                crate::export::cflib::read_params_yaml(file).map_err(crate::error::bad_input)?
            {
                let (group, param) = name
                    .split_once('.')
                    .expect("catalogued names are group.name");
                cfg.crazyflie.set(group, param, v);
            }
        }
        cfg.validate()
            .map_err(|e| crate::error::bad(format!("{}: {e}", file.display())))?;
    }
    let sim = simulate::simulate(
        &cfg,
        &simulate::Request {
            controller: a.controller,
            from: a.from.as_deref(),
            robust: a.robust,
            fis_dir: a.fis_dir.as_deref(),
            scenario: a.scenario.as_deref(),
            payload: a.payload,
            payload_at: a.payload_at,
            ..Default::default()
        },
    )?;
    if let Some(name) = &sim.scenario {
        out(&format!("scenario {name}\n"));
    }
    let (name, flight, status) = (sim.controller.key(), &sim.flight, sim.status());
    out(&format!(
        "controller {name}: {status}, cost (weighted ITAE) {:.6}\n",
        flight.last.cost
    ));
    out(&table::channel_table(&sim.metrics));
    ensure_dir(&a.out)?;
    let json = MetricsJson {
        controller: name,
        cost: flight.last.cost,
        status,
        channels: sim.metrics.iter().cloned().collect(),
    };
    write_atomic(
        &a.out.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    trajectory::write_csv(&a.out.join("trajectory.csv"), &flight.samples, a.csv_every)?;
    let figs = crate::fsutil::outdir::folder(&a.out, crate::fsutil::outdir::FIGURES)?;
    figures::response_figures(&figs, &[(name, flight)])?;
    figures::realism_figures(&figs, flight)?;
    out(&format!("wrote {}\n", a.out.display()));
    Ok(())
}
