//! Python values → the engine's types, in one place (as polars's
//! `Wrap<T>`): a catalogued name as the command line spells it (a
//! controller, optimizer, space, …), refused with the library's own message
//! as a `ValueError`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use quadtune::engine::Keyed;

/// A Python argument read as the engine's `T`.
pub struct Wrap<T>(pub T);

impl<'a, 'py, T: Keyed> FromPyObject<'a, 'py> for Wrap<T> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let name: String = obj.extract()?;
        T::from_key(&name).map(Wrap).map_err(PyValueError::new_err)
    }
}
