//! Checkpoints: the whole solver state after an iteration, as JSON, written
//! atomically; floats round-trip exactly, so a resumed run is bit-identical.
//! [`Checkpointer`] is the observer that writes one after every iteration.

use super::observer::Observer;
use crate::fsutil::write_atomic;
use anyhow::{anyhow, bail, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const FORMAT: &str = "quadtune-pso-checkpoint";
/// 2: the producer and the search space are recorded.
const VERSION: u32 = 2;

/// What a checkpoint must match to be resumed: the program that wrote it,
/// the search space, and the problem (a fingerprint of the whole config).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckpointId {
    /// Name and version of the program, e.g. "quadtune 0.1.0".
    pub producer: String,
    /// The search space, e.g. "scaling (12 dimensions)".
    pub space: String,
    /// Identifies the problem (config, training, scenarios).
    pub fingerprint: String,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint<Settings, State> {
    pub format: String,
    pub version: u32,
    pub producer: String,
    pub space: String,
    pub fingerprint: String,
    pub settings: Settings,
    pub state: State,
}

/// Writes a checkpoint atomically.
pub fn save<Se: Serialize, St: Serialize>(
    path: &Path,
    id: &CheckpointId,
    settings: &Se,
    state: &St,
) -> Result<()> {
    let c = Checkpoint {
        format: FORMAT.to_string(),
        version: VERSION,
        producer: id.producer.clone(),
        space: id.space.clone(),
        fingerprint: id.fingerprint.clone(),
        settings,
        state,
    };
    write_atomic(path, serde_json::to_string(&c)?.as_bytes())
}

/// Loads a checkpoint and checks it belongs to this run (format, program,
/// search space, config, settings), saying which differs. The state's shape
/// is the solver's to check (`Solver::check_state`, which the executor calls
/// on resume).
pub fn load<Se: DeserializeOwned + PartialEq, St: DeserializeOwned>(
    path: &Path,
    id: &CheckpointId,
    settings: &Se,
) -> Result<St> {
    let text = crate::fsutil::read_text(path, crate::limits::MAX_CHECKPOINT_BYTES, "checkpoint")?;
    let what = path.display();
    // The header first, so an old or foreign file says what it is.
    #[derive(Deserialize)]
    struct Header {
        format: Option<String>,
        version: Option<u32>,
    }
    let h: Header = serde_json::from_str(&text)
        .map_err(|e| anyhow!("checkpoint {what} is not readable: {e}"))?;
    let (format, version) = (h.format.unwrap_or_default(), h.version.unwrap_or(0));
    if format != FORMAT || version != VERSION {
        bail!("checkpoint {what}: format {format} v{version} is not {FORMAT} v{VERSION}");
    }
    let c: Checkpoint<Se, St> = serde_json::from_str(&text)
        .map_err(|e| anyhow!("checkpoint {what} is not readable: {e}"))?;
    if c.producer != id.producer {
        bail!(
            "checkpoint {what} was written by {}, this is {}: its run cannot be continued bit for bit; delete it or drop --resume",
            c.producer,
            id.producer
        );
    }
    if c.space != id.space {
        bail!(
            "checkpoint {what} searches the {} space, this run the {} space; delete it or drop --resume",
            c.space,
            id.space
        );
    }
    if c.fingerprint != id.fingerprint {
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
    pub id: CheckpointId,
    pub settings: Se,
}

impl<Se: Serialize, St: Serialize> Observer<St> for Checkpointer<Se> {
    fn observe(&mut self, state: &St) -> Result<()> {
        save(&self.path, &self.id, &self.settings, state)
    }
}
