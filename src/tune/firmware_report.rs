//! table.md and report.html of a firmware tune (docs/design.md §20–21):
//! the parameters each swarm changed against the airframe's defaults, by
//! their firmware names, then the nominal, held-out, paired and stress
//! numbers of results.json. Everything here is read from results.json's
//! values and the space's x0 (the config's defaults), so the page says
//! what the exported files hold.

use super::firmware::{FirmwareResults, FirmwareRun};
use super::summary::sci;
use crate::config::Config;
use crate::fsutil::write_atomic;
use crate::report::html::page;
use anyhow::Result;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// A value as the tables print it: f32's shortest round-trip text.
fn value(v: f32) -> String {
    format!("{v}")
}

/// The relative change from `from` to `to`, or "=" when the bits agree.
fn change(from: f32, to: f32) -> String {
    if from.to_bits() == to.to_bits() {
        "=".into()
    } else if from == 0.0 {
        "from 0".into()
    } else {
        format!("{:+.1} %", 100.0 * (to as f64 - from as f64) / from as f64)
    }
}

/// A markdown table's head row and rule.
fn head(cols: &[String]) -> String {
    format!("| {} |\n|{}\n", cols.join(" | "), "---|".repeat(cols.len()))
}

/// The diff table: one row per parameter a swarm tunes, its default
/// (the airframe's, as flown) and each swarm's value with its change.
fn diff(results: &FirmwareResults, defaults: &BTreeMap<String, f32>) -> String {
    let keys: Vec<&String> = results.swarms.keys().collect();
    let mut cols = vec!["parameter".to_string(), "default".to_string()];
    for k in &keys {
        cols.push(k.to_string());
        cols.push("change".into());
    }
    let mut s = head(&cols);
    for (name, d) in defaults {
        let _ = write!(s, "| {name} | {} |", value(*d));
        for k in &keys {
            match results.swarms[*k].firmware.get(name) {
                Some(v) => {
                    let _ = write!(s, " {} | {} |", value(*v), change(*d, *v));
                }
                None => s += " | |",
            }
        }
        s += "\n";
    }
    s
}

/// table.md of a firmware tune.
pub fn markdown(cfg: &Config, run: &FirmwareRun, results: &FirmwareResults) -> String {
    let space = &run.swarms[0].space;
    let defaults: BTreeMap<String, f32> = space.firmware_values(&space.x0()).into_iter().collect();
    let vehicle = results.airframe.as_deref().unwrap_or("the config's plant");
    let mut s = format!(
        "## The {} cascade on {vehicle}: tuned against its defaults\n\n\
         Space `{}` ({} dimensions), flights at the `{}` level. Each tuned value is \
         the f32 the kernel flew and `export` writes; the default is the airframe's \
         (its file's parameters over the firmware's). \"=\" marks a value left as it was.\n\n",
        results.cascade, results.space, results.dimensions, cfg.reference.level,
    );
    s += &diff(results, &defaults);
    s += "\n## Nominal flight\n\n| controller | cost |\n|---|---|\n";
    let _ = writeln!(s, "| defaults | {} |", sci(results.defaults_cost));
    for (k, r) in &results.swarms {
        let _ = writeln!(s, "| {k} | {} |", sci(r.best_cost));
    }
    if let Some(h) = &results.holdout {
        let n = h.values().next().map_or(0, |x| x.scenarios);
        let _ = write!(
            s,
            "\n## Held out ({n} drawn vehicles)\n\n\
             | controller | median | p90 | max | diverged | paired vs defaults (better / worse / equal) |\n\
             |---|---|---|---|---|---|\n"
        );
        for (k, x) in h {
            let paired = results
                .paired
                .as_ref()
                .and_then(|p| p.get(k))
                .map_or("—".to_string(), |p| {
                    format!("{} / {} / {}", p.better, p.worse, p.equal)
                });
            let _ = writeln!(
                s,
                "| {k} | {} | {} | {} | {} | {paired} |",
                sci(x.cost.median),
                sci(x.cost.p90),
                sci(x.cost.max),
                x.diverged
            );
        }
    }
    if let Some(st) = &results.stress {
        let names: Vec<&String> = st
            .values()
            .next()
            .map(|m| m.keys().collect())
            .unwrap_or_default();
        s += "\n## Stress cases\n\n";
        let cols: Vec<String> = std::iter::once("case".to_string())
            .chain(names.iter().map(|n| n.to_string()))
            .collect();
        s += &head(&cols);
        for (case, by) in st {
            let _ = write!(s, "| {case} |");
            for n in &names {
                let _ = write!(
                    s,
                    " {} |",
                    by.get(*n).map_or("—".into(), |c| sci(c.cost as f64))
                );
            }
            s += "\n";
        }
    }
    s
}

/// Writes table.md and report.html of a firmware tune into `dir`.
pub fn write(dir: &Path, cfg: &Config, run: &FirmwareRun, results: &FirmwareResults) -> Result<()> {
    let md = markdown(cfg, run, results);
    write_atomic(&dir.join("table.md"), md.as_bytes())?;
    let intro = format!(
        "quadtune {}: the {} cascade tuned — seed {}. The numbers are results.json's; \
         this page needs no network.",
        env!("CARGO_PKG_VERSION"),
        results.cascade,
        cfg.pso.seed,
    );
    let html = page("quadtune firmware report", &intro, &md, &[]);
    write_atomic(&dir.join("report.html"), html.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_is_relative_and_equal_bits_say_so() {
        assert_eq!(change(2.0, 3.0), "+50.0 %");
        assert_eq!(change(0.15, 0.15), "=");
        assert_eq!(change(0.0, 0.2), "from 0");
    }
}
