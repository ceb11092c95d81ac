//! `quadtune identify` (a flight log → the identified airframe, its
//! ensemble, a report) and `quadtune synth-log` (a flight log of a
//! simulated vehicle whose truth is known, to try identify on).

use super::options::{ConfigOpt, GpuOpt};
use super::output::out;
use crate::engine::identify::{run as run_identify, IdentifyRequest, SynthRequest};
use anyhow::Result;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// The flight log: a PX4 ULog (.ulg) or a CSV in quadtune's schema (docs/identify.md).
    #[arg(long, value_name = "FILE")]
    pub log: PathBuf,
    /// The base airframe the log's vehicle is a variant of: a shipped one
    /// (crazyflie21, x500, iris) or a file; its parameters are searched
    /// around it.
    #[arg(long, value_name = "NAME|FILE")]
    pub airframe: String,
    /// A TOML file with an [identify] table (windows, bounds, swarm; docs/identify.md).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The vehicle's weighed mass, kg (default: the airframe's): motion
    /// measures thrust/mass only.
    #[arg(long, value_name = "KG")]
    pub mass: Option<f64>,
    /// Where airframe.toml, ensemble.toml, report.html and identify.json go.
    #[arg(long, default_value = "out/identify")]
    pub out: PathBuf,
    /// cpu (default), gpu, or auto: where the replays fly (the same bits).
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: crate::backend::device::Device,
    #[command(flatten)]
    pub gpu: GpuOpt,
}

pub fn run(a: IdentifyArgs) -> Result<()> {
    let mut replayer = crate::backend::device::select_replayer(a.device, &a.gpu.options()?)?;
    let req = IdentifyRequest {
        log: a.log,
        airframe: a.airframe,
        config: a.config,
        config_text: None,
        mass: a.mass,
    };
    let (id, json) = run_identify(&req, replayer.as_mut(), Some(&a.out))?;
    let held = &json["cost"]["held_out"];
    out(&format!(
        "identified {} from {}: held-out cost {:.4} (base airframe {:.4}, ratio {:.3}); {} evaluations, {} replay steps, {:.1} s on {}\n",
        id.space.airframe.name,
        id.origin,
        held["identified"].as_f64().unwrap_or(f64::NAN),
        held["base"].as_f64().unwrap_or(f64::NAN),
        held["ratio"].as_f64().unwrap_or(f64::NAN),
        id.fit.evaluations,
        id.fit.steps,
        id.wall_s,
        id.replayer
    ));
    for r in crate::identify::table::rows(&id)
        .iter()
        .filter(|r| r.fitted)
    {
        out(&format!(
            "  {:<26} {:>12.6} {:<6} (base {:.6}{})\n",
            r.name,
            r.identified,
            r.unit,
            r.base,
            r.std
                .map_or(String::new(), |s| format!(", bootstrap σ {s:.2e}"))
        ));
    }
    out(&format!(
        "wrote {}/airframe.toml, ensemble.toml, report.html, identify.json\n",
        a.out.display()
    ));
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct SynthLogArgs {
    /// The vehicle that flies (its `[truth]` factors applied: put them in --config).
    #[command(flatten)]
    pub config: ConfigOpt,
    /// The log to write: .ulg (PX4's topics and frames; a normalised-command
    /// airframe) or .csv (quadtune's schema).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Flight length, s.
    #[arg(long, default_value_t = 16.0)]
    pub seconds: f64,
    /// Motors and gyro logged at this rate, Hz (default: the cascade's
    /// fastest loop, where the motor commands change: PX4's rate loop, the
    /// Crazyflie's attitude loop).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Attitude, position and velocity logged at this rate, Hz.
    #[arg(long, default_value_t = 50.0)]
    pub state_rate: f64,
    /// Input delay, log samples.
    #[arg(long, default_value_t = 1)]
    pub delay: u32,
    /// No sensor noise, bias, jitter or dropout.
    #[arg(long)]
    pub clean: bool,
}

pub fn synth_log(a: SynthLogArgs) -> Result<()> {
    let cfg = a.config.load()?;
    let req = SynthRequest {
        seconds: a.seconds,
        rate: a.rate,
        state_rate: a.state_rate,
        delay: a.delay,
        clean: a.clean,
    };
    let written = crate::engine::identify::synth_log(&cfg, &req, &a.out)?;
    out(&format!(
        "wrote {} ({:.1} s of {}, {} motor samples)\n",
        a.out.display(),
        a.seconds,
        cfg.airframe.as_ref().map_or("", |x| x.name.as_str()),
        written.motor_samples
    ));
    Ok(())
}
