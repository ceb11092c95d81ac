//! The figures of a tune output (PNG, through `report::plots`): the
//! responses (paper Figs. 6–11), the payload test (Fig. 12), the paper
//! convergence of every swarm and, with an ensemble, the held-out box plot.

use super::TuneRun;
use crate::config::Config;
use crate::kernel::flight::Status;
use crate::report::figures::response_figures;
use crate::report::plots::{box_plot, convergence_chart, decimate, line_chart, BoxGroup, Series};
use crate::sim::record::Recorded;
use crate::swarm::state::HistoryEntry;
use anyhow::Result;
use std::path::Path;

/// Writes every figure of `o` into `out/figures/` and the convergence data
/// they are drawn from into `out/data/`.
pub fn write(out: &Path, cfg: &Config, o: &TuneRun, swarms: &[Swarm]) -> Result<()> {
    let dir = &crate::fsutil::outdir::folder(out, crate::fsutil::outdir::FIGURES)?;
    let data = &crate::fsutil::outdir::folder(out, crate::fsutil::outdir::DATA)?;
    let named: Vec<(&str, &Recorded)> = o
        .flights
        .iter()
        .map(|f| (f.controller.name(), &f.flight))
        .collect();
    response_figures(dir, &named)?;
    for (delta, flights) in &o.payload {
        let mut series = vec![Series {
            name: "reference",
            points: decimate(
                flights[0]
                    .flight
                    .samples
                    .iter()
                    .map(|s| (s.t as f64, s.raw[2] as f64))
                    .collect(),
                3000,
            ),
            thin: true,
        }];
        for f in flights {
            series.push(Series {
                name: f.controller.name(),
                points: decimate(
                    f.flight
                        .samples
                        .iter()
                        .map(|s| (s.t as f64, s.state[2] as f64))
                        .collect(),
                    3000,
                ),
                thin: false,
            });
        }
        let pct = (delta * 100.0).round();
        line_chart(
            &dir.join(format!("payload_z_{pct}.png")),
            &format!("z with +{pct} % payload at {} s", cfg.payload.at),
            "t (s)",
            "z (m)",
            &series,
        )?;
    }
    for sw in swarms {
        convergence(dir, data, sw)?;
    }
    if let Some(r) = &o.robust {
        if !r.holdout.is_empty() {
            let costs: Vec<Vec<f64>> = r
                .holdout
                .iter()
                .map(|f| {
                    f.weighted
                        .iter()
                        .filter(|x| x.status != Status::Diverged)
                        .map(|x| x.cost as f64)
                        .collect()
                })
                .collect();
            let groups: Vec<BoxGroup> = r
                .holdout
                .iter()
                .zip(&costs)
                .map(|(f, c)| BoxGroup {
                    name: format!("{} ({} div.)", f.name, f.diverged()),
                    values: c,
                })
                .collect();
            box_plot(
                &dir.join("holdout_cost.png"),
                &format!(
                    "Held-out weighted ITAE ({} scenarios; diverged flights left out)",
                    r.holdout[0].weighted.len()
                ),
                "weighted ITAE",
                &groups,
            )?;
        }
    }
    Ok(())
}

/// One swarm of a run, as its convergence figure names it.
pub struct Swarm<'a> {
    /// `convergence{suffix}.png` / `.csv`: "" for the paper's swarm, then
    /// as its checkpoint (`_pid`, `_robust`, `_robust_anfis`).
    pub suffix: String,
    /// "scaling · PSO · nominal", "pid · CMA-ES · robust on 64 scenarios".
    pub label: String,
    pub history: &'a [HistoryEntry],
}

/// Every swarm `o` ran, in the order they flew.
pub fn swarms(o: &TuneRun) -> Vec<Swarm<'_>> {
    o.swarms
        .iter()
        .map(|s| Swarm {
            suffix: s.spec.suffix(),
            label: s.spec.label(),
            history: &s.state.history,
        })
        .collect()
}

/// `figures/convergence{suffix}.png`: the best cost so far and the median
/// (and mean) of the particles flown to the end, per iteration; and the
/// same numbers as `data/convergence{suffix}.csv`.
fn convergence(figures: &Path, data: &Path, sw: &Swarm) -> Result<()> {
    let h = sw.history;
    let pruned = h.iter().any(|e| e.pruned.is_some());
    let of = |f: &dyn Fn(&HistoryEntry) -> Option<f64>| -> Vec<(f64, f64)> {
        h.iter()
            .filter_map(|e| Some((e.iteration as f64 + 1.0, f(e)?)))
            .collect()
    };
    let flown = if pruned { ", flown to the end" } else { "" };
    let (median, mean) = (
        format!("median of the particles (not diverged{flown})"),
        "mean".to_string(),
    );
    let series = [
        Series {
            name: "best so far",
            points: of(&|e| Some(e.best_cost)),
            thin: false,
        },
        Series {
            name: &median,
            points: of(&|e| e.median_cost),
            thin: false,
        },
        Series {
            name: &mean,
            points: of(&|e| Some(e.mean_cost).filter(|m| *m > 0.0)),
            thin: true,
        },
    ];
    convergence_chart(
        &figures.join(format!("convergence{}.png", sw.suffix)),
        &format!("Convergence: {}", sw.label),
        "cost (weighted ITAE, log scale)",
        &series,
    )?;
    let num = |v: Option<f64>| v.map(|v| format!("{v:e}")).unwrap_or_default();
    let mut csv = String::from("iteration,best_cost,median_cost,mean_cost,diverged,pruned\n");
    for e in h {
        csv += &format!(
            "{},{},{},{},{},{}\n",
            e.iteration + 1,
            num(Some(e.best_cost)),
            num(e.median_cost),
            num(Some(e.mean_cost)),
            e.diverged,
            e.pruned.map(|p| p.to_string()).unwrap_or_default()
        );
    }
    crate::fsutil::write_atomic(
        &data.join(format!("convergence{}.csv", sw.suffix)),
        csv.as_bytes(),
    )
}
