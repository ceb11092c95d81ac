//! quadtune's CSV flight-log schema (docs/identify.md, "CSV logs"): a
//! header row, then one row per time stamp. Columns, in any order:
//!
//! | column | unit | required |
//! |---|---|---|
//! | `t` | s | yes |
//! | `m1` … `m4` | the airframe's motor command (before battery compensation) | yes |
//! | `p`, `q`, `r` | rad/s, body FLU (the gyro) | yes |
//! | `qw`, `qx`, `qy`, `qz` | attitude quaternion, body FLU → earth z up | yes |
//! | `x`, `y`, `z` | m, earth, z up | yes |
//! | `vx`, `vy`, `vz` | m/s, earth, z up | yes |
//! | `ax`, `ay`, `az` | m/s², body (the accelerometer) | no (read, not fitted) |
//!
//! A quantity's cells may be empty on a row (it was not sampled then: each
//! quantity keeps its own rate), but all of a quantity's columns are
//! present or empty together. `nan` is a sample that failed, an error.

use super::{FlightLog, Stream};
use anyhow::{anyhow, bail, Context, Result};
use std::path::Path;

/// The quantities, their columns and the stream each fills.
const GROUPS: [(&str, &[&str]); 5] = [
    ("motors", &["m1", "m2", "m3", "m4"]),
    ("gyro", &["p", "q", "r"]),
    ("attitude", &["qw", "qx", "qy", "qz"]),
    ("position", &["x", "y", "z"]),
    ("velocity", &["vx", "vy", "vz"]),
];
const OPTIONAL: [&str; 3] = ["ax", "ay", "az"];

/// The largest CSV read, bytes.
pub const MAX_CSV_BYTES: u64 = 1 << 30;

pub fn read(path: &Path) -> Result<FlightLog> {
    let text = crate::fsutil::read_text(path, MAX_CSV_BYTES, "flight log")?;
    parse(&text, &path.display().to_string())
}

fn push<const N: usize>(s: &mut Stream<N>, t: f64, v: &[f64]) {
    s.t.push(t);
    s.v.push(std::array::from_fn(|i| v[i]));
}

/// Parses the schema's text.
pub fn parse(text: &str, origin: &str) -> Result<FlightLog> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| anyhow!("{origin}: an empty flight log"))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |n: &str| names.iter().position(|h| *h == n);
    let t_col = col("t").ok_or_else(|| anyhow!("{origin}: the flight log has no column t"))?;
    let mut groups = Vec::new();
    for (g, cols) in GROUPS {
        let idx: Vec<usize> = cols
            .iter()
            .map(|c| {
                col(c).ok_or_else(|| {
                    anyhow!(
                        "{origin}: the flight log has no column {c} (the {g} need {})",
                        cols.join(", ")
                    )
                })
            })
            .collect::<Result<_>>()?;
        groups.push((g, idx));
    }
    for n in &names {
        let known = *n == "t" || OPTIONAL.contains(n) || GROUPS.iter().any(|(_, c)| c.contains(n));
        if !known {
            bail!("{origin}: unknown column {n} (the schema: docs/identify.md)");
        }
    }
    let mut log = FlightLog {
        origin: origin.to_string(),
        motors: Stream::named("m1..m4"),
        gyro: Stream::named("p, q, r"),
        attitude: Stream::named("qw..qz"),
        position: Stream::named("x, y, z"),
        velocity: Stream::named("vx, vy, vz"),
        ..FlightLog::default()
    };
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            bail!(
                "{origin}: line {} has {} cells, the header {}",
                i + 1,
                cells.len(),
                names.len()
            );
        }
        let num = |c: usize| -> Result<Option<f64>> {
            let s = cells[c];
            if s.is_empty() {
                return Ok(None);
            }
            let v: f64 = s.parse().map_err(|_| {
                anyhow!(
                    "{origin}: line {}: column {} is not a number ({s})",
                    i + 1,
                    names[c]
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{origin}: line {}: column {} is {s} (a NaN or infinite sample)",
                    i + 1,
                    names[c]
                );
            }
            Ok(Some(v))
        };
        let t = num(t_col)?.ok_or_else(|| anyhow!("{origin}: line {} has no time t", i + 1))?;
        for (g, idx) in &groups {
            let vals: Vec<Option<f64>> = idx.iter().map(|c| num(*c)).collect::<Result<_>>()?;
            if vals.iter().all(Option::is_none) {
                continue;
            }
            let Some(v) = vals.iter().copied().collect::<Option<Vec<f64>>>() else {
                bail!(
                    "{origin}: line {}: the {g} columns are only partly filled",
                    i + 1
                );
            };
            match *g {
                "motors" => push(&mut log.motors, t, &v),
                "gyro" => push(&mut log.gyro, t, &v),
                "attitude" => push(&mut log.attitude, t, &v),
                "position" => push(&mut log.position, t, &v),
                _ => push(&mut log.velocity, t, &v),
            }
        }
    }
    Ok(log)
}

/// Writes a log in the schema, one row per time stamp of any stream.
pub fn write(log: &FlightLog, path: &Path) -> Result<()> {
    let mut rows: std::collections::BTreeMap<u64, Vec<String>> = Default::default();
    let header: Vec<&str> = std::iter::once("t")
        .chain(GROUPS.iter().flat_map(|(_, c)| c.iter().copied()))
        .collect();
    let mut put = |t: f64, at: usize, v: &[f64]| {
        let key = (t * 1e9).round() as u64;
        let row = rows.entry(key).or_insert_with(|| {
            let mut r = vec![String::new(); header.len()];
            r[0] = format!("{t}");
            r
        });
        for (k, x) in v.iter().enumerate() {
            row[at + k] = format!("{x}");
        }
    };
    for (t, v) in log.motors.t.iter().zip(&log.motors.v) {
        put(*t, 1, v);
    }
    for (t, v) in log.gyro.t.iter().zip(&log.gyro.v) {
        put(*t, 5, v);
    }
    for (t, v) in log.attitude.t.iter().zip(&log.attitude.v) {
        put(*t, 8, v);
    }
    for (t, v) in log.position.t.iter().zip(&log.position.v) {
        put(*t, 12, v);
    }
    for (t, v) in log.velocity.t.iter().zip(&log.velocity.v) {
        put(*t, 15, v);
    }
    let mut s = header.join(",") + "\n";
    for r in rows.values() {
        s += &r.join(",");
        s += "\n";
    }
    crate::fsutil::write_atomic(path, s.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
