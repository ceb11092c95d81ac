//! The engine as a library: what the Python package (`python/`) calls, one
//! level above `tune`, beside `deploy`. Everything here goes through the
//! code paths the command line uses, so a number from Python is the CLI's
//! number, bit for bit.
//!
//! - [`spec`]: what a [`Problem`] is built from (a plain, serialisable value:
//!   a pickled Python `Problem` is its spec, trained ANFIS included).
//! - [`problem`]: the batch evaluator — a point of a search space flown in
//!   every scenario of a set, one backend batch per call, aggregated by the
//!   swarm's own aggregation.
//! - [`points`]: a caller's rows checked against the space (finite, inside
//!   the box) with messages that name the row and the coordinate.
//! - [`simulate`]: one recorded flight of a controller or of a point.
//! - [`run_tune`]: the whole of `quadtune tune`, optionally into a directory.
//! - [`remote`]: a backend whose batches fly on other machines (Ray), and
//!   the worker's side of it.

pub mod points;
pub mod problem;
pub mod remote;
pub mod run_tune;
pub mod simulate;
pub mod spec;

pub use problem::Problem;
pub use spec::{ConfigSource, DeviceSpec, ProblemSpec, ScenarioSet};
