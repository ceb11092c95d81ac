//! The Crazyflie export (docs/design.md §20): the firmware parameters as
//! the persistent-parameter file cflib's `ParamFileManager` reads and its
//! `ParamFileHelper.store_params_from_file` sets and stores on a
//! Crazyflie (`type: persistent_param_state`, `version: '1'`, per
//! `group.name` its default, stored value and `is_stored`), and a short
//! cflib script that does so. Floats are the f32 values flown, written
//! as the shortest decimal that reads back as the same f32; the 16- and
//! 32-bit parameters as whole numbers.

use crate::config::crazyflie::{lookup, ParamType};
use crate::config::Config;
use crate::error::bad;
use anyhow::{Context, Result};
use std::path::Path;

/// The parameter file's name, and the script's.
pub const PARAMS_FILE: &str = "crazyflie_params.yaml";
pub const SCRIPT_FILE: &str = "store_params.py";

/// `v` as the firmware stores parameter `group.name`.
fn literal(name: &str, v: f64) -> Result<String> {
    let (group, param) = name
        .split_once('.')
        .ok_or_else(|| bad(format!("{name}: not a group.name parameter")))?;
    let p =
        lookup(group, param).ok_or_else(|| bad(format!("{name}: not a Crazyflie parameter")))?;
    Ok(match p.ty {
        ParamType::Float => format!("{:?}", v as f32),
        ParamType::U16 | ParamType::U32 => format!("{}", v.round() as u64),
    })
}

/// The YAML text of `values` (`group.name`, value flown), in their order.
pub fn params_yaml(values: &[(String, f32)], about: &str) -> Result<String> {
    let mut s = format!(
        "# {about}\n# Load with cflib: ParamFileHelper(cf).store_params_from_file('{PARAMS_FILE}')\n\
         type: persistent_param_state\nversion: '1'\nparams:\n"
    );
    for (name, v) in values {
        let (group, param) = name.split_once('.').unwrap_or((name, ""));
        let default = lookup(group, param)
            .ok_or_else(|| bad(format!("{name}: not a Crazyflie parameter")))?
            .default;
        s += &format!(
            "  {name}:\n    default_value: {}\n    is_stored: true\n    stored_value: {}\n",
            literal(name, default)?,
            literal(name, *v as f64)?
        );
    }
    Ok(s)
}

/// A cflib script that sets and stores the file's parameters on the
/// Crazyflie at a URI (first argument; cflib's default otherwise).
pub fn store_script() -> String {
    format!(
        r#""""Set and store the parameters of {PARAMS_FILE} on a Crazyflie (written by quadtune).

Usage: python3 {SCRIPT_FILE} [URI]   (default radio://0/80/2M/E7E7E7E7E7)
"""
import sys

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from cflib.utils.param_file_helper import ParamFileHelper

uri = sys.argv[1] if len(sys.argv) > 1 else "radio://0/80/2M/E7E7E7E7E7"
cflib.crtp.init_drivers()
with SyncCrazyflie(uri, cf=Crazyflie(rw_cache="./cache")) as scf:
    ok = ParamFileHelper(scf.cf).store_params_from_file("{PARAMS_FILE}")
    sys.exit(0 if ok else 1)
"#
    )
}

/// A firmware tune's swarm from its results.json: the nominal one, or
/// the robust one (`robust`): (results key, its entry).
pub fn tuned_swarm(dir: &Path, robust: bool) -> Result<(String, serde_json::Value)> {
    let path = dir.join("results.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: not a tune output", dir.display()))
        .map_err(crate::error::bad_input)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    let swarms = v["swarms"]
        .as_object()
        .filter(|_| v["cascade"].is_string())
        .ok_or_else(|| {
            bad(format!(
                "{}: not a firmware cascade's tune (no swarms)",
                path.display()
            ))
        })?;
    let want = if robust { "(robust)" } else { "(nominal)" };
    let (key, s) = swarms
        .iter()
        .find(|(k, _)| k.ends_with(want))
        .ok_or_else(|| {
            bad(format!(
                "{}: no {} swarm{}",
                path.display(),
                &want[1..want.len() - 1],
                if robust {
                    " (tune with an ensemble)"
                } else {
                    ""
                }
            ))
        })?;
    Ok((key.clone(), s.clone()))
}

/// The firmware values of that swarm (results.json's `firmware`).
pub fn tuned_values(dir: &Path, robust: bool) -> Result<(Vec<(String, f32)>, String)> {
    let (key, s) = tuned_swarm(dir, robust)?;
    let path = dir.join("results.json");
    let mut out = Vec::new();
    for (name, x) in s["firmware"].as_object().into_iter().flatten() {
        let x = x
            .as_f64()
            .ok_or_else(|| bad(format!("{}: {name} is not a number", path.display())))?;
        out.push((name.clone(), x as f32));
    }
    Ok((out, key))
}

/// The config's own values of every catalogued parameter (the untuned
/// controller: the firmware defaults unless `[crazyflie]` changes them).
pub fn config_values(cfg: &Config) -> Vec<(String, f32)> {
    crate::config::crazyflie::catalogue()
        .into_iter()
        .filter(|p| p.group != "build")
        .map(|p| {
            (
                format!("{}.{}", p.group, p.name),
                cfg.crazyflie.get(p.group, p.name) as f32,
            )
        })
        .collect()
}
