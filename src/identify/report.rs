//! `report.html`: the parameter table (identified, bootstrap spread, the
//! base airframe's value beside it), the fit per window (base and
//! identified, held-out windows marked), and predicted against logged
//! motion on held-out windows, under the identified and the base airframe.

use super::table::ParamRow;
use super::Identification;
use crate::kernel::replay::{replay_observed, VERTICAL_WINDOW};
use crate::report::html::{figure, page as html_page, Figure};
use crate::report::plots::{line_chart, Series};
use anyhow::Result;
use std::path::Path;

fn g(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1e4 {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

/// The predicted states of window `w` under the base (0) or identified (1) airframe.
fn trace(id: &Identification, w: usize, which: usize) -> Vec<(usize, [f32; 12])> {
    let s = &id.space;
    let (h, mass) = if which == 0 {
        (s.decode(&s.x0), s.airframe.mass)
    } else {
        (s.decode(&id.fit.best), s.mass)
    };
    let (fp, hyp) = s.kernel(&h, mass, id.inv_scale);
    let mut out = Vec::new();
    replay_observed(
        &fp,
        &hyp,
        &id.windows.list[w],
        &id.track.samples,
        |j, st| out.push((j, *st)),
    );
    out
}

fn chart(id: &Identification, w: usize, dir: &Path) -> Result<Figure> {
    let win = id.windows.list[w];
    let t = |j: usize| id.track.times[win.first as usize + j] - id.track.times[win.first as usize];
    let (channels, label): (&[(usize, &str)], &str) = if win.kind == VERTICAL_WINDOW {
        (&[(6, "vx"), (7, "vy"), (8, "vz")], "m/s")
    } else {
        (&[(9, "p"), (10, "q"), (11, "r")], "rad/s")
    };
    let base = trace(id, w, 0);
    let fit = trace(id, w, 1);
    let names: Vec<String> = channels
        .iter()
        .flat_map(|(_, n)| {
            [
                format!("{n} logged"),
                format!("{n} identified"),
                format!("{n} base"),
            ]
        })
        .collect();
    let mut series = Vec::new();
    for (k, (c, _)) in channels.iter().enumerate() {
        let logged = (0..win.len as usize)
            .map(|j| {
                (
                    t(j),
                    id.track.samples[win.first as usize + j].meas[*c] as f64,
                )
            })
            .collect();
        series.push(Series {
            name: &names[3 * k],
            points: logged,
            thin: true,
        });
        series.push(Series {
            name: &names[3 * k + 1],
            points: fit.iter().map(|(j, s)| (t(*j), s[*c] as f64)).collect(),
            thin: false,
        });
        series.push(Series {
            name: &names[3 * k + 2],
            points: base.iter().map(|(j, s)| (t(*j), s[*c] as f64)).collect(),
            thin: false,
        });
    }
    let kind = super::windows::Windows::kind_name(win.kind);
    let path = dir.join(format!("window_{w}.png"));
    let title = format!(
        "held-out {kind} window at {:.2} s",
        id.track.times[win.first as usize]
    );
    line_chart(
        &path,
        &title,
        "t from the window's start [s]",
        label,
        &series,
    )?;
    figure(
        &path,
        format!("{title}: logged (thin), identified, base airframe"),
    )
}

pub fn page(id: &Identification, rows: &[ParamRow]) -> Result<String> {
    let mut md = String::from("## Parameters\n\n| parameter | unit | base | identified | bootstrap σ | 5 % | 95 % |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        let o = |v: Option<f64>| v.map_or("given".into(), g);
        md += &format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.name,
            r.unit,
            g(r.base),
            g(r.identified),
            o(r.std),
            o(r.q05),
            o(r.q95)
        );
    }
    let held = (id.mean(&id.base_costs, true), id.mean(&id.fit_costs, true));
    let fitting = (
        id.mean(&id.base_costs, false),
        id.mean(&id.fit_costs, false),
    );
    md += &format!(
        "\n## Fit\n\n| windows | base airframe | identified | identified / base |\n|---|---|---|---|\n| fitting ({}) | {} | {} | {:.3} |\n| held out ({}) | {} | {} | {:.3} |\n",
        id.windows.indices(false).len(),
        g(fitting.0),
        g(fitting.1),
        fitting.1 / fitting.0,
        id.windows.indices(true).len(),
        g(held.0),
        g(held.1),
        held.1 / held.0
    );
    md += "\nThe cost of a window: the mean over its samples of the squared errors, each divided by its scale (`identify.rate_scale`, `attitude_scale`, `velocity_scale`).\n\n## Per window\n\n| # | kind | start [s] | held out | base | identified |\n|---|---|---|---|---|---|\n";
    for (i, w) in id.windows.list.iter().enumerate() {
        md += &format!(
            "| {i} | {} | {:.2} | {} | {} | {} |\n",
            super::windows::Windows::kind_name(w.kind),
            id.track.times[w.first as usize],
            if id.windows.held_out[i] { "yes" } else { "" },
            g(id.base_costs[i] as f64),
            g(id.fit_costs[i] as f64)
        );
    }
    md += &format!(
        "\n## Search\n\nPSO, {} evaluations ({} bootstrap refits), {} replay steps, {:.1} s on {}.\n",
        id.fit.evaluations,
        id.fit.refits.len(),
        id.fit.steps,
        id.wall_s,
        id.replayer
    );
    for n in &id.notes {
        md += &format!("\n- {n}");
    }
    md += "\n";
    let dir = std::env::temp_dir().join(format!("quadtune-identify-{}", std::process::id()));
    crate::fsutil::ensure_dir(&dir)?;
    let mut figures = Vec::new();
    let held_out = id.windows.indices(true);
    for kind in [crate::kernel::replay::ATTITUDE_WINDOW, VERTICAL_WINDOW] {
        if let Some(w) = held_out.iter().find(|i| id.windows.list[**i].kind == kind) {
            figures.push(chart(id, *w, &dir)?);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(html_page(
        &format!("quadtune identify: {}", id.space.airframe.name),
        &format!("Identified from {}.", id.origin),
        &md,
        &figures,
    ))
}
