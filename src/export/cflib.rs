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
        .iter()
        .filter(|p| p.group != "build")
        .map(|p| {
            (
                format!("{}.{}", p.group, p.name),
                cfg.crazyflie.get(p.group, p.name) as f32,
            )
        })
        .collect()
}

/// The stored values of a cflib persistent-parameter file (what
/// `ParamFileManager.write` and [`params_yaml`] write: block YAML with
/// `type`, `version` and `params`), by `group.name`, each checked against
/// the Crazyflie catalogue. Entries with `is_stored: false` are left out
/// (the firmware keeps its default for them).
pub fn read_params_yaml(path: &Path) -> Result<Vec<(String, f64)>> {
    let text = crate::fsutil::read_text(path, crate::limits::MAX_CONFIG_BYTES, "parameter file")?;
    let at = |line: usize, what: &str| bad(format!("{} line {line}: {what}", path.display()));
    let (mut kind, mut version) = (None, None);
    let mut params: Vec<(String, Option<f64>, bool)> = Vec::new();
    let mut in_params = false;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = raw.split(" #").next().unwrap_or("").trim_end();
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        let (key, value) = line
            .trim()
            .split_once(':')
            .ok_or_else(|| at(n, "expected `key: value`"))?;
        let value = value.trim().trim_matches('\'').trim_matches('"');
        match indent {
            0 => {
                in_params = key == "params";
                match key {
                    "type" => kind = Some(value.to_string()),
                    "version" => version = Some(value.to_string()),
                    "params" if value.is_empty() || value == "{}" => {}
                    _ => return Err(at(n, &format!("unexpected top-level key `{key}`"))),
                }
            }
            2 if in_params && value.is_empty() => params.push((key.to_string(), None, false)),
            4 if in_params => {
                let Some(last) = params.last_mut() else {
                    return Err(at(n, "a field outside a parameter"));
                };
                match key {
                    "stored_value" => {
                        let v = value.parse::<f64>().map_err(|_| {
                            at(n, &format!("stored_value `{value}` is not a number"))
                        })?;
                        last.1 = Some(v);
                    }
                    "is_stored" => last.2 = value == "true" || value == "True",
                    "default_value" => {}
                    _ => return Err(at(n, &format!("unexpected field `{key}`"))),
                }
            }
            _ => return Err(at(n, "not a cflib persistent parameter file's layout")),
        }
    }
    if kind.as_deref() != Some("persistent_param_state") {
        return Err(bad(format!(
            "{}: not a cflib parameter file (type is not persistent_param_state)",
            path.display()
        )));
    }
    if version.as_deref() != Some("1") {
        return Err(bad(format!(
            "{}: unsupported version (expected '1')",
            path.display()
        )));
    }
    let mut out = Vec::new();
    for (name, value, stored) in params {
        let v =
            value.ok_or_else(|| bad(format!("{}: {name} has no stored_value", path.display())))?;
        let (group, param) = name.split_once('.').unwrap_or((&name, ""));
        if lookup(group, param).is_none() {
            return Err(bad(format!(
                "{}: {name} is not a parameter of the Crazyflie PID cascade",
                path.display()
            )));
        }
        if stored {
            out.push((name, v));
        }
    }
    Ok(out)
}
