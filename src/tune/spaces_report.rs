//! The spaces tuned beside the paper's (docs/design.md §12): beyond.json,
//! the tuned full ANFIS as .fis files, and table.md's "beyond the paper"
//! section, from the run's swarms of those spaces.

use super::summary::{tuned_gains, PayloadSummary, TunedGains};
use super::swarms::SwarmRun;
use super::ControllerFlight;
use crate::config::{Config, SpaceKind};
use crate::sim::metrics::StepMetrics;
use anyhow::Result;
use std::collections::BTreeMap;
use std::path::Path;

/// kp, ki, kd of one channel.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// One space's entry in beyond.json.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SpaceSummary {
    /// PSO-PID or PSO-ANFIS (the paper's naming, whatever the optimiser).
    pub controller: &'static str,
    pub optimizer: &'static str,
    pub dimensions: usize,
    #[serde(serialize_with = "crate::fsutil::nonfinite::serialize")]
    pub best_cost: f64,
    /// Points evaluated × scenarios, as the paper's swarm counts them.
    pub flights: usize,
    pub history: Vec<crate::swarm::state::HistoryEntry>,
    /// Channel → Table 6 metrics of the nominal flight.
    pub table: BTreeMap<&'static str, StepMetrics>,
    /// δ → payload test.
    pub payload: BTreeMap<String, PayloadSummary>,
    /// Channel → the gains flown (`pid`: tuned; `anfis`: ki tuned, kp and kd unused).
    pub pid: BTreeMap<&'static str, PidGains>,
    /// Family → tuned (Ge, Gd, Gu) (`anfis` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<BTreeMap<&'static str, TunedGains>>,
    /// The best point, in the space's coordinates.
    pub best: Vec<f64>,
    /// The same space tuned on the robust swarm's training scenarios (with
    /// `[ensemble]` on).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustSpaceSummary>,
}

/// A space's robust swarm in beyond.json.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobustSpaceSummary {
    pub scenarios: usize,
    pub aggregate: String,
    #[serde(serialize_with = "crate::fsutil::nonfinite::serialize")]
    pub best_cost: f64,
    pub flights: usize,
    pub history: Vec<crate::swarm::state::HistoryEntry>,
    pub pid: BTreeMap<&'static str, PidGains>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<BTreeMap<&'static str, TunedGains>>,
    pub best: Vec<f64>,
}

fn pid_map(pid: [[f64; 3]; 6]) -> BTreeMap<&'static str, PidGains> {
    crate::channels::CHANNELS
        .iter()
        .zip(pid)
        .map(|(ch, [kp, ki, kd])| (*ch, PidGains { kp, ki, kd }))
        .collect()
}

impl RobustSpaceSummary {
    pub fn of(cfg: &Config, r: &SwarmRun) -> RobustSpaceSummary {
        RobustSpaceSummary {
            scenarios: r.scenarios,
            aggregate: cfg.cost.aggregate.to_string(),
            best_cost: r.state.best_cost,
            flights: r.flights,
            history: r.state.history.clone(),
            pid: pid_map(r.space.pid_gains(&r.state.best)),
            gains: (r.space.kind == SpaceKind::Anfis).then(|| tuned_gains(&r.gains)),
            best: r.state.best.clone(),
        }
    }
}

impl SpaceSummary {
    /// A nominal swarm `r` of a space beside the paper's (its best flown),
    /// with the same space's robust swarm when one ran.
    pub fn of(cfg: &Config, r: &SwarmRun, robust: Option<&SwarmRun>) -> Result<SpaceSummary> {
        let Some(flown) = &r.flown else {
            anyhow::bail!("the {} swarm's best was not flown", r.spec.label());
        };
        let pid = r.space.pid_gains(&r.state.best);
        Ok(SpaceSummary {
            controller: r.spec.controller().name(),
            optimizer: r.spec.optimizer.key(),
            dimensions: r.space.dim(),
            best_cost: r.state.best_cost,
            flights: r.flights,
            history: r.state.history.clone(),
            table: flown.metrics.iter().cloned().collect(),
            payload: flown
                .payload
                .iter()
                .map(|(d, f)| (format!("{d}"), PayloadSummary::of(f, cfg.payload.at)))
                .collect(),
            pid: pid_map(pid),
            gains: (r.space.kind == SpaceKind::Anfis).then(|| tuned_gains(&r.gains)),
            best: r.state.best.clone(),
            robust: robust.map(|x| RobustSpaceSummary::of(cfg, x)),
        })
    }
}

/// Writes beyond.json and the tuned full ANFIS as MATLAB .fis files in
/// `controllers/` (`pso_anfis_{family}.fis`: Gu·A(Ge·e, Gd·ė), the scaling folded in, as
/// `tuned_{family}.fis` is for PSO-ANFIS+I); nothing without other spaces.
pub fn write(dir: &Path, cfg: &Config, runs: &[&SwarmRun], robust: &[&SwarmRun]) -> Result<()> {
    if runs.is_empty() {
        return Ok(());
    }
    let spaces: BTreeMap<&str, SpaceSummary> = runs
        .iter()
        .map(|r| {
            let rb = robust
                .iter()
                .find(|x| x.space.kind == r.space.kind)
                .copied();
            Ok((r.space.kind.key(), SpaceSummary::of(cfg, r, rb)?))
        })
        .collect::<Result<_>>()?;
    crate::fsutil::write_atomic(
        &dir.join("beyond.json"),
        crate::fsutil::canonical_json(&serde_json::json!({
            "note": "beyond the paper (docs/design.md §12): spaces tuned beside the paper's scaling gains, same optimiser, same flights",
            "spaces": spaces,
        }))?
        .as_bytes(),
    )?;
    for r in runs.iter().filter(|r| r.space.kind == SpaceKind::Anfis) {
        let controllers = crate::fsutil::outdir::folder(dir, crate::fsutil::outdir::CONTROLLERS)?;
        for (f, fis) in r.space.fis(&r.state.best).iter().enumerate() {
            let g = &r.gains[3 * f..3 * f + 3];
            let tuned = fis.scaled(&[g[0] as f64, g[1] as f64], g[2] as f64)?;
            let name = crate::channels::FAMILIES[f];
            crate::anfis::fis_file::save(
                &tuned,
                &controllers.join(format!("pso_anfis_{name}.fis")),
            )?;
        }
    }
    Ok(())
}

/// table.md's section: Table 6's PID and PSO-ANFIS+I beside the spaces tuned here.
pub fn markdown(runs: &[&SwarmRun], robust: &[&SwarmRun], paper: &[ControllerFlight]) -> String {
    if runs.is_empty() {
        return String::new();
    }
    let picked: Vec<(&str, &[(&'static str, StepMetrics)])> = paper
        .iter()
        .filter(|f| {
            // The PID the paper starts from and the controller it tunes.
            f.controller.flies() == crate::kernel::params::Mode::Pid
                || f.controller.entry().tuned_in == Some(SpaceKind::Scaling)
        })
        .map(|f| (f.controller.name(), f.metrics.as_slice()))
        .chain(runs.iter().filter_map(|r| {
            let flown = r.flown.as_ref()?;
            Some((r.spec.controller().name(), flown.metrics.as_slice()))
        }))
        .collect();
    let names: Vec<&str> = picked.iter().map(|p| p.0).collect();
    let mut s = String::from(
        "\n## Beyond the paper: Table 6 with PSO-PID and PSO-ANFIS (docs/design.md §12)\n\n\
         Same optimiser, same flights, same scenario as PSO-ANFIS+I; PSO-PID tunes the PID's kp, ki, kd per family, \
         PSO-ANFIS every MF and consequent of the four ANFIS with the scaling gains and ki (beyond.json).\n\n",
    );
    s += &crate::report::table::comparison_markdown(
        &names,
        &crate::channels::CHANNELS[..3],
        |k, ch| picked[k].1[ch].1,
    );
    s += "\n| controller | dimensions | best cost | flights |\n|---|---|---|---|\n";
    for r in runs {
        s += &format!(
            "| {} | {} | {:.6} | {} |\n",
            r.spec.controller().name(),
            r.space.dim(),
            r.state.best_cost,
            r.flights
        );
    }
    if !robust.is_empty() {
        s += "\nTuned robustly (the robust swarm's training scenarios and cost.aggregate; validated below):\n\n| controller | dimensions | scenarios | best robust cost | flights |\n|---|---|---|---|---|\n";
        for r in robust {
            s += &format!(
                "| {} | {} | {} | {} | {} |\n",
                r.spec.controller().name(),
                r.space.dim(),
                r.scenarios,
                super::summary::sci(r.state.best_cost),
                r.flights
            );
        }
    }
    s
}
