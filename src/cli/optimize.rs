//! `quadtune optimize`: an optimiser on a standard test function (CPU, no
//! flight) — how a user sees the optimiser is right before trusting it with
//! a controller.

use super::output::out;
use crate::config::OptimizerKind;
use crate::error::{bad, bad_input};
use crate::swarm::cmaes::{Cmaes, CmaesSettings};
use crate::swarm::executor::Executor;
use crate::swarm::functions::TestFunction;
use crate::swarm::problem::BatchProblem;
use crate::swarm::pso::{Pso, PsoSettings};
use crate::swarm::solver::{Solver, Stop};
use crate::swarm::state::SolverState;
use anyhow::Result;
use serde::Serialize;

#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    #[arg(long, value_enum)]
    pub function: TestFunction,
    /// Dimensions.
    #[arg(long, default_value_t = 10)]
    pub dim: usize,
    #[arg(long, value_enum, default_value_t = OptimizerKind::Cmaes)]
    pub optimizer: OptimizerKind,
    /// Budget: evaluations at most (whole generations/iterations only).
    #[arg(long, default_value_t = 10_000)]
    pub evals: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop once the best value reaches this, and report the evaluations it took.
    #[arg(long, allow_negative_numbers = true)]
    pub target: Option<f64>,
    /// Stop once the best value has improved by no more than this over the
    /// last --tol-window iterations (pycma's tolfun, on the best so far).
    #[arg(long)]
    pub tol: Option<f64>,
    /// Iterations (PSO) or generations (CMA-ES) --tol looks back over.
    #[arg(long, default_value_t = 20)]
    pub tol_window: usize,
    /// Box per coordinate (default: the function's usual one).
    #[arg(long, allow_negative_numbers = true)]
    pub lower: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub upper: Option<f64>,
    /// CMA-ES: initial mean, the same for every coordinate (default: the box centre).
    #[arg(long, allow_negative_numbers = true)]
    pub x0: Option<f64>,
    /// CMA-ES: initial step size in the function's units (default 0.3 × the box width).
    #[arg(long)]
    pub sigma0: Option<f64>,
    /// CMA-ES: offspring per generation (default 4 + ⌊3 ln n⌋).
    #[arg(long, default_value_t = 0)]
    pub lambda: usize,
    /// CMA-ES: IPOP restarts (λ doubled each time).
    #[arg(long, default_value_t = 0)]
    pub restarts: usize,
    /// PSO: swarm size.
    #[arg(long, default_value_t = 40)]
    pub particles: usize,
    #[arg(long)]
    pub json: bool,
}

/// The function as a batch problem that counts evaluations and notes when
/// the target was first reached.
struct Counted {
    f: TestFunction,
    lo: Vec<f64>,
    hi: Vec<f64>,
    evals: usize,
    target: Option<f64>,
    evals_to_target: Option<usize>,
}

impl BatchProblem for Counted {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lo.clone(), self.hi.clone())
    }
    fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<Vec<f64>> {
        Ok(xs
            .iter()
            .map(|x| {
                self.evals += 1;
                let v = self.f.eval(x);
                if self.evals_to_target.is_none() && self.target.is_some_and(|t| v <= t) {
                    self.evals_to_target = Some(self.evals);
                }
                v
            })
            .collect())
    }
}

#[derive(Serialize)]
struct Report {
    function: TestFunction,
    dim: usize,
    optimizer: OptimizerKind,
    seed: u64,
    best_f: f64,
    evals: usize,
    evals_to_target: Option<usize>,
    target: Option<f64>,
    /// Why the run stopped: iterations, budget, target or tolerance.
    stop: Stop,
    best_x: Vec<f64>,
}

/// Runs `solver` through the executor: stops when the next batch would
/// not fit the budget, the target is reached, the best value stalls
/// (`--tol`), or its iterations are done.
fn run_budget<S: Solver>(
    solver: &S,
    p: &mut Counted,
    a: &OptimizeArgs,
) -> Result<(S::State, Stop)> {
    let mut exec = Executor::new(solver, p).budget(a.evals);
    if let Some(t) = a.target {
        exec = exec.target(t);
    }
    if let Some(tol) = a.tol {
        exec = exec.tolerance(tol, a.tol_window);
    }
    exec.run_to_stop(None)
}

pub fn run(a: OptimizeArgs) -> Result<()> {
    if a.dim == 0 || a.dim > 10_000 {
        return Err(bad(format!("--dim must be in 1..=10000, got {}", a.dim)));
    }
    let (dl, du) = a.function.default_bounds();
    let (lo, hi) = (a.lower.unwrap_or(dl), a.upper.unwrap_or(du));
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad(format!(
            "--lower ({lo}) must be below --upper ({hi}), both finite"
        )));
    }
    if let Some(t) = a.target.filter(|t| !t.is_finite()) {
        return Err(bad(format!("--target must be a finite number, got {t}")));
    }
    if let Some(t) = a.tol.filter(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(bad(format!("--tol must be a finite number ≥ 0, got {t}")));
    }
    if a.tol_window == 0 {
        return Err(bad("--tol-window must be at least 1".to_string()));
    }
    let mut p = Counted {
        f: a.function,
        lo: vec![lo; a.dim],
        hi: vec![hi; a.dim],
        evals: 0,
        target: a.target,
        evals_to_target: None,
    };
    let width = hi - lo;
    let batch = match a.optimizer {
        OptimizerKind::Cmaes if a.lambda > 0 => a.lambda,
        OptimizerKind::Cmaes => 4 + (3.0 * (a.dim as f64).ln()).floor() as usize,
        OptimizerKind::Pso => a.particles,
    };
    if a.evals < batch.max(1) {
        return Err(bad(format!(
            "--evals {} is less than one {} batch of {batch} evaluations",
            a.evals,
            a.optimizer.name()
        )));
    }
    let (best_f, best_x, stop) = match a.optimizer {
        OptimizerKind::Cmaes => {
            let settings = CmaesSettings {
                lambda: a.lambda,
                sigma0: a.sigma0.map_or(0.3, |s| s / width),
                x0: a.x0.map(|x| vec![(x - lo) / width]).unwrap_or_default(),
                iterations: a.evals.max(1),
                restarts: a.restarts,
                seed: a.seed,
                ..CmaesSettings::default()
            };
            let solver = Cmaes::new(settings).map_err(bad_input)?;
            let (st, stop) = run_budget(&solver, &mut p, &a)?;
            (st.best_cost(), st.best().to_vec(), stop)
        }
        OptimizerKind::Pso => {
            let settings = PsoSettings {
                particles: a.particles,
                iterations: (a.evals / a.particles.max(1)).max(1),
                seed: a.seed,
                ..PsoSettings::default()
            };
            settings.validate().map_err(bad_input)?;
            let solver = Pso::new(settings)?;
            let (st, stop) = run_budget(&solver, &mut p, &a)?;
            (st.best_cost(), st.best().to_vec(), stop)
        }
    };
    let r = Report {
        function: a.function,
        dim: a.dim,
        optimizer: a.optimizer,
        seed: a.seed,
        best_f,
        evals: p.evals,
        evals_to_target: p.evals_to_target,
        target: a.target,
        stop,
        best_x,
    };
    if a.json {
        out(&(crate::fsutil::canonical_json(&r)? + "\n"));
    } else {
        out(&format!(
            "{} {}-D, {}: best_f {:e} after {} evaluations{}; stopped because {}\n",
            clap::ValueEnum::to_possible_value(&r.function)
                .map(|v| v.get_name().to_string())
                .unwrap_or_default(),
            r.dim,
            r.optimizer.name(),
            r.best_f,
            r.evals,
            match (r.target, r.evals_to_target) {
                (Some(t), Some(e)) => format!("; target {t:e} reached after {e}"),
                (Some(t), None) => format!("; target {t:e} not reached"),
                _ => String::new(),
            },
            r.stop
        ));
    }
    Ok(())
}
