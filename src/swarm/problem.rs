//! What a solver minimises.

use anyhow::Result;

/// A box-bounded problem whose whole population is evaluated in one call —
/// the seam where the CPU and GPU backends plug in.
pub trait BatchProblem {
    /// Lower and upper bound of every dimension.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// Costs of all `positions` (one per particle). Must be finite or +∞
    /// (never NaN); lower is better.
    fn evaluate(&mut self, positions: &[Vec<f64>]) -> Result<Vec<f64>>;
    /// Like [`Self::evaluate`], but point i may stop early once its cost is
    /// proven at or above `thresholds[i]` (its personal best, for the
    /// swarm: a strict `<` then cannot change anything): then
    /// [`Outcome::Pruned`] with the bound it reached. The default flies
    /// every point to the end.
    fn evaluate_bounded(
        &mut self,
        positions: &[Vec<f64>],
        _thresholds: &[f64],
    ) -> Result<Vec<Outcome>> {
        Ok(self
            .evaluate(positions)?
            .into_iter()
            .map(Outcome::Cost)
            .collect())
    }
    /// Whether [`Self::evaluate_bounded`] may prune (history then counts
    /// the pruned points).
    fn prunes(&self) -> bool {
        false
    }
    /// Hard-scenario mining before iteration `k` (≥ 1), given the best
    /// point so far: the indices of the problem's own pool scenarios to add
    /// to its objective, or `None` (no mining at `k`, or none configured).
    fn mine(&mut self, _k: usize, _best: &[f64]) -> Result<Option<Vec<usize>>> {
        Ok(None)
    }
    /// Makes the objective the one after `mined` (every mining so far, in
    /// order). The swarm calls it before every iteration, so a resumed
    /// swarm rebuilds the objective from its own state.
    fn set_mined(&mut self, _mined: &[Mined]) -> Result<()> {
        Ok(())
    }
    /// What the problem keeps between iterations to evaluate faster (e.g.
    /// which scenarios to fly first when pruning); it changes no cost. The
    /// swarm stores it in its state, so a resumed run continues with it.
    fn memo(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores [`Self::memo`] (ignored when it does not fit).
    fn set_memo(&mut self, _memo: &[f64]) {}
    /// Particle-steps flown so far, when the problem counts them and wants
    /// them in the history (an iteration's entry gets the difference).
    fn steps_flown(&self) -> Option<u64> {
        None
    }
    /// Whether a cost means the candidate failed (a diverged flight): failed
    /// candidates are counted apart and left out of the mean cost.
    fn is_failure(&self, _cost: f64) -> bool {
        false
    }
}

/// One hard-scenario mining: before iteration `iteration`, the problem's
/// pool scenarios `scenarios` joined its objective.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Mined {
    pub iteration: usize,
    pub scenarios: Vec<usize>,
}

/// One point's evaluation when it may be cut short.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Flown to the end: its cost.
    Cost(f64),
    /// Stopped once its cost was proven at least this (≥ its threshold):
    /// not a failure, and not a cost to average.
    Pruned(f64),
}

/// A plain function evaluated particle by particle (tests, benchmarks).
pub struct FnProblem<F: FnMut(&[f64]) -> f64> {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub f: F,
    pub evaluations: usize,
}

impl<F: FnMut(&[f64]) -> f64> FnProblem<F> {
    pub fn new(lo: Vec<f64>, hi: Vec<f64>, f: F) -> Self {
        FnProblem {
            lo,
            hi,
            f,
            evaluations: 0,
        }
    }
}

impl<F: FnMut(&[f64]) -> f64> BatchProblem for FnProblem<F> {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lo.clone(), self.hi.clone())
    }
    fn evaluate(&mut self, positions: &[Vec<f64>]) -> Result<Vec<f64>> {
        self.evaluations += positions.len();
        Ok(positions.iter().map(|x| (self.f)(x)).collect())
    }
}

/// Checks a problem's box: same non-zero dimension, finite, lo < hi.
pub fn checked_bounds(problem: &dyn BatchProblem) -> Result<(Vec<f64>, Vec<f64>)> {
    let (lo, hi) = problem.bounds();
    if lo.is_empty() || lo.len() != hi.len() {
        anyhow::bail!("bounds must have the same, non-zero number of dimensions");
    }
    for (d, (l, h)) in lo.iter().zip(&hi).enumerate() {
        if !(l.is_finite() && h.is_finite() && l < h) {
            anyhow::bail!("bound {d}: lo ({l}) must be below hi ({h}), both finite");
        }
    }
    Ok((lo, hi))
}
