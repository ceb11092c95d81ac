//! The executor: runs a [`Solver`] on a problem to the end, from a fresh or
//! a resumed state, telling every observer after each iteration.

use super::observer::Observer;
use super::problem::BatchProblem;
use super::solver::Solver;
use anyhow::Result;

pub struct Executor<'a, S: Solver> {
    solver: &'a S,
    problem: &'a mut dyn BatchProblem,
    observers: Vec<&'a mut dyn Observer<S::State>>,
}

impl<'a, S: Solver> Executor<'a, S> {
    pub fn new(solver: &'a S, problem: &'a mut dyn BatchProblem) -> Self {
        Executor {
            solver,
            problem,
            observers: Vec::new(),
        }
    }

    /// Adds an observer; observers are told in the order they were added.
    pub fn observe(mut self, o: &'a mut dyn Observer<S::State>) -> Self {
        self.observers.push(o);
        self
    }

    /// Iterates until the solver is done. `resume` is a state read back from a
    /// checkpoint (checked against the solver and problem); `None` starts afresh.
    /// An observer's error (a checkpoint that cannot be written) stops the run.
    pub fn run(mut self, resume: Option<S::State>) -> Result<S::State> {
        let mut state = match resume {
            Some(st) => {
                self.solver.check_state(self.problem, &st)?;
                st
            }
            None => self.solver.init(self.problem)?,
        };
        while !self.solver.done(&state) {
            self.solver.step(self.problem, &mut state)?;
            for o in self.observers.iter_mut() {
                o.observe(&state)?;
            }
        }
        for o in self.observers.iter_mut() {
            o.finish(&state)?;
        }
        Ok(state)
    }
}
