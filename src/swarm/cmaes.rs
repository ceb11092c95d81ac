//! Hansen's (μ/μ_w, λ)-CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A
//! Tutorial", Table 1 defaults): weighted recombination of the best μ = ⌊λ/2⌋,
//! cumulative step-size adaptation, rank-one and rank-μ covariance updates
//! with the h_σ stall. Host arithmetic in f64; the covariance is decomposed
//! with nalgebra's symmetric eigensolver every generation.
//!
//! The search runs in the unit box: x = lo + (hi − lo)·T(y), where T is
//! pycma's `BoundTransform` (`BoxConstraintsLinQuadTransformation`) on
//! [0, 1] — the identity inside [a_l, 1 − a_u], quadratic in the margins
//! (a_l = min(½, (1 + |lb|)/20) = 0.05, a_u = 0.1), reflected and periodic
//! outside — so every evaluated point is inside the bounds while the
//! distribution stays unconstrained (the update uses y, the genotype).
//!
//! Randomness is counter-based like the swarm's: z_{k,d} of generation g is
//! a Box–Muller normal from `rng::uniform(seed, stream, g, k, d)`, so a run
//! is a pure function of its settings and resumes bit for bit.
//!
//! Optional IPOP restarts (Auger & Hansen 2005): when σ·max(√C_ii) falls
//! below `tol_x` or the best costs of the last 10 + ⌈30n/λ⌉ generations span
//! less than `tol_fun`, the search restarts from a random mean with λ doubled.

use super::problem::{checked_bounds, BatchProblem};
use super::solver::Solver;
use super::state::{check_costs, HistoryEntry, SolverState};
use crate::rng::uniform;
use anyhow::{bail, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// CMA-ES settings; [`CmaesSettings::validate`] checks every value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CmaesSettings {
    /// Offspring per generation λ (0 = the default 4 + ⌊3 ln n⌋).
    pub lambda: usize,
    /// Initial step size σ₀ as a fraction of each bound's width (default 0.3).
    pub sigma0: f64,
    /// Initial mean as fractions of the box, one per dimension or one for
    /// all (default empty: the centre).
    pub x0: Vec<f64>,
    /// Stop after this many generations in all (each one bulk evaluation).
    pub iterations: usize,
    /// IPOP restarts allowed (default 0).
    pub restarts: usize,
    /// Restart (or, with none left, keep going) when σ·max(√C_ii) < tol_x
    /// (unit-box units; default 1e-12).
    pub tol_x: f64,
    /// … or when recent best costs span less than this (default 1e-12).
    pub tol_fun: f64,
    /// Seeds every random number (default 2020).
    pub seed: u64,
}

impl Default for CmaesSettings {
    fn default() -> Self {
        CmaesSettings {
            lambda: 0,
            sigma0: 0.3,
            x0: Vec::new(),
            iterations: 100,
            restarts: 0,
            tol_x: 1e-12,
            tol_fun: 1e-12,
            seed: 2020,
        }
    }
}

impl CmaesSettings {
    pub fn validate(&self) -> Result<()> {
        if self.lambda == 1 {
            bail!("cmaes.lambda must be 0 (the default) or at least 2");
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0) {
            bail!(
                "cmaes.sigma0 must be a finite positive number, got {}",
                self.sigma0
            );
        }
        if let Some(v) = self.x0.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            bail!("cmaes.x0 values are fractions of the box in [0, 1], got {v}");
        }
        if self.iterations == 0 {
            bail!("cmaes.iterations must be at least 1");
        }
        for (n, v) in [("cmaes.tol_x", self.tol_x), ("cmaes.tol_fun", self.tol_fun)] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("{n} must be a finite number ≥ 0, got {v}");
            }
        }
        Ok(())
    }

    /// λ for dimension n.
    pub fn lambda_for(&self, n: usize) -> usize {
        if self.lambda > 0 {
            self.lambda
        } else {
            4 + (3.0 * (n as f64).ln()).floor() as usize
        }
    }
}

/// Everything needed to continue a run (the eigendecomposition is recomputed
/// from `c` each generation, so it is not stored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesState {
    /// Completed generations in all.
    pub iteration: usize,
    /// Generations since the last (re)start.
    pub generation: usize,
    /// Restarts done.
    pub restart: usize,
    /// Offspring per generation now (doubled by each IPOP restart).
    pub lambda: usize,
    /// Mean, unit-box genotype.
    pub mean: Vec<f64>,
    pub sigma: f64,
    /// Covariance, row-major n × n.
    pub c: Vec<f64>,
    pub pc: Vec<f64>,
    pub ps: Vec<f64>,
    /// Best cost of each generation since the restart (the tol_fun window).
    pub recent: Vec<f64>,
    /// Best point so far, in the problem's coordinates.
    pub best: Vec<f64>,
    #[serde(with = "crate::fsutil::nonfinite")]
    pub best_cost: f64,
    /// Points evaluated so far.
    pub evaluations: usize,
    pub history: Vec<HistoryEntry>,
}

impl SolverState for CmaesState {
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
        self.evaluations
    }
}

/// Random-stream tags.
const SAMPLE_U1: u64 = 11;
const SAMPLE_U2: u64 = 12;
const RESTART_MEAN: u64 = 13;

/// The solver; the box comes from the problem's bounds.
pub struct Cmaes {
    settings: CmaesSettings,
}

/// The strategy parameters of Hansen's Table 1 for (n, λ).
struct Strategy {
    mu: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
}

impl Strategy {
    fn new(n: usize, lambda: usize) -> Strategy {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Strategy {
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
        }
    }
}

/// pycma's `BoxConstraintsLinQuadTransformation` of one coordinate onto
/// [lb, ub]: identity inside [lb + al, ub − au], quadratic in the margins,
/// reflected and periodic outside.
pub fn bound_transform(x: f64, lb: f64, ub: f64) -> f64 {
    let al = ((ub - lb) / 2.0).min((1.0 + lb.abs()) / 20.0);
    let au = ((ub - lb) / 2.0).min((1.0 + ub.abs()) / 20.0);
    let mut x = x;
    if x < lb - 2.0 * al - (ub - lb) / 2.0 || x > ub + 2.0 * au + (ub - lb) / 2.0 {
        let r = 2.0 * (ub - lb + al + au);
        let s = lb - 2.0 * al - (ub - lb) / 2.0;
        x -= r * ((x - s) / r).floor();
    }
    if x > ub + au {
        x -= 2.0 * (x - ub - au);
    }
    if x < lb - al {
        x += 2.0 * (lb - al - x);
    }
    if x < lb + al {
        lb + (x - (lb - al)).powi(2) / 4.0 / al
    } else if x > ub - au {
        ub - (x - (ub + au)).powi(2) / 4.0 / au
    } else {
        x
    }
}

impl Cmaes {
    pub fn new(settings: CmaesSettings) -> Result<Cmaes> {
        settings.validate()?;
        Ok(Cmaes { settings })
    }

    /// A fresh distribution (start or IPOP restart) of dimension n.
    fn start(
        &self,
        n: usize,
        restart: usize,
        lambda: usize,
        st: Option<&CmaesState>,
    ) -> CmaesState {
        let s = &self.settings;
        let mean: Vec<f64> = if restart == 0 {
            (0..n)
                .map(|d| match s.x0.len() {
                    0 => 0.5,
                    1 => s.x0[0],
                    _ => s.x0[d],
                })
                .collect()
        } else {
            (0..n)
                .map(|d| uniform(s.seed, RESTART_MEAN, restart as u64, d as u64, 0))
                .collect()
        };
        let mut c = vec![0.0; n * n];
        for d in 0..n {
            c[d * n + d] = 1.0;
        }
        CmaesState {
            iteration: st.map_or(0, |p| p.iteration),
            generation: 0,
            restart,
            lambda,
            mean,
            sigma: s.sigma0,
            c,
            pc: vec![0.0; n],
            ps: vec![0.0; n],
            recent: Vec::new(),
            best: st.map_or_else(Vec::new, |p| p.best.clone()),
            best_cost: st.map_or(f64::INFINITY, |p| p.best_cost),
            evaluations: st.map_or(0, |p| p.evaluations),
            history: st.map_or_else(Vec::new, |p| p.history.clone()),
        }
    }

    /// A standard normal at counter (generation, offspring, dimension).
    fn normal(&self, g: usize, k: usize, d: usize) -> f64 {
        let s = self.settings.seed;
        let u1 = uniform(s, SAMPLE_U1, g as u64, k as u64, d as u64);
        let u2 = uniform(s, SAMPLE_U2, g as u64, k as u64, d as u64);
        (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

impl Solver for Cmaes {
    type State = CmaesState;
    type Settings = CmaesSettings;

    fn settings(&self) -> &CmaesSettings {
        &self.settings
    }

    fn init(&self, problem: &dyn BatchProblem) -> Result<CmaesState> {
        let (lo, _) = checked_bounds(problem)?;
        let n = lo.len();
        if self.settings.x0.len() > 1 && self.settings.x0.len() != n {
            bail!(
                "cmaes.x0 has {} values for {n} dimensions (give one, or one per dimension)",
                self.settings.x0.len()
            );
        }
        Ok(self.start(n, 0, self.settings.lambda_for(n), None))
    }

    /// One generation: sample λ offspring, evaluate them in one batch,
    /// recombine, adapt σ and C; restart (IPOP) when it has converged.
    fn step(&self, problem: &mut dyn BatchProblem, st: &mut CmaesState) -> Result<()> {
        let (lo, hi) = checked_bounds(problem)?;
        let n = lo.len();
        let lambda = st.lambda;
        let sp = Strategy::new(n, lambda);
        let c = DMatrix::from_row_slice(n, n, &st.c);
        let eig = c.clone().symmetric_eigen();
        let b = eig.eigenvectors;
        let d: DVector<f64> = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
        let mean = DVector::from_column_slice(&st.mean);
        // Offspring genotypes y_k = m + σ·B·D·z_k, in the unit box's coordinates.
        let g = st.iteration;
        let ys: Vec<DVector<f64>> = (0..lambda)
            .map(|k| {
                let z = DVector::from_fn(n, |i, _| self.normal(g, k, i));
                &b * d.component_mul(&z)
            })
            .collect();
        let genotypes: Vec<DVector<f64>> = ys.iter().map(|y| &mean + st.sigma * y).collect();
        let positions: Vec<Vec<f64>> = genotypes
            .iter()
            .map(|x| {
                (0..n)
                    .map(|i| {
                        (lo[i] + (hi[i] - lo[i]) * bound_transform(x[i], 0.0, 1.0))
                            .clamp(lo[i], hi[i])
                    })
                    .collect()
            })
            .collect();
        let steps_before = problem.steps_flown();
        let costs = problem.evaluate(&positions)?;
        check_costs(&costs, lambda)?;
        st.evaluations += lambda;
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
        if costs[order[0]] < st.best_cost {
            st.best_cost = costs[order[0]];
            st.best = positions[order[0]].clone();
        }
        let mut entry = HistoryEntry::of(st.iteration, st.best_cost, &costs, |c| {
            problem.is_failure(c)
        });
        entry.steps = steps_before.zip(problem.steps_flown()).map(|(a, b)| b - a);
        st.history.push(entry);

        // Recombination: the step of the mean, in units of σ.
        let mut y_w = DVector::zeros(n);
        for (i, &k) in order.iter().take(sp.mu).enumerate() {
            y_w += sp.weights[i] * &ys[k];
        }
        let new_mean = &mean + st.sigma * &y_w;
        // C^{-1/2}·y_w = B·D⁻¹·Bᵀ·y_w.
        let d_inv = d.map(|v| if v > 0.0 { 1.0 / v } else { 0.0 });
        let c_inv_sqrt_y = &b * d_inv.component_mul(&(b.transpose() * &y_w));
        let mut ps = DVector::from_column_slice(&st.ps);
        ps = (1.0 - sp.cs) * ps + (sp.cs * (2.0 - sp.cs) * sp.mueff).sqrt() * c_inv_sqrt_y;
        let gen = (st.generation + 1) as f64;
        let ps_norm = ps.norm();
        let h_sigma = ps_norm / (1.0 - (1.0 - sp.cs).powf(2.0 * gen)).sqrt() / sp.chi_n
            < 1.4 + 2.0 / (n as f64 + 1.0);
        let hs = if h_sigma { 1.0 } else { 0.0 };
        let mut pc = DVector::from_column_slice(&st.pc);
        pc = (1.0 - sp.cc) * pc + hs * (sp.cc * (2.0 - sp.cc) * sp.mueff).sqrt() * &y_w;
        let mut rank_mu = DMatrix::zeros(n, n);
        for (i, &k) in order.iter().take(sp.mu).enumerate() {
            rank_mu += sp.weights[i] * &ys[k] * ys[k].transpose();
        }
        let delta_h = (1.0 - hs) * sp.cc * (2.0 - sp.cc);
        let c_new = (1.0 - sp.c1 - sp.cmu) * &c
            + sp.c1 * (&pc * pc.transpose() + delta_h * &c)
            + sp.cmu * rank_mu;
        // Keep C exactly symmetric (the eigensolver reads one triangle).
        let c_new = (&c_new + c_new.transpose()) * 0.5;
        st.sigma *= ((sp.cs / sp.damps) * (ps_norm / sp.chi_n - 1.0)).exp();
        st.mean = new_mean.as_slice().to_vec();
        st.ps = ps.as_slice().to_vec();
        st.pc = pc.as_slice().to_vec();
        st.c = c_new.transpose().as_slice().to_vec();
        st.recent.push(costs[order[0]]);
        st.iteration += 1;
        st.generation += 1;

        // IPOP: restart with λ doubled once this run has converged.
        let window = 10 + (30.0 * n as f64 / lambda as f64).ceil() as usize;
        let spread = st.sigma * (0..n).map(|i| st.c[i * n + i].sqrt()).fold(0.0, f64::max);
        let recent = &st.recent[st.recent.len().saturating_sub(window)..];
        let flat = st.recent.len() >= window && {
            let (a, z) = recent
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), &v| {
                    (a.min(v), z.max(v))
                });
            z - a < self.settings.tol_fun
        };
        if (spread < self.settings.tol_x || flat || !st.sigma.is_finite())
            && st.restart < self.settings.restarts
        {
            *st = self.start(n, st.restart + 1, lambda * 2, Some(st));
        }
        Ok(())
    }

    fn done(&self, st: &CmaesState) -> bool {
        st.iteration >= self.settings.iterations
    }

    fn next_batch(&self, st: &CmaesState) -> usize {
        st.lambda
    }

    fn check_state(&self, problem: &dyn BatchProblem, s: &CmaesState) -> Result<()> {
        let n = checked_bounds(problem)?.0.len();
        let ok = s.mean.len() == n
            && s.pc.len() == n
            && s.ps.len() == n
            && s.c.len() == n * n
            && (s.best.is_empty() || s.best.len() == n)
            && s.iteration <= self.settings.iterations
            && s.history.len() == s.iteration
            && s.lambda >= 2
            && s.restart <= self.settings.restarts;
        if !ok {
            bail!("the CMA-ES state is inconsistent (wrong sizes or iteration count)");
        }
        Ok(())
    }
}
