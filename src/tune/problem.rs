//! The tuning problem: a point of the search space (the paper's: 12 scaling
//! gains of ANFIS+I; or a PID, or whole ANFIS, see [`super::space`]) → every
//! scenario flown with its controller → the scenarios' costs aggregated
//! (`cost.aggregate`). One backend call per swarm evaluation.

pub use super::aggregate::aggregate;
use super::prune::{self, Known};
use super::space::Space;
use crate::backend::{Backend, Batch, FlightResult};
use crate::config::{Aggregate, Config};
use crate::controllers::{flight_params, Controller, Families};
use crate::ensemble::Scenario;
use crate::kernel::params::{FlightParams, PENALTY};
use crate::swarm::problem::{BatchProblem, Outcome};
use anyhow::{bail, Result};

/// Dimensions of the paper's search: (Ge, Gd, Gu) × 4 families.
pub const DIMENSIONS: usize = crate::channels::SCALING_GAINS;

pub struct TuneProblem<'a> {
    pub scenarios: Vec<FlightParams>,
    pub aggregate: Aggregate,
    pub space: Space,
    pub backend: &'a mut dyn Backend,
    /// Flights flown so far.
    pub evaluations: usize,
    /// Particle-steps actually flown so far (diverged and pruned flights
    /// stop early).
    pub steps_flown: u64,
    /// Exact pruning (`tune.prune`): scenarios per round, or `None` (off).
    pub prune_round: Option<usize>,
    /// Points pruned so far.
    pub pruned: usize,
    /// A counter the particle-steps flown are also added to (shared by a
    /// run's swarms: [`super::RunOptions::flown`]).
    pub flown: Option<std::sync::Arc<std::sync::atomic::AtomicU64>>,
    /// Hard-scenario mining (`[ensemble] mining`), for the robust swarms.
    pub mining: Option<Mining>,
    /// With pruning: per scenario, how costly its last flights were; the
    /// rounds fly the hardest first. Kept in the swarm's state
    /// ([`BatchProblem::memo`]) so a resumed run prunes as the whole run.
    pub hardness: Vec<f64>,
    /// Whether the swarm's history records the particle-steps of each
    /// iteration (on with pruning, where they are the measure of the work
    /// saved, and in the study; off in the paper's default run, whose
    /// results.json keeps its fields).
    pub record_steps: bool,
}

/// A robust swarm's mining pool and what it has added so far.
pub struct Mining {
    pub settings: crate::config::ensemble::MiningConfig,
    /// The pool's flight constants (for the swarm's controller), by pool index.
    pub pool: Vec<FlightParams>,
    /// The drawn training set's flight constants (never leave).
    pub base: Vec<FlightParams>,
    /// Every pool index mined so far, in order.
    pub mined: Vec<usize>,
    /// The flights of the points last flown to the end, by the points'
    /// bits and scenario id ([`Mining::ids`]): when mining changes the
    /// objective the swarm flies its personal bests again, and a best's
    /// flights on the scenarios it already flew are these (a flight's bits
    /// do not depend on its batch), so only the new scenarios are flown.
    /// Empty after a resume: everything is flown, to the same costs.
    pub flown: std::collections::HashMap<Vec<u64>, std::collections::HashMap<usize, FlightResult>>,
    /// Whether [`Mining::flown`] is kept (on; off flies every flight again,
    /// as before it existed: tests/mining.rs compares the two swarms).
    pub remembers: bool,
    /// The set changed since the last batch: the next one is the personal
    /// bests' rescoring, after which only their flights are kept.
    rescoring: bool,
}

impl Mining {
    /// The mined pool indices in the training set: the last `cap`.
    fn kept(&self) -> &[usize] {
        &self.mined[self.mined.len().saturating_sub(self.settings.cap)..]
    }

    /// The training set's scenario ids, in its order: a drawn scenario's
    /// index, or the drawn count + its pool index for a mined one.
    pub fn ids(&self) -> Vec<usize> {
        (0..self.base.len())
            .chain(self.kept().iter().map(|&i| self.base.len() + i))
            .collect()
    }

    /// Keeps `results` (point × scenarios, in the training set's order)
    /// as the flights of `points` flown to the end.
    fn remember(&mut self, points: &[Vec<f64>], results: &[FlightResult]) {
        let ids = self.ids();
        if ids.is_empty() || !self.remembers {
            return;
        }
        for (p, r) in points.iter().zip(results.chunks(ids.len())) {
            self.flown
                .insert(key(p), ids.iter().copied().zip(r.iter().copied()).collect());
        }
    }
}

/// A point's memory key: its coordinates' bits.
fn key(p: &[f64]) -> Vec<u64> {
    p.iter().map(|x| x.to_bits()).collect()
}

/// The flight constants of `controller` in each of `scenarios` (applied
/// over `cfg`).
pub fn scenario_params(
    cfg: &Config,
    fam: Option<&Families>,
    controller: Controller,
    scenarios: &[&Scenario],
) -> Result<Vec<FlightParams>> {
    scenarios
        .iter()
        .map(|s| flight_params(&s.apply(cfg)?, controller, fam))
        .collect()
}

/// The flight constants of each `[tune] scenarios` entry (ANFIS+I, payload
/// per scenario): what the paper's swarm flies.
pub fn tuning_scenarios(cfg: &Config, fam: &Families) -> Result<Vec<FlightParams>> {
    tuning_scenarios_of(cfg, Some(fam), Controller::AnfisI)
}

/// [`tuning_scenarios`] flown by `controller`.
pub fn tuning_scenarios_of(
    cfg: &Config,
    fam: Option<&Families>,
    controller: Controller,
) -> Result<Vec<FlightParams>> {
    cfg.tune
        .scenarios
        .iter()
        .map(|sc| {
            let mut c = cfg.clone();
            c.payload.delta = sc.payload;
            c.payload.at = sc.at;
            flight_params(&c, controller, fam)
        })
        .collect()
}

/// Every point of `space` flown in every scenario, in one backend batch:
/// the flights' outcomes in pair order (point × scenarios + scenario). The
/// swarm, `study` and the Python `Problem` all fly their points through here.
pub fn fly_points(
    backend: &mut dyn Backend,
    space: &Space,
    scenarios: &[FlightParams],
    positions: &[Vec<f64>],
) -> Result<Vec<FlightResult>> {
    let (gains, controllers) = space.flown(positions)?;
    let batch = Batch::new(scenarios, &gains).with_controllers(&controllers);
    let results = backend.run_results(&batch)?;
    check_len(results.len(), batch.pairs())?;
    Ok(results)
}

/// [`fly_points`] with every flight's whole final state (its per-channel
/// ITAE included): the GPU reads back 192 bytes a flight instead of 16.
pub fn fly_points_full(
    backend: &mut dyn Backend,
    space: &Space,
    scenarios: &[FlightParams],
    positions: &[Vec<f64>],
) -> Result<Vec<crate::kernel::flight::FlightState>> {
    let (gains, controllers) = space.flown(positions)?;
    let batch = Batch::new(scenarios, &gains).with_controllers(&controllers);
    let states = backend.run(&batch)?;
    check_len(states.len(), batch.pairs())?;
    Ok(states)
}

/// [`fly_points`] with a pruning threshold per pair (pair order).
pub fn fly_points_bounded(
    backend: &mut dyn Backend,
    space: &Space,
    scenarios: &[FlightParams],
    positions: &[Vec<f64>],
    thresholds: &[f32],
) -> Result<Vec<FlightResult>> {
    let (gains, controllers) = space.flown(positions)?;
    let batch = Batch::new(scenarios, &gains)
        .with_controllers(&controllers)
        .with_thresholds(thresholds);
    let results = backend.run_results(&batch)?;
    check_len(results.len(), batch.pairs())?;
    Ok(results)
}

fn check_len(got: usize, pairs: usize) -> Result<()> {
    if got != pairs {
        bail!("backend returned {got} results for {pairs} flights");
    }
    Ok(())
}

impl<'a> TuneProblem<'a> {
    /// The paper's problem: ANFIS+I on `[tune] scenarios`.
    pub fn new(
        cfg: &Config,
        fam: &Families,
        backend: &'a mut dyn Backend,
    ) -> Result<TuneProblem<'a>> {
        Ok(TuneProblem::on(tuning_scenarios(cfg, fam)?, cfg, backend))
    }

    /// The paper's space on the given scenarios' flight constants.
    pub fn on(
        scenarios: Vec<FlightParams>,
        cfg: &Config,
        backend: &'a mut dyn Backend,
    ) -> TuneProblem<'a> {
        TuneProblem::in_space(Space::scaling(cfg), scenarios, cfg, backend)
    }

    /// `space` on the given scenarios' flight constants (built for
    /// `space.controller`).
    pub fn in_space(
        space: Space,
        scenarios: Vec<FlightParams>,
        cfg: &Config,
        backend: &'a mut dyn Backend,
    ) -> TuneProblem<'a> {
        TuneProblem {
            scenarios,
            aggregate: cfg.cost.aggregate,
            space,
            backend,
            evaluations: 0,
            steps_flown: 0,
            prune_round: cfg.tune.prune.then_some(cfg.tune.prune_round),
            pruned: 0,
            flown: None,
            mining: None,
            hardness: Vec::new(),
            record_steps: cfg.tune.prune,
        }
    }

    /// With `[ensemble] mining` on: the pool drawn (its own seed stream)
    /// and flown by `controller` as the scenarios are.
    pub fn with_mining(
        mut self,
        cfg: &Config,
        fam: Option<&Families>,
        controller: Controller,
    ) -> Result<Self> {
        let m = &cfg.ensemble.mining;
        if m.is_on() {
            let pool = crate::ensemble::sample::first(cfg, crate::ensemble::Split::Pool, m.pool);
            let refs: Vec<&Scenario> = pool.iter().collect();
            self.mining = Some(Mining {
                settings: m.clone(),
                pool: scenario_params(cfg, fam, controller, &refs)?,
                base: self.scenarios.clone(),
                mined: Vec::new(),
                flown: Default::default(),
                remembers: true,
                rescoring: false,
            });
        }
        Ok(self)
    }
}

impl TuneProblem<'_> {
    /// Every point's flights on the whole training set (point × scenarios),
    /// those the mining memory has ([`Mining::flown`]) taken from it and
    /// only the rest flown — one batch per set of missing scenarios — then
    /// remembered; after a rescoring only these points are kept (they are
    /// the personal bests), so the memory holds at most the points flown
    /// to the end since the last mining.
    fn fly_remembered(&mut self, positions: &[Vec<f64>]) -> Result<Vec<FlightResult>> {
        let m = self.mining.as_mut().expect("called with mining on");
        let ids = m.ids();
        let s = ids.len();
        let mut out: Vec<Option<FlightResult>> = vec![None; positions.len() * s];
        let mut missing: std::collections::BTreeMap<Vec<usize>, Vec<usize>> = Default::default();
        for (i, p) in positions.iter().enumerate() {
            let known = m.flown.get(&key(p));
            let mut gap = Vec::new();
            for (k, id) in ids.iter().enumerate() {
                match known.and_then(|f| f.get(id)) {
                    Some(r) => out[i * s + k] = Some(*r),
                    None => gap.push(k),
                }
            }
            if !gap.is_empty() {
                missing.entry(gap).or_default().push(i);
            }
        }
        for (gap, who) in missing {
            let sc: Vec<FlightParams> = gap.iter().map(|&k| self.scenarios[k]).collect();
            let pts: Vec<Vec<f64>> = who.iter().map(|&i| positions[i].clone()).collect();
            let r = fly_points(&mut *self.backend, &self.space, &sc, &pts)?;
            self.count(&r);
            for (j, &i) in who.iter().enumerate() {
                for (g, &k) in gap.iter().enumerate() {
                    out[i * s + k] = Some(r[j * gap.len() + g]);
                }
            }
        }
        let results: Vec<FlightResult> = out
            .into_iter()
            .map(|r| r.ok_or_else(|| anyhow::anyhow!("a flight was left unflown")))
            .collect::<Result<_>>()?;
        let m = self.mining.as_mut().expect("called with mining on");
        if std::mem::take(&mut m.rescoring) {
            m.flown.clear();
        }
        m.remember(positions, &results);
        Ok(results)
    }

    /// Scenario indices, hardest first ([`Self::hardness`] descending, ties
    /// by index); index order without it.
    fn scenario_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.scenarios.len()).collect();
        if self.hardness.len() == order.len() {
            order.sort_by(|&a, &b| {
                self.hardness[b]
                    .total_cmp(&self.hardness[a])
                    .then(a.cmp(&b))
            });
        }
        order
    }

    /// Each scenario's hardness: the mean cost of the flights flown to its
    /// end in it by this evaluation (a divergence counts with its penalty,
    /// so divergence-prone scenarios come first); kept from before where
    /// none was.
    fn learn_hardness<'k>(&mut self, particles: impl Iterator<Item = &'k [Known]>) {
        let s = self.scenarios.len();
        let (mut sum, mut n) = (vec![0.0f64; s], vec![0usize; s]);
        for flights in particles {
            for (k, f) in flights.iter().enumerate() {
                if let Known::Done(r) = f {
                    sum[k] += r.cost as f64;
                    n[k] += 1;
                }
            }
        }
        if self.hardness.len() != s {
            self.hardness = vec![0.0; s];
        }
        for k in 0..s {
            if n[k] > 0 {
                self.hardness[k] = sum[k] / n[k] as f64;
            }
        }
    }

    fn count(&mut self, results: &[FlightResult]) {
        self.evaluations += results.len();
        let steps = results.iter().map(|r| r.steps_flown() as u64).sum::<u64>();
        self.steps_flown += steps;
        if let Some(f) = &self.flown {
            f.fetch_add(steps, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// The points with a finite threshold flown in rounds of `round`
    /// scenarios, in scenario order, each round only for the points not yet
    /// pruned; each flight handed the threshold its own running cost must
    /// reach to prove its point's bound ([`prune::flight_threshold`]). After
    /// a round a point whose bound ([`prune::lower_bound`]) reached its
    /// threshold is pruned; a flight stopped in the kernel whose point's
    /// bound fell short (f32 rounding) is flown again to the end. Points
    /// with an infinite threshold (never evaluated) fly everything.
    fn evaluate_in_rounds(
        &mut self,
        positions: &[Vec<f64>],
        thresholds: &[f64],
        round: usize,
    ) -> Result<Vec<Outcome>> {
        let (n, s) = (positions.len(), self.scenarios.len());
        let mut known = vec![vec![Known::Unflown; s]; n];
        let mut out: Vec<Option<Outcome>> = vec![None; n];
        let open: Vec<usize> = (0..n).filter(|&i| thresholds[i].is_finite()).collect();
        let closed: Vec<usize> = (0..n).filter(|&i| !thresholds[i].is_finite()).collect();
        if !closed.is_empty() {
            let pts: Vec<Vec<f64>> = closed.iter().map(|&i| positions[i].clone()).collect();
            let r = fly_points(&mut *self.backend, &self.space, &self.scenarios, &pts)?;
            self.count(&r);
            if let Some(m) = self.mining.as_mut() {
                m.remember(&pts, &r);
            }
            for (j, &i) in closed.iter().enumerate() {
                out[i] = Some(Outcome::Cost(aggregate(
                    self.aggregate,
                    &r[j * s..(j + 1) * s],
                )));
            }
            let flown: Vec<Vec<Known>> = r
                .chunks(s)
                .map(|c| c.iter().map(Known::of).collect())
                .collect();
            self.learn_hardness(flown.iter().map(|k| k.as_slice()));
        }
        // The hardest scenarios first (by what the last evaluations saw),
        // so that bounds rise early; the order changes no cost.
        let order = self.scenario_order();
        let mut live = open;
        let mut first = 0;
        while first < s && !live.is_empty() {
            let last = (first + round).min(s);
            let idx = &order[first..last];
            let sc: Vec<FlightParams> = idx.iter().map(|&k| self.scenarios[k]).collect();
            let w = last - first;
            let mut thr = Vec::with_capacity(live.len() * w);
            for &i in &live {
                let t = prune::flight_threshold(self.aggregate, &known[i], thresholds[i]);
                thr.extend(std::iter::repeat_n(t, w));
            }
            let pts: Vec<Vec<f64>> = live.iter().map(|&i| positions[i].clone()).collect();
            let r = fly_points_bounded(&mut *self.backend, &self.space, &sc, &pts, &thr)?;
            self.count(&r);
            let mut next = Vec::with_capacity(live.len());
            for (j, &i) in live.iter().enumerate() {
                for (k, res) in r[j * w..(j + 1) * w].iter().enumerate() {
                    known[i][idx[k]] = Known::of(res);
                }
                let bound = prune::lower_bound(self.aggregate, &known[i]);
                if bound >= thresholds[i] {
                    out[i] = Some(Outcome::Pruned(bound));
                    continue;
                }
                // Stopped in the kernel, yet not proven: fly it to the end.
                for &k in idx {
                    if matches!(known[i][k], Known::AtLeast(_)) {
                        let again = fly_points(
                            &mut *self.backend,
                            &self.space,
                            &self.scenarios[k..k + 1],
                            &positions[i..i + 1],
                        )?;
                        self.count(&again);
                        known[i][k] = Known::of(&again[0]);
                    }
                }
                next.push(i);
            }
            live = next;
            first = last;
        }
        self.learn_hardness(
            known
                .iter()
                .enumerate()
                .filter(|(i, _)| thresholds[*i].is_finite())
                .map(|(_, k)| k.as_slice()),
        );
        let (mut finished, mut finished_flights) = (Vec::new(), Vec::new());
        for i in live {
            let done: Vec<FlightResult> = known[i]
                .iter()
                .map(|k| match k {
                    Known::Done(r) => Ok(*r),
                    _ => Err(anyhow::anyhow!("point {i}: a flight was left unflown")),
                })
                .collect::<Result<_>>()?;
            out[i] = Some(Outcome::Cost(aggregate(self.aggregate, &done)));
            finished.push(positions[i].clone());
            finished_flights.extend(done);
        }
        if let Some(m) = self.mining.as_mut() {
            m.remember(&finished, &finished_flights);
        }
        self.pruned += out
            .iter()
            .filter(|o| matches!(o, Some(Outcome::Pruned(_))))
            .count();
        out.into_iter()
            .enumerate()
            .map(|(i, o)| o.ok_or_else(|| anyhow::anyhow!("point {i} was not evaluated")))
            .collect()
    }
}

impl BatchProblem for TuneProblem<'_> {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.space.lower.clone(), self.space.upper.clone())
    }

    fn evaluate(&mut self, positions: &[Vec<f64>]) -> Result<Vec<f64>> {
        let results = match self.mining.is_some() {
            true => self.fly_remembered(positions)?,
            false => {
                let r = fly_points(&mut *self.backend, &self.space, &self.scenarios, positions)?;
                self.count(&r);
                r
            }
        };
        let n_scenarios = self.scenarios.len();
        if self.prune_round.is_some() {
            let flown: Vec<Vec<Known>> = results
                .chunks(n_scenarios)
                .map(|c| c.iter().map(Known::of).collect())
                .collect();
            self.learn_hardness(flown.iter().map(|k| k.as_slice()));
        }
        Ok(results
            .chunks(n_scenarios)
            .map(|per_particle| aggregate(self.aggregate, per_particle))
            .collect())
    }

    /// With `tune.prune` on, flown in scenario rounds and pruned exactly
    /// (see [`Self::evaluate_in_rounds`]); off, [`Self::evaluate`].
    fn evaluate_bounded(
        &mut self,
        positions: &[Vec<f64>],
        thresholds: &[f64],
    ) -> Result<Vec<Outcome>> {
        match self.prune_round {
            Some(round) if thresholds.iter().any(|t| t.is_finite()) => {
                if thresholds.len() != positions.len() {
                    bail!(
                        "{} thresholds for {} points",
                        thresholds.len(),
                        positions.len()
                    );
                }
                self.evaluate_in_rounds(positions, thresholds, round.max(1))
            }
            _ => Ok(self
                .evaluate(positions)?
                .into_iter()
                .map(Outcome::Cost)
                .collect()),
        }
    }

    fn prunes(&self) -> bool {
        self.prune_round.is_some()
    }

    fn memo(&self) -> Vec<f64> {
        self.hardness.clone()
    }

    fn set_memo(&mut self, memo: &[f64]) {
        if memo.len() == self.scenarios.len() {
            self.hardness = memo.to_vec();
        }
    }

    /// Before every `every`-th iteration: `best` flown on the whole pool in
    /// one batch; the `add` worst pool scenarios not mined before (highest
    /// cost first, so diverged ones first, earliest divergence first; ties
    /// by pool index).
    fn mine(&mut self, k: usize, best: &[f64]) -> Result<Option<Vec<usize>>> {
        let Some(m) = &self.mining else {
            return Ok(None);
        };
        if k % m.settings.every != 0 {
            return Ok(None);
        }
        let r = fly_points(&mut *self.backend, &self.space, &m.pool, &[best.to_vec()])?;
        let mut order: Vec<usize> = (0..m.pool.len()).filter(|i| !m.mined.contains(i)).collect();
        order.sort_by(|&a, &b| r[b].cost.total_cmp(&r[a].cost).then(a.cmp(&b)));
        order.truncate(m.settings.add);
        self.count(&r);
        Ok((!order.is_empty()).then_some(order))
    }

    /// The training set: the drawn scenarios, then the last `cap` mined.
    fn set_mined(&mut self, mined: &[crate::swarm::problem::Mined]) -> Result<()> {
        let Some(m) = self.mining.as_mut() else {
            return Ok(());
        };
        let all: Vec<usize> = mined
            .iter()
            .flat_map(|x| x.scenarios.iter().copied())
            .collect();
        if all == m.mined {
            return Ok(());
        }
        if let Some(&bad) = all.iter().find(|&&i| i >= m.pool.len()) {
            bail!(
                "mined scenario {bad} is outside the pool of {}",
                m.pool.len()
            );
        }
        m.mined = all;
        let mut set = m.base.clone();
        set.extend(m.kept().iter().map(|&i| m.pool[i]));
        self.scenarios = set;
        m.rescoring = true;
        self.hardness.clear();
        Ok(())
    }

    fn steps_flown(&self) -> Option<u64> {
        self.record_steps.then_some(self.steps_flown)
    }

    /// A diverged flight's penalty (≥ 1e30) makes the particle a failure.
    fn is_failure(&self, cost: f64) -> bool {
        cost >= PENALTY as f64
    }
}
