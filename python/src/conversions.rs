//! Python values → the engine's types, in one place (as polars's
//! `Wrap<T>`): a name as the command line spells it, refused with the
//! library's own message as a `ValueError`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use quadtune::engine::{Controller, OptimizerKind, SpaceKind};

/// A Python argument read as the engine's `T`.
pub struct Wrap<T>(pub T);

/// Reads a `str` argument through `parse`.
fn by_name<T>(
    obj: Borrowed<'_, '_, PyAny>,
    parse: impl Fn(&str) -> Result<T, String>,
) -> PyResult<Wrap<T>> {
    let name: String = obj.extract()?;
    parse(&name).map(Wrap).map_err(PyValueError::new_err)
}

impl<'a, 'py> FromPyObject<'a, 'py> for Wrap<Controller> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        by_name(obj, Controller::from_key)
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Wrap<OptimizerKind> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        by_name(obj, OptimizerKind::from_key)
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Wrap<SpaceKind> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        by_name(obj, SpaceKind::from_key)
    }
}
