//! study.md and study_convergence.png from a study's runs.

use super::{HeldOut, OverSeeds, Study, StudyRun};
use crate::fsutil::{canonical_json, write_atomic};
use crate::report::plots::{band_chart, Band};
use anyhow::Result;
use std::path::Path;

fn cost_cell(v: f64) -> String {
    if v >= crate::kernel::params::PENALTY as f64 {
        "diverged".into()
    } else {
        format!("{v:.4}")
    }
}

/// study.md: one row per combination; with an ensemble, a second table
/// of each combination's held-out (and stress) flights.
pub fn markdown(s: &Study) -> String {
    let mut out = format!(
        "# quadtune study: search spaces × optimisers at equal budget (docs/design.md §12)\n\n\
         Every run: at most {} points × {} scenario(s){}; best weighted ITAE, median [q1, q3] over seeds (nearest rank). \
         Particle-steps: steps actually flown per run (median over seeds; diverged and pruned flights stop early).\n\n",
        s.budget_points,
        s.scenarios,
        if s.robust { " (ensemble training set), then flown on the held-out set" } else { "" }
    );
    out += "| controller | space | optimizer | dims | seeds | flights | particle-steps | best cost median | q1 | q3 | IQR |\n";
    out += "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for c in &s.combinations {
        let flights = c.runs.iter().map(|r| r.flights).max().unwrap_or(0);
        out += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.controller,
            c.space,
            c.optimizer.key(),
            c.dimensions,
            c.runs.len(),
            flights,
            format!("{:.3e}", c.steps_flown.median),
            cost_cell(c.best_cost.median),
            cost_cell(c.best_cost.q1),
            cost_cell(c.best_cost.q3),
            cost_cell(c.best_cost.iqr),
        );
    }
    if !s.robust {
        return out;
    }
    let scenarios = |f: fn(&StudyRun) -> Option<HeldOut>| {
        s.combinations
            .iter()
            .flat_map(|c| c.runs.iter().filter_map(f))
            .map(|h| h.scenarios)
            .max()
            .unwrap_or(0)
    };
    let (held, stress) = (scenarios(|r| r.holdout), scenarios(|r| r.stress));
    out += &format!(
        "\nEach run's best point on the {held} held-out scenarios{}: per seed its median and p90 cost \
         (nearest rank, a diverged flight costs its penalty), then median [q1, q3] over seeds; \
         diverged flights summed over seeds and per seed (median [min, max]).\n\n",
        if stress > 0 { format!(" and the {stress} stress cases") } else { String::new() }
    );
    out += "| controller | optimizer | held-out median | [q1, q3] | held-out p90 | [q1, q3] | diverged (all seeds) | per seed | stress diverged (all seeds) |\n";
    out += "|---|---|---|---|---|---|---|---|---|\n";
    for c in &s.combinations {
        let (Some(m), Some(p), Some(d), Some(ds)) = (
            c.holdout_median,
            c.holdout_p90,
            c.holdout_diverged,
            c.holdout_diverged_per_seed,
        ) else {
            continue;
        };
        let per: Vec<usize> = c
            .runs
            .iter()
            .filter_map(|r| r.holdout.map(|h| h.diverged))
            .collect();
        let (lo, hi) = (
            per.iter().min().copied().unwrap_or(0),
            per.iter().max().copied().unwrap_or(0),
        );
        out += &format!(
            "| {} | {} | {} | [{}, {}] | {} | [{}, {}] | {d} of {} | {} [{lo}, {hi}] | {} |\n",
            c.controller,
            c.optimizer.key(),
            cost_cell(m.median),
            cost_cell(m.q1),
            cost_cell(m.q3),
            cost_cell(p.median),
            cost_cell(p.q1),
            cost_cell(p.q3),
            held * per.len(),
            ds.median,
            c.stress_diverged
                .map(|n| format!("{n} of {}", stress * c.runs.len()))
                .unwrap_or_else(|| "–".into()),
        );
    }
    out
}

/// study.json, study.md and study_convergence.png (best cost so far against
/// flights: median and inter-quartile band over seeds per combination).
pub fn write(dir: &Path, s: &Study) -> Result<()> {
    write_atomic(&dir.join("study.json"), canonical_json(s)?.as_bytes())?;
    write_atomic(&dir.join("study.md"), markdown(s).as_bytes())?;
    let names: Vec<String> = s
        .combinations
        .iter()
        .map(|c| format!("{} ({})", c.space, c.optimizer.key()))
        .collect();
    let bands: Vec<Band> = s
        .combinations
        .iter()
        .zip(&names)
        .map(|(c, name)| {
            let iters = c
                .runs
                .iter()
                .map(|r| r.convergence.len())
                .min()
                .unwrap_or(0);
            let per = c.runs.first().map(|r| r.points_per_iteration).unwrap_or(0) * s.scenarios;
            Band {
                name,
                points: (0..iters)
                    .map(|i| {
                        let o = OverSeeds::of(c.runs.iter().map(|r| r.convergence[i]));
                        (((i + 1) * per) as f64, o.q1, o.median, o.q3)
                    })
                    .filter(|p| p.3 < crate::kernel::params::PENALTY as f64)
                    .collect(),
            }
        })
        .collect();
    band_chart(
        &dir.join("study_convergence.png"),
        "Best cost against flights: median and IQR over seeds",
        "flights",
        "best weighted ITAE",
        &bands,
    )
}
