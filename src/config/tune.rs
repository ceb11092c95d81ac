//! `[tune]`: the tuning box, the scenarios every particle flies, the
//! optimiser and the search spaces, exact pruning.

use super::finite;
use super::space::{self, SpaceKind};
use super::OptimizerKind;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// One tuning scenario: a payload of relative mass `payload` added at `at` s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Relative mass added (0.15 = +15 %), dimensionless; > −1.
    pub payload: f64,
    /// Time it is added, s.
    pub at: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneConfig {
    /// Lower bound of every scaling gain Ge, Gd, Gu, dimensionless (default
    /// 0.1, the paper's).
    pub lower: f64,
    /// Upper bound (default 5, the paper's).
    pub upper: f64,
    /// Scenarios every particle flies; its cost is their `cost.aggregate`
    /// (default: the nominal flight only, as the paper).
    pub scenarios: Vec<ScenarioConfig>,
    /// Relative payloads of the test after tuning, added at `payload.at`
    /// (default 0.10 and 0.15, paper Fig. 12).
    pub payload_test: Vec<f64>,
    /// Which optimiser tunes (default `pso`, the paper's; `cmaes` reads `[cmaes]`).
    pub optimizer: OptimizerKind,
    /// The search spaces tuned (docs/design.md §12; default all three). `scaling` is
    /// the paper's (Table 6's PSO-ANFIS+I, the payload test, the robust
    /// swarm) and must be listed; `pid` and `anfis` are tuned after it with
    /// the same optimiser and budget and reported beside Table 6 as
    /// PSO-PID and PSO-ANFIS, beyond the paper.
    pub spaces: Vec<SpaceKind>,
    /// Exact pruning of the swarm's flights (default off; the robust
    /// preset's on): a particle stops flying once its cost is proven at or
    /// above its personal best, which changes nothing of the swarm — the
    /// same positions, bests and result, bit for bit, with fewer steps
    /// flown. `history` then counts the pruned particles and its mean and
    /// diverged count are over the particles flown to the end. CMA-ES is
    /// never pruned.
    pub prune: bool,
    /// With `prune`, the scenarios flown per round (default 8): after each
    /// round the particles proven out stop; fewer per round prunes sooner
    /// but fills the device less.
    pub prune_round: usize,
}

impl TuneConfig {
    /// A box with lower < upper, at least one scenario, masses that stay
    /// positive, the paper's space among the spaces, none twice.
    pub(super) fn validate(&self) -> Result<()> {
        let t = self;
        finite("tune.lower", t.lower)?;
        finite("tune.upper", t.upper)?;
        if t.lower >= t.upper {
            bail!(
                "tune.lower ({}) must be below tune.upper ({})",
                t.lower,
                t.upper
            );
        }
        if t.scenarios.is_empty() {
            bail!("tune.scenarios must list at least one scenario");
        }
        for (i, sc) in t.scenarios.iter().enumerate() {
            finite(&format!("tune.scenarios[{i}].payload"), sc.payload)?;
            finite(&format!("tune.scenarios[{i}].at"), sc.at)?;
            if sc.payload <= -1.0 {
                bail!(
                    "tune.scenarios[{i}].payload must be greater than -1, got {}",
                    sc.payload
                );
            }
        }
        for (i, d) in t.payload_test.iter().enumerate() {
            finite(&format!("tune.payload_test[{i}]"), *d)?;
            if *d <= -1.0 {
                bail!("tune.payload_test[{i}] must be greater than -1, got {d}");
            }
        }
        if !t.spaces.contains(&SpaceKind::Scaling) {
            bail!("tune.spaces must include \"scaling\": Table 6 and the payload test fly the paper's tuned scaling gains");
        }
        if space::has_duplicates(&t.spaces) {
            bail!("tune.spaces must not repeat a space");
        }
        if t.prune_round == 0 {
            bail!("tune.prune_round must be at least 1");
        }
        Ok(())
    }
}
