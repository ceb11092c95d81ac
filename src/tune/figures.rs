//! The figures of a tune output (PNG, through `report::plots`): the
//! responses (paper Figs. 6–11), the payload test (Fig. 12), the paper
//! swarm's convergence and, with an ensemble, the held-out box plot.

use super::TuneRun;
use crate::config::Config;
use crate::kernel::flight::Status;
use crate::report::figures::response_figures;
use crate::report::plots::{box_plot, decimate, line_chart, BoxGroup, Series};
use crate::sim::record::Recorded;
use anyhow::Result;
use std::path::Path;

/// Writes every figure of `o` into `dir`.
pub fn write(dir: &Path, cfg: &Config, o: &TuneRun) -> Result<()> {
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
    let h = &o.state.history;
    let conv = vec![
        Series {
            name: "best",
            points: h
                .iter()
                .map(|e| (e.iteration as f64 + 1.0, e.best_cost))
                .collect(),
            thin: false,
        },
        Series {
            name: if h.iter().any(|e| e.pruned.is_some()) {
                "mean (non-diverged, flown to the end)"
            } else {
                "mean (non-diverged)"
            },
            points: h
                .iter()
                .map(|e| (e.iteration as f64 + 1.0, e.mean_cost))
                .collect(),
            thin: false,
        },
    ];
    line_chart(
        &dir.join("convergence.png"),
        match cfg.tune.optimizer {
            crate::config::OptimizerKind::Pso => "PSO convergence (the paper's swarm)",
            crate::config::OptimizerKind::Cmaes => "CMA-ES convergence (the paper's 12 gains)",
        },
        "iteration",
        "cost (weighted ITAE)",
        &conv,
    )?;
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
