//! The layout of an output directory (`tune`, `train-controllers`): what a
//! person reads first at the top — `results.json`, `table.md`,
//! `report.html`, `config.toml` — and everything else in a folder named for
//! what it holds.
//!
//! ```text
//! out/
//!   results.json  table.md  report.html  config.toml  run.json  …
//!   figures/      every PNG (responses, payload, convergence, held-out)
//!   controllers/  the ANFIS as MATLAB .fis and JSON (trained, tuned)
//!   data/         training data, convergence per swarm (CSV), ensemble.json
//!   checkpoints/  one per swarm, what `tune --resume` continues from
//! ```
//!
//! Readers look in the folder first and then at the top, where quadtune
//! before this layout (or a person by hand) put the same file, so an older
//! output directory still works as `--fis-dir`, `export --from` and
//! `simulate --from`.

use anyhow::Result;
use std::path::{Path, PathBuf};

/// Every PNG a run draws.
pub const FIGURES: &str = "figures";
/// The ANFIS controllers as `.fis` and `.json`.
pub const CONTROLLERS: &str = "controllers";
/// The training data (one CSV per family), each swarm's convergence, the
/// drawn scenarios.
pub const DATA: &str = "data";
/// The swarms' checkpoints.
pub const CHECKPOINTS: &str = "checkpoints";
/// The paper's swarm's checkpoint; the other swarms' sit beside it
/// (`checkpoint_pid.json`, `checkpoint_robust.json`, …).
pub const CHECKPOINT: &str = "checkpoint.json";

/// `out/<folder>`, created (with `out`) when missing.
pub fn folder(out: &Path, folder: &str) -> Result<PathBuf> {
    let dir = out.join(folder);
    super::ensure_dir(&dir)?;
    Ok(dir)
}

/// Where the paper's swarm's checkpoint of `out` lives.
pub fn checkpoint(out: &Path) -> PathBuf {
    out.join(CHECKPOINTS).join(CHECKPOINT)
}

/// A file a reader wants from `folder` of `dir`: there when it exists,
/// otherwise at `dir`'s top (the layout before folders, or a directory a
/// person filled by hand). The folder's path when neither exists, so the
/// error names where it should be.
pub fn find(dir: &Path, folder: &str, name: &str) -> PathBuf {
    let inside = dir.join(folder).join(name);
    let top = dir.join(name);
    if !inside.exists() && top.exists() {
        top
    } else {
        inside
    }
}

/// The one-line refusal for resuming an output written before checkpoints
/// had their folder: `None` when `out` is not such a directory.
pub fn old_checkpoint(out: &Path) -> Option<String> {
    let old = out.join(CHECKPOINT);
    (old.is_file() && !checkpoint(out).exists()).then(|| {
        format!(
            "{} is the output of an older quadtune (checkpoint.json at its top): move {} and its \
             checkpoint_*.json siblings into {}/, or add --checkpoint {} to --resume",
            out.display(),
            old.display(),
            out.join(CHECKPOINTS).display(),
            old.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn find_prefers_the_folder_then_the_top_then_names_the_folder() {
        let d = std::env::temp_dir().join(format!("qt-outdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join(CONTROLLERS)).unwrap();
        // Neither: the folder's path (where it should be).
        assert_eq!(
            find(&d, CONTROLLERS, "z.fis"),
            d.join(CONTROLLERS).join("z.fis")
        );
        // Only at the top (an old layout): the top.
        std::fs::write(d.join("z.fis"), "x").unwrap();
        assert_eq!(find(&d, CONTROLLERS, "z.fis"), d.join("z.fis"));
        // Both: the folder wins.
        std::fs::write(d.join(CONTROLLERS).join("z.fis"), "y").unwrap();
        assert_eq!(
            find(&d, CONTROLLERS, "z.fis"),
            d.join(CONTROLLERS).join("z.fis")
        );
        // An old checkpoint at the top is refused with how to go on.
        assert!(old_checkpoint(&d).is_none());
        std::fs::write(d.join(CHECKPOINT), "{}").unwrap();
        let msg = old_checkpoint(&d).unwrap();
        assert!(msg.contains("--resume") && !msg.contains('\n'), "{msg}");
        folder(&d, CHECKPOINTS).unwrap();
        std::fs::write(checkpoint(&d), "{}").unwrap();
        assert!(old_checkpoint(&d).is_none());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
