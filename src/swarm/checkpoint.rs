//! Checkpoints: the whole solver state after an iteration, as JSON, written
//! atomically; floats round-trip exactly, so a resumed run is bit-identical.
//! [`Checkpointer`] is the observer that writes one after every iteration.

use super::observer::Observer;
use crate::fsutil::write_atomic;
use anyhow::{anyhow, bail, Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const FORMAT: &str = "quadtune-pso-checkpoint";
const VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint<Settings, State> {
    pub format: String,
    pub version: u32,
    /// Identifies the problem (config, training, scenarios): a checkpoint
    /// resumes only the run it came from.
    pub fingerprint: String,
    pub settings: Settings,
    pub state: State,
}

/// Writes a checkpoint atomically.
pub fn save<Se: Serialize, St: Serialize>(
    path: &Path,
    fingerprint: &str,
    settings: &Se,
    state: &St,
) -> Result<()> {
    let c = Checkpoint {
        format: FORMAT.to_string(),
        version: VERSION,
        fingerprint: fingerprint.to_string(),
        settings,
        state,
    };
    write_atomic(path, serde_json::to_string(&c)?.as_bytes())
}

/// Loads a checkpoint and checks it belongs to this run (format, fingerprint,
/// settings). The state's shape is the solver's to check
/// (`Solver::check_state`, which the executor calls on resume).
pub fn load<Se: DeserializeOwned + PartialEq, St: DeserializeOwned>(
    path: &Path,
    fingerprint: &str,
    settings: &Se,
) -> Result<St> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read checkpoint {}", path.display()))?;
    let c: Checkpoint<Se, St> = serde_json::from_str(&text)
        .map_err(|e| anyhow!("checkpoint {} is not readable: {e}", path.display()))?;
    let what = path.display();
    if c.format != FORMAT || c.version != VERSION {
        bail!(
            "checkpoint {what}: format {} v{} is not {FORMAT} v{VERSION}",
            c.format,
            c.version
        );
    }
    if c.fingerprint != fingerprint {
        bail!("checkpoint {what} belongs to another run (different config or data); delete it or drop --resume");
    }
    if &c.settings != settings {
        bail!("checkpoint {what} was written with other swarm settings");
    }
    Ok(c.state)
}

/// Writes the state to `path` after every iteration.
pub struct Checkpointer<Se> {
    pub path: PathBuf,
    pub fingerprint: String,
    pub settings: Se,
}

impl<Se: Serialize, St: Serialize> Observer<St> for Checkpointer<Se> {
    fn observe(&mut self, state: &St) -> Result<()> {
        save(&self.path, &self.fingerprint, &self.settings, state)
    }
}
