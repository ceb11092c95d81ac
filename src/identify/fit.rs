//! The search (docs/identify.md, "Search and uncertainty"): CMA-ES (or
//! PSO) over the airframe space through a [`ReplayProblem`] — every
//! hypothesis of an iteration over every fitting window in one replay
//! batch — from the base airframe, so the fit is never worse than the
//! base; then a bootstrap: refits on the fitting windows drawn with
//! replacement (each a weight on its window's cost), each started from the
//! fit. The refits' spread is the uncertainty.

use super::space::{Hypothesis, IdSpace};
use super::track::Track;
use crate::backend::replay::{ReplayBatch, Replayer};
use crate::config::identify::IdOptimizer;
use crate::config::identify::IdentifyConfig;
use crate::kernel::replay::ReplayWindow;
use crate::swarm::cmaes::{Cmaes, CmaesSettings};
use crate::swarm::executor::Executor;
use crate::swarm::problem::BatchProblem;
use crate::swarm::pso::{Pso, PsoSettings};
use crate::swarm::state::SolverState;
use anyhow::Result;

/// The identification objective: the weighted mean of the windows' costs.
pub struct ReplayProblem<'a> {
    pub space: &'a IdSpace,
    pub track: &'a Track,
    pub windows: Vec<ReplayWindow>,
    /// One weight per window (its count in a bootstrap draw).
    pub weights: Vec<f64>,
    pub inv_scale: [f32; 3],
    pub replayer: &'a mut dyn Replayer,
    /// Replay steps flown so far.
    pub steps: u64,
    /// A box inside the space's (the bootstrap's, around the fit).
    pub inner: Option<(Vec<f64>, Vec<f64>)>,
}

impl ReplayProblem<'_> {
    /// Each point's cost on each window (point-major).
    pub fn window_costs(&mut self, points: &[Hypothesis]) -> Result<Vec<f32>> {
        let (params, hyps): (Vec<_>, Vec<_>) = points
            .iter()
            .map(|h| self.space.kernel(h, self.space.mass, self.inv_scale))
            .unzip();
        let batch = ReplayBatch {
            params: &params,
            hypotheses: &hyps,
            windows: &self.windows,
            samples: &self.track.samples,
        };
        self.steps += batch.steps();
        self.replayer.replay(&batch)
    }
}

impl BatchProblem for ReplayProblem<'_> {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        match &self.inner {
            Some(b) => b.clone(),
            None => (self.space.lo.clone(), self.space.hi.clone()),
        }
    }

    fn evaluate(&mut self, positions: &[Vec<f64>]) -> Result<Vec<f64>> {
        let points: Vec<Hypothesis> = positions.iter().map(|x| self.space.decode(x)).collect();
        let costs = self.window_costs(&points)?;
        let nw = self.windows.len();
        let total: f64 = self.weights.iter().sum();
        Ok((0..points.len())
            .map(|p| {
                let s: f64 = (0..nw)
                    .map(|w| self.weights[w] * costs[p * nw + w] as f64)
                    .sum();
                s / total
            })
            .collect())
    }

    fn steps_flown(&self) -> Option<u64> {
        Some(self.steps)
    }
}

/// One run of the configured optimiser on `problem` from `first`: PSO
/// with `first` as a particle, or CMA-ES with its mean there and σ₀ =
/// `sigma0` of each range. Returns the best point, its cost and the
/// evaluations.
pub fn search(
    problem: &mut ReplayProblem,
    cfg: &IdentifyConfig,
    iterations: usize,
    seed: u64,
    first: &[f64],
    sigma0: f64,
) -> Result<(Vec<f64>, f64, usize)> {
    if cfg.optimizer == IdOptimizer::Pso {
        let pso = Pso::new(PsoSettings {
            particles: cfg.particles,
            iterations,
            seed,
            first: Some(first.to_vec()),
            ..PsoSettings::default()
        })?;
        let st = Executor::new(&pso, problem).run(None)?;
        return Ok((st.best.clone(), st.best_cost, st.evaluations()));
    }
    let (lo, hi) = problem.bounds();
    let x0 = (0..lo.len())
        .map(|i| ((first[i] - lo[i]) / (hi[i] - lo[i])).clamp(0.0, 1.0))
        .collect();
    let cma = Cmaes::new(CmaesSettings {
        lambda: cfg.particles,
        sigma0,
        x0,
        iterations,
        seed,
        ..CmaesSettings::default()
    })?;
    let st = Executor::new(&cma, problem).run(None)?;
    // CMA-ES samples around its mean: the start is evaluated too, so the
    // fit is never worse than it.
    let start = problem.evaluate(&[first.to_vec()])?[0];
    if start <= st.best_cost {
        return Ok((first.to_vec(), start, st.evaluations + 1));
    }
    Ok((st.best.clone(), st.best_cost, st.evaluations + 1))
}

/// The fit and its bootstrap.
pub struct Fit {
    pub best: Vec<f64>,
    pub cost: f64,
    /// The refits' optima (empty without a bootstrap).
    pub refits: Vec<Vec<f64>>,
    pub evaluations: usize,
    pub steps: u64,
    pub optimizer: IdOptimizer,
}

pub fn fit(
    space: &IdSpace,
    track: &Track,
    windows: Vec<ReplayWindow>,
    cfg: &IdentifyConfig,
    replayer: &mut dyn Replayer,
) -> Result<Fit> {
    let n = windows.len();
    let mut problem = ReplayProblem {
        space,
        track,
        windows,
        weights: vec![1.0; n],
        inv_scale: [
            (1.0 / cfg.rate_scale) as f32,
            (1.0 / cfg.attitude_scale) as f32,
            (1.0 / cfg.velocity_scale) as f32,
        ],
        replayer,
        steps: 0,
        inner: None,
    };
    let (best, cost, mut evaluations) =
        search(&mut problem, cfg, cfg.iterations, cfg.seed, &space.x0, 0.3)?;
    let mut refits = Vec::new();
    // Refits search a quarter of each range either side of the fit: a
    // bootstrap optimum lies near the full data's, and a smaller box lets
    // a short swarm converge there.
    let (lo, hi): (Vec<f64>, Vec<f64>) = (0..best.len())
        .map(|i| {
            let half = 0.25 * (space.hi[i] - space.lo[i]);
            (
                (best[i] - half).max(space.lo[i]),
                (best[i] + half).min(space.hi[i]),
            )
        })
        .unzip();
    problem.inner = Some((lo, hi));
    for b in 0..cfg.bootstrap {
        let mut counts = vec![0.0; n];
        for k in 0..n {
            let u = crate::rng::uniform(cfg.seed, 0x1D_B007, b as u64, k as u64, 0);
            counts[((u * n as f64) as usize).min(n - 1)] += 1.0;
        }
        problem.weights = counts;
        let seed = cfg.seed.wrapping_add(1 + b as u64);
        let (x, _, e) = search(
            &mut problem,
            cfg,
            cfg.bootstrap_iterations,
            seed,
            &best,
            0.02,
        )?;
        evaluations += e;
        refits.push(x);
    }
    Ok(Fit {
        best,
        cost,
        refits,
        evaluations,
        steps: problem.steps,
        optimizer: cfg.optimizer,
    })
}
