//! The interface every optimiser implements (argmin's `Solver`): an initial
//! state from the problem, then one iteration per call, each iteration one
//! bulk evaluation.

use super::problem::BatchProblem;
use super::state::SolverState;
use anyhow::Result;
use serde::de::DeserializeOwned;
use serde::Serialize;

pub trait Solver {
    /// Everything needed to continue a run; checkpointed after every iteration.
    type State: SolverState + Clone + Serialize + DeserializeOwned;
    /// The settings a checkpoint records: a run resumes only with the same.
    type Settings: Clone + PartialEq + Serialize + DeserializeOwned;

    fn settings(&self) -> &Self::Settings;
    /// The initial state for `problem` (its bounds are read here).
    fn init(&self, problem: &dyn BatchProblem) -> Result<Self::State>;
    /// One iteration: evaluate in one batch, update the state.
    fn step(&self, problem: &mut dyn BatchProblem, state: &mut Self::State) -> Result<()>;
    /// The run is complete: it has flown its iterations (or generations).
    fn done(&self, state: &Self::State) -> bool;
    /// Points the next iteration evaluates (PSO: the swarm; CMA-ES: λ), so
    /// an evaluation budget can stop before a batch that does not fit.
    fn next_batch(&self, state: &Self::State) -> usize;
    /// Checks that a state read back from a checkpoint fits this solver and problem.
    fn check_state(&self, problem: &dyn BatchProblem, state: &Self::State) -> Result<()>;
}

/// Why a run stopped (the executor's answer; argmin's termination reason).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stop {
    /// The solver flew all its iterations or generations.
    Iterations,
    /// The next batch would exceed the evaluation budget.
    Budget,
    /// The best value reached the target.
    Target,
    /// The best value improved by no more than the tolerance over the last
    /// window of iterations (pycma's `tolfun`, on the best so far).
    Tolerance,
    /// A signal (its number: SIGINT 2, SIGTERM 15) asked the run to stop;
    /// it stopped after the iteration in flight, every observer told.
    Signal(i32),
    /// The time budget ran out; it stopped after the iteration in flight,
    /// every observer told.
    Deadline,
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stop::Iterations => "its iterations were done",
            Stop::Budget => "the evaluation budget was spent",
            Stop::Target => "the target was reached",
            Stop::Tolerance => "the best value stopped improving (tolerance)",
            Stop::Signal(2) => "SIGINT asked it to stop",
            Stop::Signal(15) => "SIGTERM asked it to stop",
            Stop::Signal(_) => "a signal asked it to stop",
            Stop::Deadline => "its time budget ran out",
        })
    }
}
