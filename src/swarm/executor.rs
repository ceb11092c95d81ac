//! The executor: runs a [`Solver`] on a problem until it stops — its
//! iterations done, an evaluation budget spent, a target reached, the best
//! value no longer improving or a signal noted (it says which: [`Stop`]) —
//! from a fresh or a resumed state, telling every observer after each
//! iteration (or every k-th) and at the end. A signal or a deadline stops a run between
//! iterations, after the observers (a checkpointer among them) have seen the
//! last one: never half-way through a state.

use super::observer::Observer;
use super::problem::BatchProblem;
use super::solver::{Solver, Stop};
use super::state::SolverState;
use anyhow::Result;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

pub struct Executor<'a, S: Solver> {
    solver: &'a S,
    problem: &'a mut dyn BatchProblem,
    /// Each observer with how often it is told (every k-th iteration).
    observers: Vec<(&'a mut dyn Observer<S::State>, usize)>,
    budget: Option<usize>,
    target: Option<f64>,
    /// (tolerance, window): see [`Executor::tolerance`].
    tolerance: Option<(f64, usize)>,
    signal: Option<&'a AtomicUsize>,
    deadline: Option<Instant>,
}

impl<'a, S: Solver> Executor<'a, S> {
    pub fn new(solver: &'a S, problem: &'a mut dyn BatchProblem) -> Self {
        Executor {
            solver,
            problem,
            observers: Vec::new(),
            budget: None,
            target: None,
            tolerance: None,
            signal: None,
            deadline: None,
        }
    }

    /// Adds an observer told after every iteration; observers are told in
    /// the order they were added.
    pub fn observe(self, o: &'a mut dyn Observer<S::State>) -> Self {
        self.observe_every(o, 1)
    }

    /// Adds an observer told after every `k`-th iteration (k ≥ 1) and at the end.
    pub fn observe_every(mut self, o: &'a mut dyn Observer<S::State>, k: usize) -> Self {
        self.observers.push((o, k.max(1)));
        self
    }

    /// Stops before a batch that would take the evaluations past `evals`.
    pub fn budget(mut self, evals: usize) -> Self {
        self.budget = Some(evals);
        self
    }

    /// Stops once the best value is at or below `target`.
    pub fn target(mut self, target: f64) -> Self {
        self.target = Some(target);
        self
    }

    /// Stops once the best value has improved by no more than `tol` over the
    /// last `window` iterations (window ≥ 1).
    pub fn tolerance(mut self, tol: f64, window: usize) -> Self {
        self.tolerance = Some((tol, window.max(1)));
        self
    }

    /// Stops after the iteration in flight once `flag` is non-zero (a signal
    /// handler stores the signal's number there): [`Stop::Signal`].
    pub fn stop_on(mut self, flag: &'a AtomicUsize) -> Self {
        self.signal = Some(flag);
        self
    }

    /// Stops after the first iteration that ends at or past `at`:
    /// [`Stop::Deadline`] (a time budget; never half-way through a batch).
    pub fn deadline(mut self, at: Instant) -> Self {
        self.deadline = Some(at);
        self
    }

    fn stalled(&self, st: &S::State) -> bool {
        let Some((tol, window)) = self.tolerance else {
            return false;
        };
        let h = st.history();
        h.len() > window && h[h.len() - 1 - window].best_cost - st.best_cost() <= tol
    }

    fn stop(&self, st: &S::State) -> Option<Stop> {
        if self.target.is_some_and(|t| st.best_cost() <= t) {
            Some(Stop::Target)
        } else if self.stalled(st) {
            Some(Stop::Tolerance)
        } else if self
            .budget
            .is_some_and(|b| st.evaluations() + self.solver.next_batch(st) > b)
        {
            Some(Stop::Budget)
        } else if self.solver.done(st) {
            Some(Stop::Iterations)
        } else {
            None
        }
    }

    /// Iterates until the solver is done. `resume` is a state read back from a
    /// checkpoint (checked against the solver and problem); `None` starts afresh.
    /// An observer's error (a checkpoint that cannot be written) stops the run.
    pub fn run(self, resume: Option<S::State>) -> Result<S::State> {
        Ok(self.run_to_stop(resume)?.0)
    }

    /// [`Self::run`], saying why it stopped.
    pub fn run_to_stop(mut self, resume: Option<S::State>) -> Result<(S::State, Stop)> {
        let mut state = match resume {
            Some(st) => {
                self.solver.check_state(self.problem, &st)?;
                st
            }
            None => self.solver.init(self.problem)?,
        };
        let stop = loop {
            if let Some(stop) = self.stop(&state) {
                break stop;
            }
            self.solver.step(self.problem, &mut state)?;
            for (o, k) in self.observers.iter_mut() {
                if state.iteration() % *k == 0 {
                    o.observe(&state)?;
                }
            }
            // Only after an iteration its observers saw: a checkpointer has
            // written the state this stop leaves.
            match self.signal.map(|f| f.load(Ordering::SeqCst)) {
                Some(sig) if sig != 0 => break Stop::Signal(sig as i32),
                _ => {}
            }
            if self.deadline.is_some_and(|d| Instant::now() >= d) && !self.solver.done(&state) {
                break Stop::Deadline;
            }
        };
        for (o, _) in self.observers.iter_mut() {
            o.finish(&state)?;
        }
        Ok((state, stop))
    }
}
