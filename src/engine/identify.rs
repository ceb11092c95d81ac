//! `quadtune identify` and Python's `identify` (docs/identify.md): a flight
//! log and a base airframe in; the identified airframe, its ensemble, a
//! report and identify.json out.

use crate::backend::replay::Replayer;
use crate::config::identify::IdentifyConfig;
use crate::config::Config;
use crate::error::bad_input;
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
    /// The weighed mass, kg, over the config's.
    pub mass: Option<f64>,
}

/// The base config and the identify config of a request, validated.
pub fn load(req: &IdentifyRequest) -> Result<(Config, IdentifyConfig, String)> {
    let base = Config::airframe_under(&req.airframe, None).map_err(bad_input)?;
    let mut cfg = match &req.config {
        Some(p) => {
            let text =
                crate::fsutil::read_text(p, crate::limits::MAX_CONFIG_BYTES, "identify config")
                    .map_err(bad_input)?;
            IdentifyConfig::from_toml(&text, &p.display().to_string()).map_err(bad_input)?
        }
        None => IdentifyConfig::default(),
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
    let rows = identify::outputs::rows(&id);
    let json = identify::outputs::json(&id, &rows);
    if let Some(dir) = out {
        identify::outputs::write(&id, dir, &overlay, &req.airframe)?;
    }
    Ok((id, json))
}
