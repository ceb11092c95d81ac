//! How the library's failures become Python exceptions, and the last line
//! of defence against panics.
//!
//! - A bad configuration → `quadtune.ConfigError` (a `ValueError`).
//! - Any other bad input (the library's `BadInput`: the CLI's exit status 2)
//!   → `ValueError`.
//! - A tune out of its `max_time` (exit status 3) → `quadtune.OutOfTime`
//!   (a `TimeoutError`).
//! - Anything else → `RuntimeError`.
//!
//! Every message is the one line the CLI prints. Every call into the
//! library runs inside [`guard`], which catches a panic and returns it as a
//! `RuntimeError` naming it an internal error, so none reaches Python as
//! PyO3's `PanicException` (a `BaseException` that `except Exception` misses).

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use quadtune::engine::BadInput;
use std::panic::{catch_unwind, AssertUnwindSafe};

pyo3::create_exception!(
    quadtune,
    ConfigError,
    PyValueError,
    "A configuration (file, TOML text, dict, preset or override) quadtune refuses; the message names the field."
);

pyo3::create_exception!(
    quadtune,
    OutOfTime,
    pyo3::exceptions::PyTimeoutError,
    "A tune stopped by its max_time at an iteration boundary, its checkpoints complete: tune(..., resume=True) continues it to the identical result."
);

/// A failure on its way to Python (built without the GIL).
pub enum Failure {
    Config(String),
    Input(String),
    OutOfTime(String),
    Runtime(String),
    Panic(String),
}

impl Failure {
    /// An error from loading a configuration.
    pub fn config(e: anyhow::Error) -> Failure {
        Failure::Config(format!("{e:#}"))
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Failure {
        let msg = format!("{e:#}");
        if e.is::<BadInput>() {
            Failure::Input(msg)
        } else if e.is::<quadtune::engine::OutOfTime>() {
            Failure::OutOfTime(msg)
        } else {
            Failure::Runtime(msg)
        }
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Config(m) => ConfigError::new_err(m),
            Failure::Input(m) => PyValueError::new_err(m),
            Failure::OutOfTime(m) => OutOfTime::new_err(m),
            Failure::Runtime(m) => PyRuntimeError::new_err(m),
            Failure::Panic(m) => PyRuntimeError::new_err(format!(
                "quadtune internal error (a bug, please report it): {m}"
            )),
        }
    }
}

/// Runs `f`, turning a panic into [`Failure::Panic`].
pub fn guard<T>(f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            Err(Failure::Panic(msg))
        }
    }
}

/// Panics inside [`guard`] with the GIL released, as a flight would: the
/// tests check that Python sees a `RuntimeError`, not a crash.
#[pyfunction]
pub fn _panic_for_test(py: Python<'_>, message: String) -> PyResult<()> {
    py.detach(|| guard(|| -> Result<(), Failure> { panic!("{message}") }))?;
    Ok(())
}
