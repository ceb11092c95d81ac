//! The state a solver carries from one iteration to the next, and what
//! observers read of it.

use serde::{Deserialize, Serialize};

/// What observers and reports read of any solver's state.
pub trait SolverState {
    /// Completed iterations (bulk evaluations).
    fn iteration(&self) -> usize;
    /// Best cost found so far (+∞ before the first evaluation).
    fn best_cost(&self) -> f64;
    /// Position of the best cost.
    fn best(&self) -> &[f64];
    /// One entry per completed iteration.
    fn history(&self) -> &[HistoryEntry];
    /// Points evaluated so far, over the whole run (resumed parts included).
    fn evaluations(&self) -> usize;
    /// Hard-scenario minings so far (none for most solvers).
    fn mined(&self) -> &[super::problem::Mined] {
        &[]
    }
}

/// One iteration's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryEntry {
    pub iteration: usize,
    /// Best cost found so far (+∞ is written as "inf").
    #[serde(with = "crate::fsutil::nonfinite")]
    pub best_cost: f64,
    /// Mean cost of this iteration's particles that did not fail (NaN-free;
    /// 0 if all failed); with pruning, of those flown to the end.
    #[serde(with = "crate::fsutil::nonfinite")]
    pub mean_cost: f64,
    /// Median cost of the same particles as `mean_cost` (absent if all
    /// failed, and in checkpoints written before it was kept). Kept in the
    /// checkpoint and drawn in the convergence figures; the paper's
    /// results.json leaves it out (its format is fixed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median_cost: Option<f64>,
    /// Particles whose cost counted as a failure (diverged flights); with
    /// pruning, of those flown to the end (a pruned particle that would have
    /// diverged later is not counted).
    pub diverged: usize,
    /// Particles pruned this iteration (`tune.prune`; absent when off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pruned: Option<usize>,
    /// Particle-steps flown this iteration, mining included, when the
    /// problem counts them ([`BatchProblem::steps_flown`]; absent otherwise).
    /// Kept in the state, so a resumed run's total is the whole run's.
    ///
    /// [`BatchProblem::steps_flown`]: super::problem::BatchProblem::steps_flown
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
}

impl HistoryEntry {
    /// The summary of one bulk evaluation: `best_cost` so far, the mean of
    /// the costs that are not failures (0 if all failed), the failures counted.
    pub fn of(
        iteration: usize,
        best_cost: f64,
        costs: &[f64],
        is_failure: impl Fn(f64) -> bool,
    ) -> HistoryEntry {
        let ok: Vec<f64> = costs.iter().cloned().filter(|c| !is_failure(*c)).collect();
        HistoryEntry {
            iteration,
            best_cost,
            // Summed in the particles' order (the paper's results.json has
            // these bits); the median sorts a copy.
            mean_cost: if ok.is_empty() {
                0.0
            } else {
                ok.iter().sum::<f64>() / ok.len() as f64
            },
            median_cost: median(ok.clone()),
            diverged: costs.len() - ok.len(),
            pruned: None,
            steps: None,
        }
    }
}

/// The median of `x` (the mean of the middle two for an even count); `None` when empty.
fn median(mut x: Vec<f64>) -> Option<f64> {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(x[n / 2]),
        _ => Some(0.5 * (x[n / 2 - 1] + x[n / 2])),
    }
}

/// Checks a bulk evaluation's costs: one per point, numbers or +∞ (never NaN or −∞).
pub fn check_costs(costs: &[f64], points: usize) -> anyhow::Result<()> {
    if costs.len() != points {
        anyhow::bail!(
            "the problem returned {} costs for {points} points",
            costs.len()
        );
    }
    if let Some(i) = costs
        .iter()
        .position(|c| c.is_nan() || *c == f64::NEG_INFINITY)
    {
        anyhow::bail!(
            "point {i} got cost {}: costs must be numbers or +∞",
            costs[i]
        );
    }
    Ok(())
}

/// Everything needed to continue a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsoState {
    /// Completed iterations (evaluations of the swarm).
    pub iteration: usize,
    pub positions: Vec<Vec<f64>>,
    pub velocities: Vec<Vec<f64>>,
    pub pbest: Vec<Vec<f64>>,
    #[serde(with = "costs_serde")]
    pub pbest_cost: Vec<f64>,
    pub best: Vec<f64>,
    #[serde(with = "cost_serde")]
    pub best_cost: f64,
    pub history: Vec<HistoryEntry>,
    /// Hard-scenario minings so far, in order (`[ensemble] mining`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mined: Vec<super::problem::Mined>,
    /// The problem's memo ([`super::problem::BatchProblem::memo`]: with
    /// pruning, each scenario's hardness), so a resumed run prunes alike.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub memo: Vec<f64>,
}

impl SolverState for PsoState {
    fn mined(&self) -> &[super::problem::Mined] {
        &self.mined
    }
    fn iteration(&self) -> usize {
        self.iteration
    }
    fn best_cost(&self) -> f64 {
        self.best_cost
    }
    fn best(&self) -> &[f64] {
        &self.best
    }
    fn history(&self) -> &[HistoryEntry] {
        &self.history
    }
    fn evaluations(&self) -> usize {
        self.iteration * self.positions.len()
    }
}

/// +∞ costs as JSON null (JSON has no infinity).
mod cost_serde {
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_some(v)
        } else {
            s.serialize_none()
        }
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

mod costs_serde {
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(
            v.iter()
                .map(|c| if c.is_finite() { Some(*c) } else { None }),
        )
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|c| c.unwrap_or(f64::INFINITY))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_history_median_is_of_the_particles_that_did_not_fail() {
        let fail = |c: f64| c.is_infinite();
        let h = HistoryEntry::of(3, 1.0, &[5.0, f64::INFINITY, 1.0, 9.0], fail);
        assert_eq!(
            (h.median_cost, h.diverged, h.mean_cost),
            (Some(5.0), 1, 5.0)
        );
        let h = HistoryEntry::of(0, 1.0, &[4.0, 1.0, 2.0, 8.0], fail);
        assert_eq!(h.median_cost, Some(3.0));
        let h = HistoryEntry::of(0, f64::INFINITY, &[f64::INFINITY; 3], fail);
        assert_eq!((h.median_cost, h.mean_cost, h.diverged), (None, 0.0, 3));
    }
}
