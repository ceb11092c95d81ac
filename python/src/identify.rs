//! `identify`: `quadtune identify` as a function — a flight log and a base
//! airframe in, identify.json's contents out as a dict (and, with `out`,
//! the command's four files written there); `synth_log`: `quadtune
//! synth-log`, a log of a simulated vehicle whose truth is known.

use crate::config;
use crate::errors::{guard, Failure};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use quadtune::engine::identify::{
    config_text_from_json, load, run, synth_log as write_synth_log, IdentifyRequest, SynthRequest,
};
use quadtune::engine::spec::{DeviceSpec, Overrides};
use std::path::PathBuf;

/// A path (`str` or `os.PathLike`) → `(Some(path), None)`; TOML text (a
/// `str` holding `=` or a newline) or a dict → `(None, Some(text))`.
fn config_of(config: Option<&Bound<'_, PyAny>>) -> PyResult<(Option<PathBuf>, Option<String>)> {
    let Some(c) = config.filter(|c| !c.is_none()) else {
        return Ok((None, None));
    };
    if let Ok(d) = c.cast::<PyDict>() {
        let json: String = c
            .py()
            .import("json")?
            .call_method1("dumps", (d,))?
            .extract()?;
        let text = config_text_from_json(&json).map_err(Failure::config)?;
        return Ok((None, Some(text)));
    }
    if let Ok(s) = c.cast::<PyString>() {
        let s: String = s.extract()?;
        return Ok(if s.contains('=') || s.contains('\n') {
            (None, Some(s))
        } else {
            (Some(s.into()), None)
        });
    }
    match c.py().import("os")?.getattr("fspath")?.call1((c,)) {
        Ok(p) => Ok((Some(p.extract::<String>()?.into()), None)),
        Err(_) => Err(PyTypeError::new_err(format!(
            "config must be None, a path, TOML text or a dict, not {}",
            c.get_type().name()?
        ))),
    }
}

/// Identifies `airframe`'s parameters from the flight log `log` (a PX4
/// ULog or a CSV in quadtune's schema); returns identify.json's contents.
/// The search replays on `device` ("cpu", "gpu", "auto"; the same bits).
#[pyfunction]
#[pyo3(signature = (log, airframe, *, out=None, config=None, mass=None, device="cpu", adapter=None))]
pub fn identify<'py>(
    py: Python<'py>,
    log: PathBuf,
    airframe: String,
    out: Option<PathBuf>,
    config: Option<&Bound<'py, PyAny>>,
    mass: Option<f64>,
    device: &str,
    adapter: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let (config, config_text) = config_of(config)?;
    let req = IdentifyRequest {
        log,
        airframe,
        config,
        config_text,
        mass,
    };
    let device = DeviceSpec::of(device, None, adapter, None);
    let json = py.detach(|| {
        guard(|| {
            // The airframe and the [identify] table are the config: their
            // errors are ConfigError; the log's are ValueError.
            load(&req).map_err(Failure::config)?;
            let mut replayer = device.replayer()?;
            let (_, json) = run(&req, replayer.as_mut(), out.as_deref())?;
            Ok(serde_json::to_string(&json).map_err(anyhow::Error::from)?)
        })
    })?;
    py.import("json")?.call_method1("loads", (json,))
}

/// Flies the configured vehicle (its `[truth]` applied) through an exciting
/// flight and writes its log to `out` (`.ulg` or `.csv`); returns the
/// number of motor samples written.
#[pyfunction]
#[pyo3(signature = (out, config=None, *, preset=None, airframe=None, seconds=16.0, rate=None, state_rate=50.0, delay=1, clean=false))]
#[allow(clippy::too_many_arguments)]
pub fn synth_log(
    py: Python<'_>,
    out: PathBuf,
    config: Option<&Bound<'_, PyAny>>,
    preset: Option<String>,
    airframe: Option<String>,
    seconds: f64,
    rate: Option<f64>,
    state_rate: f64,
    delay: u32,
    clean: bool,
) -> PyResult<usize> {
    let source = config::source(config, preset)?;
    let req = SynthRequest {
        seconds,
        rate,
        state_rate,
        delay,
        clean,
    };
    let n = py.detach(|| {
        guard(|| {
            let chosen = Overrides {
                airframe,
                ..Overrides::default()
            };
            let cfg = config::load(&source, &chosen)?;
            Ok(write_synth_log(&cfg, &req, &out)?.motor_samples)
        })
    })?;
    Ok(n)
}
