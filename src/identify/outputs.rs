//! What `quadtune identify` writes (docs/identify.md, "Outputs"):
//! `airframe.toml` (the identified vehicle, usable as `--airframe`),
//! `ensemble.toml` (an `[ensemble]` block from the bootstrap's spread, and
//! the identified drag), `identify.json` and `report.html`. Everything is
//! computed before the first file is written, and each file is written
//! atomically: a failed run leaves no half-written output.

use super::table::ParamRow;
use super::Identification;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::Path;

/// The identified airframe file: the base overlay with its `[airframe]`
/// replaced by the identified numbers.
pub fn airframe_toml(id: &Identification, base_overlay: &str, origin: &str) -> Result<String> {
    let mut value: toml::Value =
        toml::from_str(base_overlay).context("the base airframe's TOML")?;
    let a = id.space.airframe_of(&id.space.decode(&id.fit.best));
    let table = value
        .as_table_mut()
        .context("the base airframe is not a table")?;
    table.insert("airframe".into(), toml::Value::try_from(&a)?);
    Ok(format!(
        "# Identified by quadtune identify from {} on the base airframe {origin}\n\
         # (identify.json and report.html beside this file say how well it fits).\n\
         # Mass: weighed (given). The firmware's view ([airframe.nominal]) keeps the\n\
         # base's numbers: what the firmware was set up with.\n\n{}",
        id.origin,
        toml::to_string(&value)?
    ))
}

/// A factor range around 1 from the refits' 5–95 % (never narrower than
/// ±2 %: a bootstrap of a few refits under-states the tails).
fn factor_range(row: &ParamRow) -> [f64; 2] {
    let x = row.identified;
    let (lo, hi) = match (row.q05, row.q95) {
        (Some(a), Some(b)) if x != 0.0 => (a / x, b / x),
        _ => (1.0, 1.0),
    };
    [lo.min(0.98), hi.max(1.02)]
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// The ensemble file: `[ensemble]` ranges on the identified airframe's
/// numbers, and `[plant]`'s drag (an airframe file has no drag key).
pub fn ensemble_toml(id: &Identification, rows: &[ParamRow]) -> String {
    let get = |n: &str| rows.iter().find(|r| r.name == n).expect("row");
    let thrust = rows
        .iter()
        .find(|r| r.name == "thrust_coeff" || r.name == "thrust_max")
        .expect("row");
    let jx = factor_range(get("Jx"));
    let jy = factor_range(get("Jy"));
    let inertia = [jx[0].min(jy[0]), jx[1].max(jy[1])];
    let tau = factor_range(get("tau_up"));
    let kappa = factor_range(get("yaw_moment"));
    let t = factor_range(thrust);
    let drag = get("drag_coeff_translational");
    let (dlo, dhi) = (
        drag.q05.unwrap_or(drag.identified),
        drag.q95.unwrap_or(drag.identified),
    );
    let r = |v: [f64; 2]| format!("[{}, {}]", round6(v[0]), round6(v[1]));
    format!(
        "# quadtune identify: the identified airframe's uncertainty, from a bootstrap of\n\
         # {} refits over the fitting windows (each range: the refits' 5–95 %, as a factor\n\
         # on the identified number, at least ±2 %). Use with\n\
         #   quadtune tune --airframe airframe.toml --config ensemble.toml --preset …-robust\n\
         # The mass is weighed, not identified: ±2 % here, the others' floor (widen it\n\
         # for a payload; without this key a preset's own mass range would apply).\n\n\
         [ensemble]\n\
         mass = [0.98, 1.02]\n\
         thrust_coeff = {}\n\
         inertia = {}\n\
         drag_coeff = {}\n\
         motor_tau_scale = {}\n\
         drag_translational = {}\n\n\
         [plant]\n\
         drag_coeff_translational = {}\n",
        id.fit.refits.len(),
        r(t),
        r(inertia),
        r(kappa),
        r(tau),
        r([round6(dlo.max(0.0)), round6(dhi.max(dlo.max(0.0)))]),
        round6(drag.identified)
    )
}

/// identify.json.
pub fn json(id: &Identification, rows: &[ParamRow]) -> serde_json::Value {
    let win: Vec<_> = id
        .windows
        .list
        .iter()
        .enumerate()
        .map(|(i, w)| {
            json!({
                "kind": super::windows::Windows::kind_name(w.kind),
                "t_start": id.track.times[w.first as usize],
                "seconds": (w.len - 1) as f64 * id.track.dt,
                "held_out": id.windows.held_out[i],
                "fold": id.windows.fold[i],
                "base_cost": id.base_costs[i],
                "identified_cost": id.fit_costs[i],
            })
        })
        .collect();
    let held = (id.mean(&id.base_costs, true), id.mean(&id.fit_costs, true));
    let fitting = (
        id.mean(&id.base_costs, false),
        id.mean(&id.fit_costs, false),
    );
    json!({
        "log": id.origin,
        "base_airframe": id.space.airframe.name,
        "notes": id.notes,
        "grid_hz": 1.0 / id.track.dt,
        "airborne_s": id.track.airborne_seconds(),
        "segments": id.track.segments.len(),
        "parameters": rows,
        "point": id.fit.best,
        "dimensions": super::space::DIMENSIONS.iter().map(|d| d.0).collect::<Vec<_>>(),
        "cost": {
            "fitting": {"base": fitting.0, "identified": fitting.1},
            "held_out": {"base": held.0, "identified": held.1, "ratio": held.1 / held.0},
        },
        "windows": win,
        "search": {
            "optimizer": id.fit.optimizer,
            "evaluations": id.fit.evaluations,
            "bootstrap_refits": id.fit.refits.len(),
            "replay_steps": id.fit.steps,
            "wall_s": id.wall_s,
            "replayer": id.replayer,
        },
        "not_flown_by_tune": ["delay", "gyro_bias_p", "gyro_bias_q", "gyro_bias_r"],
    })
}

/// Writes the four outputs into `out` (created), after building them all.
pub fn write(id: &Identification, out: &Path, base_overlay: &str, base_origin: &str) -> Result<()> {
    let rows = super::table::rows(id);
    let airframe = airframe_toml(id, base_overlay, base_origin)?;
    // The identified airframe must read back as one.
    let check: toml::Value = toml::from_str(&airframe)?;
    crate::config::airframe::parse(check.get("airframe").cloned().context("no [airframe]")?)?;
    let ensemble = ensemble_toml(id, &rows);
    let json = crate::fsutil::canonical_json(&json(id, &rows))?;
    let page = super::report::page(id, &rows)?;
    crate::fsutil::ensure_dir(out)?;
    crate::fsutil::write_atomic(&out.join("airframe.toml"), airframe.as_bytes())?;
    crate::fsutil::write_atomic(&out.join("ensemble.toml"), ensemble.as_bytes())?;
    crate::fsutil::write_atomic(&out.join("identify.json"), json.as_bytes())?;
    crate::fsutil::write_atomic(&out.join("report.html"), page.as_bytes())?;
    Ok(())
}
