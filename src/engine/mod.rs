//! The one application layer, above `tune` and `export`: the command line
//! and the Python package (`python/`) both call it, so a number from
//! Python is the CLI's number, bit for bit.
//!
//! - [`spec`]: what a [`Problem`] is built from (a plain, serialisable value:
//!   a pickled Python `Problem` is its spec, trained ANFIS included).
//! - [`problem`]: the batch evaluator — a point of a search space flown in
//!   every scenario of a set, one backend batch per call, aggregated by the
//!   swarm's own aggregation.
//! - [`points`]: a caller's rows checked against the space (finite, inside
//!   the box) with messages that name the row and the coordinate.
//! - [`simulate`]: one recorded flight of a controller or of a point —
//!   `quadtune simulate` and Python's `simulate`.
//! - [`tune`]: the whole of `quadtune tune`, optionally into a directory —
//!   the command and Python's `tune`.
//! - [`identify`]: the whole of `quadtune identify` — a flight log to an
//!   identified airframe, its ensemble and report — the command and Python's
//!   `identify`.
//! - [`remote`]: a backend whose batches fly on other machines (Ray), and
//!   the worker's side of it.

pub mod identify;
pub mod points;
pub mod problem;
pub mod remote;
pub mod simulate;
pub mod spec;
pub mod tune;

pub use problem::Problem;
pub use spec::{ConfigSource, DeviceSpec, ProblemSpec, ScenarioSet};

// The types and constants a front end needs besides the engine's own, so
// that the Python package imports nothing below this layer.
pub use crate::backend::bench::bench_swarm;
pub use crate::backend::gpu::adapters;
pub use crate::backend::{Backend, FlightResult};
pub use crate::channels::{REFERENCE_AXES, SCALING_GAINS};
pub use crate::config::{Aggregate, Cascade, Config, OptimizerKind, SpaceKind, DEFAULT_TOML};
pub use crate::controllers::{Controller, Families};
pub use crate::error::{bad, bad_input, BadInput, OutOfTime};
pub use crate::kernel::flight::Status;
pub use crate::keyed::Keyed;
pub use crate::swarm::observer::{LogObserver, Observer};
pub use crate::swarm::state::SolverState;
pub use crate::tune::overrides::TuneOverrides;
