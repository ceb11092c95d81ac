//! A Python `config=` argument → the library's [`ConfigSource`]: `None`
//! (the embedded defaults), a path (`str` or `os.PathLike`), TOML text (a
//! `str` holding `=` or a newline) or a `dict` (sent as JSON and merged over
//! the defaults exactly like a file); `preset=`, with a config laid over
//! it when both are given (the config's keys win, as `--preset` with
//! `--config`).

use crate::errors::Failure;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use quadtune::engine::spec::{load_config, Overrides};
use quadtune::engine::ConfigSource;

/// The source `config` and `preset` name.
pub fn source(config: Option<&Bound<'_, PyAny>>, preset: Option<String>) -> PyResult<ConfigSource> {
    let py_none = config.is_none_or(|c| c.is_none());
    match (py_none, preset) {
        // The config over the preset (as --config with --preset).
        (false, Some(p)) => Ok(ConfigSource::PresetUnder(
            p,
            Box::new(source(config, None)?),
        )),
        (true, Some(p)) => Ok(ConfigSource::Preset(p)),
        (true, None) => Ok(ConfigSource::Default),
        (false, None) => {
            let c = config.expect("not None");
            if let Ok(d) = c.cast::<PyDict>() {
                let json = c.py().import("json")?.call_method1("dumps", (d,))?;
                return Ok(ConfigSource::Json(json.extract()?));
            }
            if let Ok(s) = c.cast::<PyString>() {
                let s: String = s.extract()?;
                return Ok(if s.contains('=') || s.contains('\n') {
                    ConfigSource::Toml(s)
                } else {
                    ConfigSource::File(s.into())
                });
            }
            let fspath = c.py().import("os")?.getattr("fspath")?;
            match fspath.call1((c,)) {
                Ok(p) => Ok(ConfigSource::File(p.extract::<String>()?.into())),
                Err(_) => Err(PyTypeError::new_err(format!(
                    "config must be None, a path, TOML text or a dict, not {}",
                    c.get_type().name()?
                ))),
            }
        }
    }
}

/// The validated config (errors: [`Failure::Config`]).
pub fn load(
    source: &ConfigSource,
    overrides: &Overrides,
) -> Result<quadtune::engine::Config, Failure> {
    load_config(source, overrides).map_err(Failure::config)
}
