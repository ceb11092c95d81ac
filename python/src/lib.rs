//! `quadtune._quadtune`: the compiled half of the `quadtune` Python package.
//! A thin layer over the library's [`quadtune::engine`]: arguments in,
//! numpy arrays out (moved, not copied), the GIL released around every
//! flight, the library's errors raised as Python exceptions with their own
//! messages, and no Rust panic let through (see [`errors`]).

mod config;
mod conversions;
mod errors;
mod functions;
mod identify;
mod interrupt;
mod points;
mod problem;

use pyo3::prelude::*;

#[pymodule]
fn _quadtune(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("OutOfTime", py.get_type::<errors::OutOfTime>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<problem::Problem>()?;
    m.add_class::<functions::Backend>()?;
    m.add_function(wrap_pyfunction!(functions::_record_sizes, m)?)?;
    m.add_function(wrap_pyfunction!(problem::_rebuild_problem, m)?)?;
    m.add_function(wrap_pyfunction!(problem::_aggregate, m)?)?;
    m.add_function(wrap_pyfunction!(problem::_adapters, m)?)?;
    m.add_function(wrap_pyfunction!(functions::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(functions::tune, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(identify::synth_log, m)?)?;
    m.add_function(wrap_pyfunction!(functions::default_config, m)?)?;
    m.add_function(wrap_pyfunction!(functions::_bench_points, m)?)?;
    m.add_function(wrap_pyfunction!(errors::_panic_for_test, m)?)?;
    Ok(())
}
