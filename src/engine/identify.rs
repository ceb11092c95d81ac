//! `quadtune identify` and Python's `identify` (docs/identify.md): a flight
//! log and a base airframe in; the identified airframe, its ensemble, a
//! report and identify.json out. And `synth-log` / Python's `synth_log`:
//! a log of a simulated vehicle whose truth is known.

use crate::backend::replay::Replayer;
use crate::config::identify::IdentifyConfig;
use crate::config::Config;
use crate::error::{bad, bad_input};
use crate::identify::synth::{synthesize, ulog_bytes, SynthOptions};
use crate::identify::{self, Identification};
use anyhow::Result;
use std::path::{Path, PathBuf};

/// What an identification is asked.
#[derive(Debug, Clone)]
pub struct IdentifyRequest {
    pub log: PathBuf,
    /// The base airframe: a shipped name or a file.
    pub airframe: String,
    /// A TOML file with an `[identify]` table.
    pub config: Option<PathBuf>,
    /// TOML text with an `[identify]` table (Python's `config=` as text);
    /// over `config` when both are given.
    pub config_text: Option<String>,
    /// The weighed mass, kg, over the config's.
    pub mass: Option<f64>,
}

/// A JSON object (Python's `config=` as a dict) as the TOML text
/// [`IdentifyRequest::config_text`] takes.
pub fn config_text_from_json(json: &str) -> Result<String> {
    let value: toml::Value = serde_json::from_str(json)
        .map_err(|e| crate::error::bad(format!("the identify config dict: {e}")))?;
    toml::to_string(&value).map_err(|e| crate::error::bad(format!("the identify config dict: {e}")))
}

/// The base config and the identify config of a request, validated.
pub fn load(req: &IdentifyRequest) -> Result<(Config, IdentifyConfig, String)> {
    let base = Config::airframe_under(&req.airframe, None).map_err(bad_input)?;
    let mut cfg = match (&req.config_text, &req.config) {
        (Some(text), _) => {
            IdentifyConfig::from_toml(text, "the identify config text").map_err(bad_input)?
        }
        (None, Some(p)) => {
            let text =
                crate::fsutil::read_text(p, crate::limits::MAX_CONFIG_BYTES, "identify config")
                    .map_err(bad_input)?;
            IdentifyConfig::from_toml(&text, &p.display().to_string()).map_err(bad_input)?
        }
        (None, None) => IdentifyConfig::default(),
    };
    if let Some(m) = req.mass {
        cfg.mass = Some(m);
    }
    cfg.validate().map_err(bad_input)?;
    let (_, overlay) = crate::config::airframe::overlay_text(&req.airframe).map_err(bad_input)?;
    Ok((base, cfg, overlay))
}

/// Runs an identification; with `out`, writes its four outputs there.
pub fn run(
    req: &IdentifyRequest,
    replayer: &mut dyn Replayer,
    out: Option<&Path>,
) -> Result<(Identification, serde_json::Value)> {
    let (base, cfg, overlay) = load(req)?;
    let airframe = base.airframe.as_ref().expect("an airframe was laid");
    if !req.log.exists() {
        return Err(crate::error::bad(format!(
            "no flight log at {}",
            req.log.display()
        )));
    }
    let log = identify::log::read(&req.log, airframe).map_err(bad_input)?;
    let id = identify::identify(&log, &base, &cfg, replayer).map_err(bad_input)?;
    let rows = identify::table::rows(&id);
    let json = identify::outputs::json(&id, &rows);
    if let Some(dir) = out {
        identify::outputs::write(&id, dir, &overlay, &req.airframe)?;
    }
    Ok((id, json))
}

/// What a synthetic log is asked: its length and rates, and how clean.
#[derive(Debug, Clone)]
pub struct SynthRequest {
    /// Flight length, s.
    pub seconds: f64,
    /// Motors and gyro, Hz (None: the cascade's fastest loop, where the
    /// motor commands change).
    pub rate: Option<f64>,
    /// Attitude, position and velocity, Hz (at most `rate`).
    pub state_rate: f64,
    /// Input delay, log samples.
    pub delay: u32,
    /// No sensor noise, bias, jitter or dropout.
    pub clean: bool,
}

/// What [`synth_log`] wrote.
#[derive(Debug, Clone)]
pub struct SynthWritten {
    pub motor_samples: usize,
}

/// Flies `cfg`'s vehicle (its `[truth]` applied) through an exciting flight
/// and writes the log to `out`: `.ulg` (PX4's topics; a normalised-command
/// airframe) or `.csv` (quadtune's schema), atomically.
pub fn synth_log(cfg: &Config, req: &SynthRequest, out: &Path) -> Result<SynthWritten> {
    let fastest = cfg
        .controller
        .every(cfg.sim.dt)
        .into_iter()
        .min()
        .unwrap_or(1)
        .max(1);
    let rate = req.rate.unwrap_or(1.0 / (fastest as f64 * cfg.sim.dt));
    if !(req.seconds > 2.0 && req.seconds <= 600.0) || !(10.0..=5000.0).contains(&rate) {
        return Err(bad(
            "the flight length (--seconds) must be in (2, 600] s and the log rate (--rate) in [10, 5000] Hz",
        ));
    }
    let ulog = match out.extension().and_then(|e| e.to_str()) {
        Some("ulg") => true,
        Some("csv") => false,
        _ => return Err(bad("the log to write must end in .ulg or .csv")),
    };
    let mut opts = SynthOptions {
        seconds: req.seconds,
        log_rate: rate,
        state_rate: req.state_rate.min(rate),
        delay: req.delay,
        ..SynthOptions::default()
    };
    if req.clean {
        opts.noise = [0.0; 4];
        opts.gyro_bias = [0.0; 3];
        opts.jitter = 0.0;
        opts.dropout = None;
    }
    let log = synthesize(cfg, &opts).map_err(bad_input)?;
    if ulog {
        let a = cfg.airframe.as_ref().expect("synthesize checked");
        if a.motor.command != crate::config::airframe::MotorCommand::Normalised {
            return Err(bad("a .ulg log holds PX4's normalised motor outputs: this airframe's commands are not (write a .csv)"));
        }
        let curve = a.motor.thrust_curve.unwrap_or(0.0);
        crate::fsutil::write_atomic(out, &ulog_bytes(&log, curve))?;
    } else {
        identify::log::csv::write(&log, out)?;
    }
    Ok(SynthWritten {
        motor_samples: log.motors.t.len(),
    })
}
