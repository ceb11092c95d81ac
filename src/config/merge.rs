//! A user's TOML (or JSON) over the embedded defaults: its shape checked
//! against theirs first (so a wrong type or length names the key), then
//! merged key by key.

use anyhow::{anyhow, bail, Result};

/// Arrays that are fixed-size vectors in the config structs.
const FIXED_ARRAYS: &[&str] = &[
    "ensemble.mass",
    "ensemble.inertia",
    "ensemble.thrust_coeff",
    "ensemble.drag_coeff",
    "ensemble.motor_tau",
    "ensemble.drag_translational",
    "ensemble.wind_speed",
    "ensemble.gust_amplitude",
    "ensemble.gust_length",
    "ensemble.gust_start",
    "ensemble.noise",
    "ensemble.payload",
    "ensemble.payload_at",
    "ensemble.step_x",
    "ensemble.step_y",
    "ensemble.step_z",
    "ensemble.step_psi",
    "ensemble.step_at",
    "ensemble.prefilter_tau",
    "truth.inertia_scale",
    "ensemble.motor_tau_scale",
    "wind.mean",
    "wind.gust_direction",
    "reference.initial",
    "reference.initial_attitude",
    "reference.initial_velocity",
    "reference.initial_body_rates",
];

/// Tables whose keys are the user's (each value a number): the loop rates
/// by loop name, which depend on the cascade.
/// PX4's parameters by name (checked against its catalogue), a table the
/// defaults leave out.
const OPEN_TABLES: &[&str] = &["controller.rates", "px4"];
/// Tables of open tables that the defaults leave out: the Crazyflie's
/// parameters by group and name (checked against its catalogue).
const OPEN_GROUPS: &[&str] = &["crazyflie"];

/// Checks a user's value against the default's shape, naming the field on a
/// mismatch: unknown keys, wrong types, wrong array lengths. Integers where the
/// default is a float are taken as floats (`mass = 1` means 1.0 kg).
pub(super) fn conform(default: &toml::Value, user: toml::Value, path: &str) -> Result<toml::Value> {
    use toml::Value as V;
    let name = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    let kind = |v: &V| match v {
        V::String(_) => "a string",
        V::Integer(_) => "a whole number",
        V::Float(_) => "a number",
        V::Boolean(_) => "a boolean",
        V::Datetime(_) => "a date",
        V::Array(_) => "an array",
        V::Table(_) => "a table",
    };
    let open = OPEN_TABLES.contains(&path)
        || OPEN_GROUPS
            .iter()
            .any(|g| path.strip_prefix(g).is_some_and(|r| r.starts_with('.')));
    Ok(match (default, user) {
        (V::Table(_), V::Table(u)) if OPEN_GROUPS.contains(&path) => {
            // Any key, each an open table.
            let mut out = toml::map::Map::new();
            for (k, v) in u {
                let v = conform(&V::Table(Default::default()), v, &name(&k))?;
                out.insert(k, v);
            }
            V::Table(out)
        }
        (V::Table(_), V::Table(u)) if open => {
            // Any key, each a number (a loop's rate, Hz).
            let mut out = toml::map::Map::new();
            for (k, v) in u {
                let v = conform(&V::Float(0.0), v, &name(&k))?;
                out.insert(k, v);
            }
            V::Table(out)
        }
        (V::Table(d), V::Table(u)) => {
            let mut out = toml::map::Map::new();
            let empty = V::Table(Default::default());
            for (k, v) in u {
                let dv = match d.get(&k) {
                    None if OPEN_GROUPS.contains(&name(&k).as_str())
                        || OPEN_TABLES.contains(&name(&k).as_str()) =>
                    {
                        Some(&empty)
                    }
                    dv => dv,
                };
                let Some(dv) = dv else {
                    let known: Vec<&str> = d.keys().map(|s| s.as_str()).collect();
                    bail!(
                        "unknown field `{}` (expected one of: {})",
                        name(&k),
                        known.join(", ")
                    );
                };
                let v = conform(dv, v, &name(&k))?;
                out.insert(k, v);
            }
            V::Table(out)
        }
        (V::Array(d), V::Array(u)) => {
            // Fixed-size vectors keep their length; lists take any length,
            // each element shaped like the default's first.
            if FIXED_ARRAYS.contains(&path) && d.len() != u.len() {
                bail!("{path} must have {} elements, got {}", d.len(), u.len());
            }
            let mut out = Vec::with_capacity(u.len());
            for (i, uv) in u.into_iter().enumerate() {
                let dv = if FIXED_ARRAYS.contains(&path) {
                    &d[i]
                } else {
                    d.first().unwrap_or(&uv)
                };
                let dv = dv.clone();
                out.push(conform(&dv, uv, &format!("{path}[{i}]"))?);
            }
            V::Array(out)
        }
        (V::Float(_), V::Integer(i)) => V::Float(i as f64),
        // Every integer in the config is a count or a seed.
        (V::Integer(_), V::Integer(i)) if i < 0 => {
            bail!("{path} must be a whole number ≥ 0, got {i}")
        }
        (V::Float(_), v @ V::Float(_)) | (V::Integer(_), v @ V::Integer(_)) => v,
        (V::Boolean(_), v @ V::Boolean(_)) | (V::String(_), v @ V::String(_)) => v,
        (d, u) => bail!("{path} must be {}, got {}", kind(d), kind(&u)),
    })
}

/// Deep-merges `over` into `base`: tables key by key, everything else replaced.
pub(super) fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

pub(super) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

pub(super) fn toml_error(origin: &str, text: &str, e: &toml::de::Error) -> anyhow::Error {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    match line {
        Some(l) => anyhow!("config {origin} line {l}: {}", one_line(e.message())),
        None => anyhow!("config {origin}: {}", one_line(e.message())),
    }
}
