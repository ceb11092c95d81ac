//! `quadtune export --format json`: the controller as a plain parameter
//! file, so that a firmware port can load new gains without recompiling
//! (`qt_load` checks the same version and checksum) and roll back to the
//! old file. The numbers are the parameter block in layout order; the
//! offsets are named beside them.

use super::layout::{checksum, LAYOUT_VERSION, NAMED, PARAMS_LEN};
use super::onboard::Params;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What identifies the file.
pub const FORMAT: &str = "quadtune-controller";

#[derive(Debug, Serialize, Deserialize)]
struct File {
    format: String,
    version: u32,
    /// FNV-1a 32 of the f32 bit patterns, "0x%08x".
    checksum: String,
    controller: String,
    source: Vec<String>,
    layout: BTreeMap<String, usize>,
    params: Vec<f32>,
}

/// The JSON text for `params`.
pub fn to_json(params: &Params, controller: &str, source: &[String]) -> Result<String> {
    params.check()?;
    let f = File {
        format: FORMAT.into(),
        version: LAYOUT_VERSION,
        checksum: format!("0x{:08x}", checksum(&params.0)),
        controller: controller.into(),
        source: source.to_vec(),
        layout: NAMED.iter().map(|(n, at)| (n.to_string(), *at)).collect(),
        params: params.0.to_vec(),
    };
    Ok(serde_json::to_string_pretty(&f)? + "\n")
}

/// Reads a parameter file back, checking what `qt_load` checks.
pub fn from_json(text: &str) -> Result<Params> {
    let f: File = serde_json::from_str(text).context("not a quadtune controller file")?;
    if f.format != FORMAT {
        bail!("not a quadtune controller file (format {:?})", f.format);
    }
    if f.version != LAYOUT_VERSION {
        bail!(
            "controller file has layout version {}, this quadtune reads {LAYOUT_VERSION}",
            f.version
        );
    }
    if f.params.len() != PARAMS_LEN {
        bail!(
            "controller file has {} parameters, the layout has {PARAMS_LEN}",
            f.params.len()
        );
    }
    let p = Params(f.params.clone().try_into().expect("length checked"));
    let sum = format!("0x{:08x}", checksum(&p.0));
    if sum != f.checksum {
        bail!(
            "controller file checksum {} does not match its parameters ({sum})",
            f.checksum
        );
    }
    p.check()?;
    Ok(p)
}
