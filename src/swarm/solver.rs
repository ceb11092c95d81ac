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
    /// The run is complete.
    fn done(&self, state: &Self::State) -> bool;
    /// Checks that a state read back from a checkpoint fits this solver and problem.
    fn check_state(&self, problem: &dyn BatchProblem, state: &Self::State) -> Result<()>;
}
