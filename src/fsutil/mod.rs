//! File utilities every layer may use: atomic writes (temporary sibling,
//! fsync, rename), output directories and their folders ([`outdir`]).

pub mod outdir;

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `path` in the same directory with its stem renamed by `rename`, its
/// extension kept.
pub fn restemmed(path: &Path, rename: impl FnOnce(&str) -> String) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{}{ext}", rename(&stem)))
}

/// `.NAME.tmp-PID.EXT`: hidden, unique per process, and keeping the extension
/// (the PNG encoder picks its format from it).
fn temp_sibling(path: &Path) -> PathBuf {
    restemmed(path, |stem| format!(".{stem}.tmp-{}", std::process::id()))
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })
}

/// Lets `write` produce the file at a temporary path, then renames it to `path`.
/// On error the temporary file is removed and `path` is untouched.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_sibling(path);
    let result = write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(Into::into));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Creates the output directory (and parents) with a clear error.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// A value as pretty JSON with every object's keys in sorted order (through
/// `serde_json::Value`, whose maps are sorted): the one form quadtune writes
/// JSON in, so files compare byte for byte whatever the field order of the
/// Rust types. Non-finite floats become `null`.
pub fn canonical_json<T: serde::Serialize>(value: &T) -> Result<String> {
    Ok(serde_json::to_string_pretty(&serde_json::to_value(value)?)?)
}

/// Serde `with` helpers that write a non-finite float as an explicit
/// string — `"NaN"`, `"inf"` or `"-inf"` — where JSON would silently write
/// `null`: a reader sees what happened instead of a missing number.
pub mod nonfinite {
    use serde::Serializer;

    fn name(v: f64) -> &'static str {
        if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        }
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_str(name(*v))
        }
    }

    /// Reads what [`serialize`] writes (and `null`, as NaN).
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Number(f64),
            Name(String),
            Null(()),
        }
        match <Repr as serde::Deserialize>::deserialize(d)? {
            Repr::Number(v) => Ok(v),
            Repr::Null(()) => Ok(f64::NAN),
            Repr::Name(n) => match n.as_str() {
                "NaN" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                other => Err(serde::de::Error::custom(format!(
                    "expected a number, \"NaN\", \"inf\" or \"-inf\", found {other:?}"
                ))),
            },
        }
    }

    /// For `f32` fields (written as the f64 they convert to, as serde_json does).
    pub mod f32 {
        use serde::Serializer;
        pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
            super::serialize(&(*v as f64), s)
        }
    }

    /// For `Vec<f64>` fields: each element as [`serialize`] writes it.
    pub mod vec {
        use serde::ser::SerializeSeq;
        use serde::{Deserialize, Serializer};

        #[derive(Deserialize)]
        struct Elem(#[serde(with = "super")] f64);

        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            struct Elem<'a>(&'a f64);
            impl serde::Serialize for Elem<'_> {
                fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                    super::serialize(self.0, s)
                }
            }
            let mut seq = s.serialize_seq(Some(v.len()))?;
            for x in v {
                seq.serialize_element(&Elem(x))?;
            }
            seq.end()
        }

        pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            Ok(Vec::<Elem>::deserialize(d)?
                .into_iter()
                .map(|e| e.0)
                .collect())
        }
    }

    /// For `Option<f64>` fields: `None` stays `null` (no value), a
    /// non-finite value becomes its name.
    pub mod option {
        use serde::Serializer;
        pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
            match v {
                Some(x) => super::serialize(x, s),
                None => s.serialize_none(),
            }
        }
    }
}

/// An exclusive lock on an output directory, held while a run writes into
/// it (an OS file lock on `DIR/.quadtune.lock`, released when dropped or
/// when the process dies). The lock file names its holder.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
}

/// Takes the lock of `dir` for `what` (e.g. "tune"), or says who holds it.
pub fn lock_dir(dir: &Path, what: &str) -> Result<DirLock> {
    lock_named(dir, ".quadtune.lock", what)
}

/// [`lock_dir`] with a lock file of its own name: processes that share a
/// directory but not its files (the shards of a study) lock apart.
pub fn lock_named(dir: &Path, name: &str, what: &str) -> Result<DirLock> {
    use std::io::{Read, Seek};
    let path = dir.join(name);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .with_context(|| format!("cannot open the lock file {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            let holder = if holder.is_empty() {
                "another quadtune run"
            } else {
                holder
            };
            return Err(crate::error::bad(format!(
                "output directory {} is in use by {holder}; wait for it, or choose another --out",
                dir.display()
            )));
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(anyhow::Error::new(e).context(format!(
                "cannot lock the output directory {}",
                dir.display()
            )))
        }
    }
    file.set_len(0)?;
    file.rewind()?;
    write!(file, "quadtune {what} (pid {})", std::process::id())?;
    file.sync_all()?;
    Ok(DirLock { _file: file })
}

/// Reads a text file of at most `limit` bytes: a longer file (or an endless
/// one such as a device) is refused instead of filling memory, invalid
/// UTF-8 is an error. `what` names the file in errors ("config file").
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String> {
    use std::io::Read;
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot read {what} {}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .with_context(|| format!("cannot read {what} {}", path.display()))?;
    if bytes.len() as u64 > limit {
        anyhow::bail!(
            "{what} {} is larger than {limit} bytes; it is not read",
            path.display()
        );
    }
    String::from_utf8(bytes)
        .map_err(|e| anyhow::anyhow!("{what} {} is not UTF-8 text ({e})", path.display()))
}
