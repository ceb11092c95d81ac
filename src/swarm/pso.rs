//! The particle swarm (paper eq. 22): vᵢ ← w·vᵢ + c₁r₁(pᵢ − xᵢ) + c₂r₂(g − xᵢ),
//! xᵢ ← xᵢ + vᵢ, with every random number drawn from the counter-based
//! generator keyed by (seed, iteration, particle, dimension), so a run is the
//! same on any backend and thread count and resumes bit for bit.
//!
//! Defaults: SPSO-2011's constants w = 1/(2 ln 2) ≈ 0.7213 and
//! c₁ = c₂ = ½ + ln 2 ≈ 1.1931 (Clerc 2011), initial velocities
//! U(lo − x, hi − x), global-best topology, positions clamped to the box
//! (velocity zeroed there), velocities clamped to half the range.

use super::problem::{checked_bounds, BatchProblem, Mined, Outcome};
use super::solver::Solver;
use super::state::{check_costs, HistoryEntry, PsoState};
use crate::rng::uniform;
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Topology {
    /// Every particle follows the swarm's best.
    Global,
    /// Each particle follows the best of itself and its two ring neighbours.
    Ring,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Stop at the bound; the velocity component is zeroed.
    Clamp,
    /// Mirror back into the box; the velocity component changes sign.
    Reflect,
}

/// Swarm settings; [`PsoSettings::validate`] checks every value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PsoSettings {
    /// Swarm size (default 500, the paper's).
    pub particles: usize,
    /// Evaluations of the swarm (the paper's n_iter; default 5).
    pub iterations: usize,
    /// Inertia w at the first and the last move, dimensionless (linear
    /// schedule; equal = constant; default 1/(2 ln 2) ≈ 0.7213, SPSO-2011).
    pub inertia_start: f64,
    pub inertia_end: f64,
    /// Cognitive and social acceleration c₁, c₂, dimensionless (default
    /// ½ + ln 2 ≈ 1.1931, SPSO-2011).
    pub c1: f64,
    pub c2: f64,
    /// Whom a particle follows (default global best).
    pub topology: Topology,
    /// |v_d| ≤ this × (hi_d − lo_d), dimensionless; 0 disables the clamp
    /// (default 0.5).
    pub velocity_clamp: f64,
    /// What a particle does at the box (default clamp).
    pub boundary: Boundary,
    /// Seeds every random number of the run (default 2020).
    pub seed: u64,
    /// Where the first particle starts instead of a random position (its
    /// velocity is still drawn): a firmware space's defaults, so the swarm
    /// never ends worse than them. Not a config key: set by the search.
    #[serde(skip)]
    pub first: Option<Vec<f64>>,
}

impl Default for PsoSettings {
    fn default() -> Self {
        let w = 1.0 / (2.0 * std::f64::consts::LN_2);
        let c = 0.5 + std::f64::consts::LN_2;
        PsoSettings {
            particles: 500,
            iterations: 5,
            inertia_start: w,
            inertia_end: w,
            c1: c,
            c2: c,
            topology: Topology::Global,
            velocity_clamp: 0.5,
            boundary: Boundary::Clamp,
            seed: 2020,
            first: None,
        }
    }
}

impl PsoSettings {
    pub fn validate(&self) -> Result<()> {
        if self.particles == 0 {
            bail!("pso.particles must be at least 1");
        }
        if self.topology == Topology::Ring && self.particles < 3 {
            bail!(
                "pso.topology ring needs at least 3 particles, got {}",
                self.particles
            );
        }
        if self.iterations == 0 {
            bail!("pso.iterations must be at least 1");
        }
        for (n, v) in [
            ("pso.inertia_start", self.inertia_start),
            ("pso.inertia_end", self.inertia_end),
            ("pso.c1", self.c1),
            ("pso.c2", self.c2),
            ("pso.velocity_clamp", self.velocity_clamp),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                bail!("{n} must be a finite number ≥ 0, got {v}");
            }
        }
        Ok(())
    }

    fn inertia(&self, k: usize) -> f64 {
        if self.iterations <= 2 {
            return self.inertia_start;
        }
        let f = k as f64 / (self.iterations - 2) as f64;
        self.inertia_start + (self.inertia_end - self.inertia_start) * f
    }
}

/// Random-stream tags.
const INIT_X: u64 = 1;
const INIT_V: u64 = 2;
const R1: u64 = 3;
const R2: u64 = 4;

/// The particle swarm solver; the box comes from the problem's bounds.
pub struct Pso {
    settings: PsoSettings,
}

impl Pso {
    /// A solver with validated settings.
    pub fn new(settings: PsoSettings) -> Result<Pso> {
        settings.validate()?;
        Ok(Pso { settings })
    }

    fn clamp_v(&self, lo: f64, hi: f64, v: f64) -> f64 {
        if self.settings.velocity_clamp > 0.0 {
            let m = self.settings.velocity_clamp * (hi - lo);
            v.clamp(-m, m)
        } else {
            v
        }
    }

    fn social(&self, st: &PsoState, i: usize) -> Vec<f64> {
        match self.settings.topology {
            Topology::Global => st.best.clone(),
            Topology::Ring => {
                let n = st.pbest.len();
                let cand = [(i + n - 1) % n, i, (i + 1) % n];
                let b = cand.iter().cloned().fold(i, |b, j| {
                    if st.pbest_cost[j] < st.pbest_cost[b] {
                        j
                    } else {
                        b
                    }
                });
                st.pbest[b].clone()
            }
        }
    }

    fn move_swarm(&self, st: &mut PsoState, k: usize, lo: &[f64], hi: &[f64]) {
        let s = &self.settings;
        let w = s.inertia(k);
        for i in 0..st.positions.len() {
            let g = self.social(st, i);
            for d in 0..lo.len() {
                let r1 = uniform(s.seed, R1, k as u64, i as u64, d as u64);
                let r2 = uniform(s.seed, R2, k as u64, i as u64, d as u64);
                let x = st.positions[i][d];
                let v = w * st.velocities[i][d]
                    + s.c1 * r1 * (st.pbest[i][d] - x)
                    + s.c2 * r2 * (g[d] - x);
                let mut v = self.clamp_v(lo[d], hi[d], v);
                let mut x = x + v;
                let (lo, hi) = (lo[d], hi[d]);
                match s.boundary {
                    Boundary::Clamp => {
                        if x < lo || x > hi {
                            x = x.clamp(lo, hi);
                            v = 0.0;
                        }
                    }
                    Boundary::Reflect => {
                        if x < lo {
                            x = (2.0 * lo - x).min(hi);
                            v = -v;
                        } else if x > hi {
                            x = (2.0 * hi - x).max(lo);
                            v = -v;
                        }
                    }
                }
                st.positions[i][d] = x;
                st.velocities[i][d] = v;
            }
        }
    }
}

/// The objective changed (mining): every personal best flown again on the
/// new one, in one batch, and the global best taken among them (the first
/// on ties), so the swarm compares costs of one objective.
fn rescore(problem: &mut dyn BatchProblem, st: &mut PsoState) -> Result<()> {
    let costs = problem.evaluate(&st.pbest)?;
    check_costs(&costs, st.pbest.len())?;
    let mut best = 0;
    for (i, &c) in costs.iter().enumerate() {
        if c < costs[best] {
            best = i;
        }
    }
    st.best_cost = costs[best];
    st.best = st.pbest[best].clone();
    st.pbest_cost = costs;
    Ok(())
}

impl Solver for Pso {
    type State = PsoState;
    type Settings = PsoSettings;

    fn settings(&self) -> &PsoSettings {
        &self.settings
    }

    /// The random initial swarm: positions uniform in the box, velocities
    /// U(lo − x, hi − x), clamped.
    fn init(&self, problem: &dyn BatchProblem) -> Result<PsoState> {
        let (lo, hi) = checked_bounds(problem)?;
        let s = &self.settings;
        let mut positions = Vec::with_capacity(s.particles);
        let mut velocities = Vec::with_capacity(s.particles);
        for i in 0..s.particles {
            let x: Vec<f64> = (0..lo.len())
                .map(|d| lo[d] + uniform(s.seed, INIT_X, 0, i as u64, d as u64) * (hi[d] - lo[d]))
                .collect();
            let v: Vec<f64> = (0..lo.len())
                .map(|d| {
                    let (a, b) = (lo[d] - x[d], hi[d] - x[d]);
                    self.clamp_v(
                        lo[d],
                        hi[d],
                        a + uniform(s.seed, INIT_V, 0, i as u64, d as u64) * (b - a),
                    )
                })
                .collect();
            let x = match (&s.first, i) {
                (Some(first), 0) => first.clone(),
                _ => x,
            };
            positions.push(x);
            velocities.push(v);
        }
        Ok(PsoState {
            iteration: 0,
            pbest: positions.clone(),
            pbest_cost: vec![f64::INFINITY; s.particles],
            best: positions[0].clone(),
            best_cost: f64::INFINITY,
            positions,
            velocities,
            history: Vec::new(),
            mined: Vec::new(),
            memo: Vec::new(),
        })
    }

    /// One iteration: evaluate the swarm in one batch, update the bests, move.
    fn step(&self, problem: &mut dyn BatchProblem, st: &mut PsoState) -> Result<()> {
        let (lo, hi) = checked_bounds(problem)?;
        let steps_before = problem.steps_flown();
        problem.set_mined(&st.mined)?;
        problem.set_memo(&st.memo);
        if st.iteration > 0 {
            if let Some(add) = problem.mine(st.iteration, &st.best)? {
                st.mined.push(Mined {
                    iteration: st.iteration,
                    scenarios: add,
                });
                problem.set_mined(&st.mined)?;
                rescore(problem, st)?;
            }
        }
        // A point whose cost is proven at or above its personal best changes
        // nothing below (strict `<`; the global best is at most every
        // personal best; moves read only the bests): it may stop early.
        let outcomes = problem.evaluate_bounded(&st.positions, &st.pbest_cost)?;
        if outcomes.len() != st.positions.len() {
            bail!(
                "the problem returned {} outcomes for {} points",
                outcomes.len(),
                st.positions.len()
            );
        }
        let mut costs = Vec::with_capacity(outcomes.len());
        let mut pruned = 0;
        for (i, o) in outcomes.iter().enumerate() {
            match *o {
                Outcome::Cost(c) => costs.push((i, c)),
                Outcome::Pruned(bound) if bound >= st.pbest_cost[i] => pruned += 1,
                Outcome::Pruned(bound) => bail!(
                    "point {i} was pruned at {bound}, below its personal best {}",
                    st.pbest_cost[i]
                ),
            }
        }
        let flown: Vec<f64> = costs.iter().map(|&(_, c)| c).collect();
        check_costs(&flown, flown.len())?;
        for &(i, c) in &costs {
            if c < st.pbest_cost[i] {
                st.pbest_cost[i] = c;
                st.pbest[i] = st.positions[i].clone();
            }
            if c < st.best_cost {
                st.best_cost = c;
                st.best = st.positions[i].clone();
            }
        }
        let mut entry = HistoryEntry::of(st.iteration, st.best_cost, &flown, |c| {
            problem.is_failure(c)
        });
        entry.pruned = problem.prunes().then_some(pruned);
        entry.steps = steps_before.zip(problem.steps_flown()).map(|(a, b)| b - a);
        st.history.push(entry);
        st.memo = problem.memo();
        let k = st.iteration;
        st.iteration += 1;
        if st.iteration < self.settings.iterations {
            self.move_swarm(st, k, &lo, &hi);
        }
        Ok(())
    }

    fn done(&self, st: &PsoState) -> bool {
        st.iteration >= self.settings.iterations
    }

    fn next_batch(&self, _st: &PsoState) -> usize {
        self.settings.particles
    }

    fn check_state(&self, problem: &dyn BatchProblem, s: &PsoState) -> Result<()> {
        let dim = checked_bounds(problem)?.0.len();
        let n = self.settings.particles;
        let shape_ok = s.positions.len() == n
            && s.velocities.len() == n
            && s.pbest.len() == n
            && s.pbest_cost.len() == n
            && s.best.len() == dim
            && s.positions
                .iter()
                .chain(&s.velocities)
                .chain(&s.pbest)
                .all(|v| v.len() == dim)
            && s.iteration <= self.settings.iterations
            && s.history.len() == s.iteration;
        if !shape_ok {
            bail!("the swarm state is inconsistent (wrong sizes or iteration count)");
        }
        Ok(())
    }
}
