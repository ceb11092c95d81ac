//! Black-box optimisation over a box, shaped like argmin: a
//! [`problem::BatchProblem`] evaluated once per iteration in bulk; a
//! [`solver::Solver`] ([`pso::Pso`], paper §3.6, eq. 22, Algorithm 2, and
//! [`cmaes::Cmaes`], Hansen's CMA-ES; [`functions`] to check them on)
//! with validated settings and a serialisable state ([`state`]); an
//! [`executor::Executor`] that iterates and tells [`observer::Observer`]s —
//! progress, logs, and the atomic [`checkpoint`] after every iteration.
//! A second solver is a new file implementing `Solver`.
//!
//! A general library: it knows nothing of quadrotors.
pub mod checkpoint;
pub mod cmaes;
pub mod executor;
pub mod functions;
pub mod observer;
pub mod problem;
pub mod pso;
pub mod solver;
pub mod state;
