//! More of the command line as functions: `simulate`, `tune`,
//! `default_config` — the same library code paths as `quadtune simulate`,
//! `quadtune tune` and `quadtune config`.

use crate::config;
use crate::conversions::Wrap;
use crate::errors::{guard, Failure};
use crate::interrupt;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadtune::engine::spec::{DeviceSpec, Overrides};
use quadtune::engine::{
    self as engine, Cascade, Controller, OptimizerKind, SpaceKind, TuneOverrides,
};
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

/// The embedded defaults, commented: every key with its unit and source.
#[pyfunction]
pub fn default_config() -> &'static str {
    engine::DEFAULT_TOML
}

fn column<'py>(py: Python<'py>, v: impl Iterator<Item = f32>) -> Bound<'py, PyArray1<f64>> {
    v.map(|x| x as f64).collect::<Vec<f64>>().into_pyarray(py)
}

/// One recorded flight: the columns `t` (s), the absolute state `x y z`
/// (m), `phi theta psi` (rad), `vx vy vz` (m/s), `p q r` (rad/s), rotor
/// speeds `omega1`…`omega4` (rad/s), the references `x_ref y_ref z_ref
/// psi_ref` and their prefiltered values `x_filt`…, plus `metrics` per
/// channel, `cost`, `status`, `controller`, `scenario`.
#[pyfunction]
#[pyo3(signature = (config=None, controller=None, point=None, space=Wrap(SpaceKind::Scaling), scenario=None, *, preset=None, tune_dir=None, fis_dir=None, payload=None, payload_at=None, airframe=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    controller: Option<Wrap<Controller>>,
    point: Option<&Bound<'py, PyAny>>,
    space: Wrap<SpaceKind>,
    scenario: Option<String>,
    preset: Option<String>,
    tune_dir: Option<PathBuf>,
    fis_dir: Option<PathBuf>,
    payload: Option<f64>,
    payload_at: Option<f64>,
    airframe: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    // A tune output flies on its own config.toml unless another is given.
    let named = !config.is_none_or(|c| c.is_none()) || preset.is_some() || airframe.is_some();
    let chosen = Overrides {
        airframe,
        ..Overrides::default()
    };
    let source = config::source(config, preset)?;
    let point = match point {
        Some(p) if !p.is_none() => {
            let v: Vec<f64> = py
                .import("numpy")?
                .call_method1("asarray", (p, "float64"))?
                .call_method0("ravel")?
                .call_method0("tolist")?
                .extract()?;
            Some(v)
        }
        _ => None,
    };
    // Ctrl-C answers at once: one flight has nothing to stop or leave
    // half-written, so its thread is let finish on its own.
    let sim = interrupt::wait_detached(py, move || {
        guard(|| {
            let given = (tune_dir.is_none() || named)
                .then(|| config::load(&source, &chosen))
                .transpose()?;
            let cfg = engine::simulate::flight_config(tune_dir.as_deref(), given)?;
            let req = engine::simulate::Request {
                controller: controller.map(|c| c.0),
                point: point.as_deref(),
                space: Some(space.0),
                from: tune_dir.as_deref(),
                robust: false,
                fis_dir: fis_dir.as_deref(),
                scenario: scenario.as_deref(),
                payload,
                payload_at,
            };
            Ok(engine::simulate::simulate(&cfg, &req)?)
        })
    })?;
    let s = &sim.flight.samples;
    let out = PyDict::new(py);
    out.set_item("t", column(py, s.iter().map(|x| x.t)))?;
    for (i, name) in [
        "x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
    ]
    .iter()
    .enumerate()
    {
        out.set_item(*name, column(py, s.iter().map(|x| x.state[i])))?;
    }
    for i in 0..4 {
        out.set_item(
            format!("omega{}", i + 1),
            column(py, s.iter().map(|x| x.rotor[i])),
        )?;
    }
    for (i, axis) in engine::REFERENCE_AXES.iter().enumerate() {
        out.set_item(
            format!("{axis}_ref"),
            column(py, s.iter().map(|x| x.raw[i])),
        )?;
        out.set_item(
            format!("{axis}_filt"),
            column(py, s.iter().map(|x| x.pref[i])),
        )?;
    }
    let metrics = PyDict::new(py);
    for (ch, m) in &sim.metrics {
        let d = PyDict::new(py);
        d.set_item("overshoot_pct", m.overshoot_pct)?;
        d.set_item("rise_time_s", m.rise_time_s)?;
        d.set_item("settling_time_s", m.settling_time_s)?;
        d.set_item("itae", m.itae)?;
        metrics.set_item(*ch, d)?;
    }
    out.set_item("metrics", metrics)?;
    out.set_item("cost", sim.flight.last.cost as f64)?;
    out.set_item("status", sim.status())?;
    out.set_item("controller", sim.controller.key())?;
    out.set_item("scenario", &sim.scenario)?;
    Ok(out)
}

/// The whole paper (`quadtune tune`), or a firmware cascade's tune when the
/// config flies one: returns results.json's contents as a dict; writes the
/// CLI's whole output into `out` when given.
#[pyfunction]
#[pyo3(signature = (config=None, out=None, *, preset=None, device="auto", threads=None, adapter=None, log=false, particles=None, iterations=None, seed=None, optimizer=None, space=None, ensemble=None, holdout=None, airframe=None, cascade=None, max_time=None, resume=false, _fan_out=None, _backend_name=None))]
#[allow(clippy::too_many_arguments)]
pub fn tune<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
    preset: Option<String>,
    device: &str,
    threads: Option<usize>,
    adapter: Option<String>,
    log: bool,
    particles: Option<usize>,
    iterations: Option<usize>,
    seed: Option<u64>,
    optimizer: Option<Wrap<OptimizerKind>>,
    space: Option<Vec<Wrap<SpaceKind>>>,
    ensemble: Option<usize>,
    holdout: Option<usize>,
    airframe: Option<String>,
    cascade: Option<Wrap<Cascade>>,
    max_time: Option<f64>,
    resume: bool,
    _fan_out: Option<Py<PyAny>>,
    _backend_name: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let source = config::source(config, preset)?;
    let max_time = match max_time {
        Some(s) if !(s > 0.0 && s.is_finite()) => {
            return Err(Failure::Input(format!(
                "max_time must be a positive number of seconds, got {s}"
            ))
            .into())
        }
        s => s.map(std::time::Duration::from_secs_f64),
    };
    if (max_time.is_some() || resume) && out.is_none() {
        return Err(Failure::Input(
            "max_time and resume need out= (the checkpoints are kept there)".into(),
        )
        .into());
    }
    let overrides = TuneOverrides {
        particles,
        iterations,
        seed,
        optimizer: optimizer.map(|o| o.0),
        spaces: space.unwrap_or_default().into_iter().map(|s| s.0).collect(),
        ensemble,
        holdout,
        prune: None,
    };
    let device = DeviceSpec::of(device, threads, adapter, None);
    // Ctrl-C sets the stop flag: the swarm stops mid-batch, its last
    // checkpoint complete (as the CLI's tune on SIGINT), before Python
    // sees KeyboardInterrupt.
    let stop = Arc::new(AtomicUsize::new(0));
    let json = interrupt::wait(py, Some(&stop), || {
        guard(|| {
            let chosen = Overrides {
                airframe,
                cascade: cascade.map(|c| c.0),
                ..Overrides::default()
            };
            let mut cfg = config::load(&source, &chosen)?;
            overrides.apply(&mut cfg);
            cfg.validate().map_err(Failure::config)?;
            let mut backend = match _fan_out {
                Some(f) => remote_backend(f, _backend_name.unwrap_or_else(|| "remote".into())),
                None => device.open()?,
            };
            let mut logger = engine::LogObserver::new(std::io::stdout());
            let mut observers: Vec<&mut dyn engine::Observer<dyn engine::SolverState>> = Vec::new();
            if log {
                observers.push(&mut logger);
            }
            let job = engine::tune::Job {
                out: out.as_deref(),
                resume,
                max_time,
                stop: Some(stop.clone()),
                ..Default::default()
            };
            // A firmware cascade is tuned in its own space (the paper's
            // ANFIS steps do not apply); its results.json is its own.
            if cfg.controller.cascade != Cascade::Paper {
                let tuned =
                    engine::tune::tune_firmware(&cfg, backend.as_mut(), &job, &mut observers)?;
                return Ok(tuned.results.to_json()?);
            }
            let tuned = engine::tune::tune(&cfg, backend.as_mut(), &job, &mut observers)?;
            Ok(tuned.results.to_json()?)
        })
    })?;
    py.import("json")?.call_method1("loads", (json,))
}

/// The gains `quadtune bench` flies for `n` particles, as an (n, 12) block
/// of the scaling space (for python/benches/boundary.py: the same batch).
#[pyfunction]
pub fn _bench_points<'py>(py: Python<'py>, n: usize) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let flat: Vec<f64> = engine::bench_swarm(n, 7)
        .iter()
        .flatten()
        .map(|g| *g as f64)
        .collect();
    let a = numpy::ndarray::Array2::from_shape_vec((n, engine::SCALING_GAINS), flat)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// A backend whose batches go to the Python callable `fan_out(scenarios:
/// bytes, gains: bytes, controllers: bytes, full: bool) -> bytes` (the Ray
/// driver), called with the GIL held.
fn remote_backend(fan_out: Py<PyAny>, name: String) -> Box<dyn engine::Backend + Send> {
    use pyo3::types::PyBytes;
    Box::new(engine::remote::RemoteBackend::new(
        name,
        Box::new(move |b| {
            Python::attach(|py| -> PyResult<Vec<u8>> {
                let r = fan_out.call1(
                    py,
                    (
                        PyBytes::new(py, b.scenarios),
                        PyBytes::new(py, b.gains),
                        PyBytes::new(py, b.controllers),
                        b.full,
                    ),
                )?;
                Ok(r.extract::<Vec<u8>>(py)?)
            })
            .map_err(|e| anyhow::anyhow!("{e}"))
        }),
    ))
}

/// A bare backend a worker flies encoded batches on (`quadtune.ray`).
#[pyclass(module = "quadtune", frozen)]
pub struct Backend {
    inner: std::sync::Mutex<Option<Box<dyn engine::Backend + Send>>>,
    name: String,
}

#[pymethods]
impl Backend {
    #[new]
    #[pyo3(signature = (device="auto", threads=None, adapter=None, adapter_index=None))]
    fn new(
        py: Python<'_>,
        device: &str,
        threads: Option<usize>,
        adapter: Option<String>,
        adapter_index: Option<usize>,
    ) -> PyResult<Backend> {
        let spec = DeviceSpec::of(device, threads, adapter, adapter_index);
        let b = py.detach(|| guard(|| Ok(spec.open()?)))?;
        Ok(Backend {
            name: b.describe(),
            inner: std::sync::Mutex::new(Some(b)),
        })
    }

    #[getter]
    fn device(&self) -> String {
        self.name.clone()
    }

    /// Flies an encoded batch; returns its outcomes' bytes in pair order.
    fn fly<'py>(
        &self,
        py: Python<'py>,
        scenarios: Vec<u8>,
        gains: Vec<u8>,
        controllers: Vec<u8>,
        full: bool,
    ) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let out = py.detach(|| {
            guard(|| {
                let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
                let b = g
                    .as_mut()
                    .ok_or_else(|| Failure::Input("this Backend is closed".into()))?;
                let batch = engine::remote::EncodedBatch {
                    scenarios: &scenarios,
                    gains: &gains,
                    controllers: &controllers,
                    full,
                };
                Ok(engine::remote::fly_encoded(b.as_mut(), &batch)?)
            })
        })?;
        Ok(pyo3::types::PyBytes::new(py, &out))
    }

    fn close(&self, py: Python<'_>) {
        let b = py.detach(|| self.inner.lock().unwrap_or_else(|e| e.into_inner()).take());
        drop(b);
    }
}

/// (bytes of one particle's gains, bytes of one particle's controller).
#[pyfunction]
pub fn _record_sizes() -> (usize, usize) {
    engine::remote::record_sizes()
}
