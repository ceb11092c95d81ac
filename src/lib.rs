//! quadtune: tune ANFIS+I quadrotor controllers with a particle swarm whose
//! particles are all flown at once (Housny, Chater & El Fadil, ASTESJ 5(5), 2020).
//!
//! Layers, bottom to top; a module imports only from its own layer or the
//! layers below it (never upwards, no circles):
//!
//! 0. [`error`]: bad input (exit 2), interrupted runs (128 + signal).
//! 1. [`fsutil`], [`rng`], [`channels`], [`limits`], [`keyed`]: atomic file writes,
//!    locks and canonical JSON, an output directory's folders, the counter-based generator, the channel
//!    vocabulary, the size limits checked before allocating, the catalogues' keys.
//! 2. [`anfis`], [`swarm`]: general libraries that know nothing of
//!    quadrotors — a Sugeno ANFIS with Jang's hybrid learning and MATLAB
//!    `.fis` files; PSO as solver + state + executor + observers + checkpoints.
//! 3. [`config`]: the one validated configuration (embeds the swarm's settings).
//! 4. [`kernel`] (the CPU twin of `shaders/flight.wgsl`), [`model`] (the
//!    independent f64 ground truth) and [`ensemble`] (scenarios drawn from
//!    the config, the stress set); none imports another.
//! 5. [`sim`] (recorded flights, step metrics) and [`backend`] (CPU and GPU
//!    batch flight, comparison, throughput measurement).
//! 6. [`controllers`] (the paper's four controllers and their training) and
//!    [`report`] (tables, CSV, figures).
//! 7. [`tune`]: the whole paper as a pipeline, and `verify`'s pipeline;
//!    [`identify`]: an airframe identified from a flight log (replayed
//!    windows searched by CMA-ES, a bootstrap, the files a tune reads).
//! 8. [`export`]: a tuned controller on its own, exported as C99, JSON and .fis.
//! 9. [`engine`]: the one application layer — `simulate`, `tune`, the
//!    batch evaluator — that the command line and the Python package call.
//! 10. [`cli`]: the `quadtune` command line.
pub mod anfis;
pub mod backend;
pub mod channels;
pub mod cli;
pub mod config;
pub mod controllers;
pub mod engine;
pub mod ensemble;
pub mod error;
pub mod export;
pub mod fsutil;
pub mod identify;
pub mod kernel;
pub mod keyed;
pub mod limits;
pub mod model;
pub mod report;
pub mod rng;
pub mod sim;
pub mod swarm;
pub mod tune;
