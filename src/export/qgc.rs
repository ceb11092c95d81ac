//! The PX4 export (docs/design.md §21): PX4's parameters as the
//! QGroundControl parameter file (`.params`: its header comment lines,
//! then per parameter a TAB-separated row `vehicle-id component-id NAME
//! VALUE MAV_PARAM_TYPE`, 9 = REAL32, 6 = INT32, floats with 18 decimals
//! as QGroundControl writes them, so the f32 flown reads back bit for
//! bit), and the same values as `param set NAME VALUE` lines for the PX4
//! shell (nsh, MAVLink console or a `px4-param` script). Only the
//! parameters quadtune tuned (or, untuned, the config's gains) are written.

use crate::config::px4::{lookup, ParamType, SOURCES};
use crate::config::Config;
use crate::error::bad;
use anyhow::Result;
use std::path::Path;

/// The files' names.
pub const PARAMS_FILE: &str = "px4.params";
pub const SHELL_FILE: &str = "px4_params.txt";

/// The PX4 version the cascade follows (docs/design.md §21).
pub const VERSION: &str = "PX4-Autopilot main";

/// One row's value as QGroundControl writes it: a REAL32 with 18 decimals
/// (its full-precision string), an INT32 as a whole number.
fn qgc_value(ty: ParamType, v: f32) -> String {
    match ty {
        ParamType::Real32 => format!("{:.18}", v as f64),
        ParamType::Int32 => format!("{}", v.round() as i64),
    }
}

/// The `.params` text of `values` (PX4 name, value flown), in their order.
pub fn params_file(values: &[(String, f32)], about: &str) -> Result<String> {
    let mut s = format!(
        "# Onboard parameters for Vehicle 1\n#\n# Stack: PX4 Pro\n# Vehicle: Multi-Rotor\n\
         # Version: {VERSION} ({} @ {})\n# Git Revision: {}\n#\n# {about}\n#\n\
         # Vehicle-Id Component-Id Name Value Type\n",
        SOURCES[3].0,
        &SOURCES[3].1[..8],
        SOURCES[3].1
    );
    for (name, v) in values {
        let p = lookup(name)
            .ok_or_else(|| bad(format!("{name}: not a PX4 parameter quadtune models")))?;
        s += &format!(
            "1\t1\t{name}\t{}\t{}\n",
            qgc_value(p.ty, *v),
            p.ty.mav_type()
        );
    }
    Ok(s)
}

/// The `param set` lines of `values` (the shortest decimal that reads back
/// as the f32 flown), then `param save`.
pub fn shell_script(values: &[(String, f32)], about: &str) -> Result<String> {
    let mut s = format!("# {about}\n# Paste into the PX4 shell (MAVLink console or nsh).\n");
    for (name, v) in values {
        let p = lookup(name)
            .ok_or_else(|| bad(format!("{name}: not a PX4 parameter quadtune models")))?;
        let value = match p.ty {
            ParamType::Real32 => format!("{v:?}"),
            ParamType::Int32 => format!("{}", v.round() as i64),
        };
        s += &format!("param set {name} {value}\n");
    }
    s += "param save\n";
    Ok(s)
}

/// The config's gains (the untuned controller: PX4's defaults for the
/// airframe unless `[px4]` changes them).
pub fn config_values(cfg: &Config) -> Vec<(String, f32)> {
    crate::config::px4::PARAMS
        .iter()
        .take(crate::config::px4::GAINS)
        .map(|p| (p.name.to_string(), cfg.px4.get(p.name) as f32))
        .collect()
}

/// A `.params` file read as QGroundControl reads one: `#` lines skipped,
/// every other line five TAB-separated fields (vehicle and component ids,
/// name, value, MAV_PARAM_TYPE); each name checked against PX4's catalogue
/// and its type against the catalogue's. (name, value) in file order.
pub fn read_params_file(path: &Path) -> Result<Vec<(String, f64)>> {
    let text = crate::fsutil::read_text(path, crate::limits::MAX_CONFIG_BYTES, "parameter file")?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let at = |what: String| bad(format!("{} line {}: {what}", path.display(), i + 1));
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() != 5 {
            return Err(at(format!(
                "expected 5 TAB-separated fields (vehicle, component, name, value, type), got {}",
                f.len()
            )));
        }
        for id in &f[..2] {
            id.parse::<u32>()
                .map_err(|_| at(format!("`{id}` is not a vehicle or component id")))?;
        }
        let name = f[2];
        let p = lookup(name)
            .ok_or_else(|| at(format!("{name} is not a PX4 parameter quadtune models")))?;
        let ty: u32 = f[4]
            .parse()
            .map_err(|_| at(format!("`{}` is not a MAV_PARAM_TYPE", f[4])))?;
        if ty != p.ty.mav_type() {
            return Err(at(format!(
                "{name} is MAV_PARAM_TYPE {}, not {ty}",
                p.ty.mav_type()
            )));
        }
        let v: f64 = f[3]
            .parse()
            .map_err(|_| at(format!("`{}` is not a number", f[3])))?;
        out.push((name.to_string(), v));
    }
    Ok(out)
}
