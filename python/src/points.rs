//! `X` from Python: a numpy array (or a nested list numpy reads) of
//! float64 or float32, shape (n, dim) or (dim,), copied once into the
//! row-major f64 block the engine checks — the one copy needed to fly it
//! with the GIL released.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// Row-major numbers, the number of rows, and whether X was one point.
pub struct Rows {
    pub data: Vec<f64>,
    pub n: usize,
    pub single: bool,
}

pub fn extract(x: &Bound<'_, PyAny>, dim: usize) -> PyResult<Rows> {
    let np = x.py().import("numpy")?;
    let arr = if x.is_instance(&np.getattr("ndarray")?)? {
        x.clone()
    } else {
        np.call_method1("asarray", (x,))?
    };
    let (data, shape) = if let Ok(a) = arr.cast::<PyArrayDyn<f64>>() {
        let r = a.readonly();
        (
            r.as_array().iter().copied().collect::<Vec<f64>>(),
            r.shape().to_vec(),
        )
    } else if let Ok(a) = arr.cast::<PyArrayDyn<f32>>() {
        let r = a.readonly();
        (
            r.as_array().iter().map(|v| *v as f64).collect(),
            r.shape().to_vec(),
        )
    } else {
        let dtype = arr
            .getattr("dtype")
            .and_then(|d| d.str().map(|s| s.to_string()))
            .unwrap_or_else(|_| "unknown".into());
        return Err(PyTypeError::new_err(format!(
            "X must hold float64 or float32 numbers, not {dtype}"
        )));
    };
    match shape.as_slice() {
        [d] if *d == dim => Ok(Rows {
            data,
            n: 1,
            single: true,
        }),
        [n, d] if *d == dim => Ok(Rows {
            data,
            n: *n,
            single: false,
        }),
        _ => Err(PyValueError::new_err(format!(
            "X must have shape (n, {dim}) or ({dim},), not {shape:?}"
        ))),
    }
}
