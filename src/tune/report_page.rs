//! report.html of a tune output: table.md's tables and every figure of the
//! run, in one self-contained page (`report::html`).

use super::figures::Swarm;
use crate::config::Config;
use crate::report::html::{figure, page, Figure};
use anyhow::Result;
use std::path::Path;

/// The figures a tune writes before the convergence figures, in reading
/// order, with their captions; a file this run did not write (no ensemble,
/// no payload test) is left out.
const FIGURES: [(&str, &str); 8] = [
    (
        "response_x.png",
        "x response of the four controllers (paper Fig. 6)",
    ),
    ("response_y.png", "y response (Fig. 7)"),
    ("response_z.png", "z response (Fig. 8)"),
    ("response_phi.png", "φ response (Fig. 9)"),
    ("response_theta.png", "θ response (Fig. 10)"),
    ("response_psi.png", "ψ response (Fig. 11)"),
    ("payload_z_10.png", "z with a +10 % payload (Fig. 12)"),
    ("payload_z_15.png", "z with a +15 % payload (Fig. 12)"),
];

/// The held-out box plot, after the convergence figures.
const HOLDOUT: (&str, &str) = ("holdout_cost.png", "held-out weighted ITAE per controller");

/// The captioned figures of `out/figures/` present now: [`FIGURES`], one
/// convergence figure per swarm of `swarms`, then
/// [`HOLDOUT`].
pub fn figures(out: &Path, swarms: &[Swarm]) -> Result<Vec<Figure>> {
    let dir = out.join(crate::fsutil::outdir::FIGURES);
    let convergence = swarms.iter().map(|s| {
        (
            format!("convergence{}.png", s.suffix),
            format!("convergence of the swarm {}", s.label),
        )
    });
    FIGURES
        .iter()
        .map(|(f, c)| (f.to_string(), c.to_string()))
        .chain(convergence)
        .chain(std::iter::once((
            HOLDOUT.0.to_string(),
            HOLDOUT.1.to_string(),
        )))
        .filter(|(file, _)| dir.join(file).exists())
        .map(|(file, caption)| figure(&dir.join(&file), caption))
        .collect()
}

/// Writes `dir/report.html` from the run's table.md and figures.
pub fn write(dir: &Path, cfg: &Config, table_md: &str, swarms: &[Swarm]) -> Result<()> {
    let swarm = match cfg.tune.optimizer {
        crate::config::OptimizerKind::Pso => format!(
            "PSO, {} particles × {} iterations",
            cfg.pso.particles, cfg.pso.iterations
        ),
        other => other.name().to_string(),
    };
    let intro = format!(
        "quadtune {}: Housny et al. 2020 reproduced and extended — seed {}, {swarm}. \
         The numbers are results.json's; this page needs no network.",
        env!("CARGO_PKG_VERSION"),
        cfg.pso.seed,
    );
    let html = page("quadtune report", &intro, table_md, &figures(dir, swarms)?);
    crate::fsutil::write_atomic(&dir.join("report.html"), html.as_bytes())
}
