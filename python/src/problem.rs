//! `quadtune.Problem`: the batch evaluator an ask/tell optimiser calls.
//!
//! The object owns one [`quadtune::engine::Problem`] (its backend: device,
//! pipelines, buffers) behind a mutex: Python threads may share it, each
//! call takes the lock with the GIL released, and the flights of one call
//! are one backend batch. `close()` drops the backend; nothing lives in a
//! global.

use crate::config;
use crate::conversions::Wrap;
use crate::errors::{guard, Failure};
use crate::interrupt;
use crate::points;
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use quadtune::engine::problem::{is_diverged, Flights};
use quadtune::engine::spec::{DeviceSpec, Overrides, ProblemSpec, ScenarioSet};
use quadtune::engine::{bad_input, Cascade, Families, SpaceKind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// What never changes after construction: read without the lock.
struct Meta {
    dim: usize,
    names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x0: Vec<f64>,
    inert: Vec<bool>,
    n_scenarios: usize,
    scenario_names: Vec<String>,
    device: String,
    space: String,
    aggregate: String,
    config: String,
    /// The spec (trained ANFIS included) as JSON: what a pickle carries.
    spec_json: String,
}

#[pyclass(module = "quadtune", frozen)]
pub struct Problem {
    meta: Meta,
    inner: Mutex<Option<quadtune::engine::Problem>>,
    /// The backend's stop flag, outside the lock: Ctrl-C sets it while a
    /// call holds the lock; each call clears it once it holds the lock.
    stop: Arc<AtomicUsize>,
}

fn build(spec: ProblemSpec) -> Result<(Meta, quadtune::engine::Problem), Failure> {
    let p = quadtune::engine::Problem::new(spec)?;
    let s = p.space();
    let meta = Meta {
        dim: s.dim(),
        names: p.names().to_vec(),
        lower: s.lower.clone(),
        upper: s.upper.clone(),
        x0: s.x0(),
        inert: s.inert(),
        n_scenarios: p.n_scenarios(),
        scenario_names: p.scenario_names().to_vec(),
        device: p.device(),
        space: s.kind.key().to_string(),
        aggregate: p.config().cost.aggregate.to_string(),
        config: p.config().to_toml(),
        spec_json: p.spec().to_json()?,
    };
    Ok((meta, p))
}

impl Problem {
    fn from_spec(py: Python<'_>, spec: ProblemSpec) -> PyResult<Problem> {
        let (meta, mut p) = py.detach(|| guard(|| build(spec)))?;
        let stop = Arc::new(AtomicUsize::new(0));
        p.set_stop(Some(stop.clone()));
        Ok(Problem {
            meta,
            inner: Mutex::new(Some(p)),
            stop,
        })
    }

    fn lock(&self) -> MutexGuard<'_, Option<quadtune::engine::Problem>> {
        // A panic mid-call (caught by `guard`) leaves no half-written state
        // the next call depends on: every batch rebuilds its inputs.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Checks X and flies it on scenarios `range` (all when None), GIL
    /// released, Ctrl-C answered within [`interrupt::SLICE`]: the checked
    /// points' flights.
    fn fly(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        clip: bool,
        channels: bool,
        range: Option<std::ops::Range<usize>>,
    ) -> PyResult<(points::Rows, Flights)> {
        let rows = points::extract(x, self.meta.dim)?;
        let range = range.unwrap_or(0..self.meta.n_scenarios);
        let data = &rows.data;
        let flights = interrupt::wait(py, Some(&self.stop), || {
            guard(|| {
                let mut g = self.lock();
                // A Ctrl-C that stopped the call before this one set it.
                self.stop.store(0, Ordering::SeqCst);
                let p = g.as_mut().ok_or_else(closed)?;
                let pts = p.points(data, clip)?;
                Ok(p.fly_scenarios(&pts, range, channels)?)
            })
        })?;
        Ok((rows, flights))
    }

    fn with<T>(&self, f: impl FnOnce(&quadtune::engine::Problem) -> T) -> PyResult<T> {
        let g = self.lock();
        let p = g.as_ref().ok_or_else(closed)?;
        Ok(f(p))
    }
}

fn closed() -> Failure {
    Failure::Input("this Problem is closed".into())
}

#[pymethods]
impl Problem {
    /// See `quadtune/__init__.pyi` for the documented signature.
    #[new]
    #[pyo3(signature = (config=None, *, preset=None, space=Wrap(SpaceKind::Scaling), device="auto", threads=None, adapter=None, ensemble=None, holdout=None, scenarios="training", aggregate=None, fis_dir=None, airframe=None, cascade=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        preset: Option<String>,
        space: Wrap<SpaceKind>,
        device: &str,
        threads: Option<usize>,
        adapter: Option<String>,
        ensemble: Option<usize>,
        holdout: Option<usize>,
        scenarios: &str,
        aggregate: Option<String>,
        fis_dir: Option<std::path::PathBuf>,
        airframe: Option<String>,
        cascade: Option<Wrap<Cascade>>,
    ) -> PyResult<Problem> {
        let source = config::source(config, preset)?;
        let overrides = Overrides {
            ensemble,
            holdout,
            aggregate,
            airframe,
            cascade: cascade.map(|c| c.0),
        };
        let space = space.0;
        let set: ScenarioSet = scenarios.parse().map_err(Failure::from)?;
        let device = DeviceSpec::of(device, threads, adapter, None);
        let spec = py.detach(|| {
            guard(|| {
                let cfg = config::load(&source, &overrides)?;
                let mut spec = ProblemSpec::new(&cfg, space, set, device);
                if let Some(dir) = &fis_dir {
                    let fam = Families::load_dir(dir).map_err(bad_input)?;
                    spec.fis = Some(fam.fis.to_vec());
                }
                Ok(spec)
            })
        })?;
        Problem::from_spec(py, spec)
    }

    /// Dimensions of the search space.
    #[getter]
    fn dim(&self) -> usize {
        self.meta.dim
    }

    #[getter]
    fn names(&self) -> Vec<String> {
        self.meta.names.clone()
    }

    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.meta.lower.clone().into_pyarray(py)
    }

    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.meta.upper.clone().into_pyarray(py)
    }

    #[getter]
    fn x0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.meta.x0.clone().into_pyarray(py)
    }

    #[getter]
    fn inert<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.meta.inert.clone().into_pyarray(py)
    }

    #[getter]
    fn n_scenarios(&self) -> usize {
        self.meta.n_scenarios
    }

    #[getter]
    fn scenario_names(&self) -> Vec<String> {
        self.meta.scenario_names.clone()
    }

    #[getter]
    fn device(&self) -> String {
        self.meta.device.clone()
    }

    #[getter]
    fn space(&self) -> String {
        self.meta.space.clone()
    }

    #[getter]
    fn aggregate(&self) -> String {
        self.meta.aggregate.clone()
    }

    /// The effective configuration as TOML (what `tune` writes as config.toml).
    #[getter]
    fn config(&self) -> String {
        self.meta.config.clone()
    }

    #[getter]
    fn closed(&self) -> bool {
        self.lock().is_none()
    }

    #[pyo3(signature = (x, *, per_scenario=false, diverged=None, clip=false))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        per_scenario: bool,
        diverged: Option<f64>,
        clip: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (rows, flights) = self.fly(py, x, clip, false, None)?;
        let s = self.meta.n_scenarios;
        if per_scenario {
            let v = self.with(|p| p.flight_costs(&flights.results, diverged))?;
            if rows.single {
                return Ok(v.into_pyarray(py).into_any());
            }
            let a = Array2::from_shape_vec((rows.n, s), v).map_err(shape_error)?;
            return Ok(a.into_pyarray(py).into_any());
        }
        let v = self.with(|p| p.costs(&flights.results, diverged))?;
        if rows.single {
            return Ok(v[0].into_pyobject(py)?.into_any());
        }
        Ok(v.into_pyarray(py).into_any())
    }

    #[pyo3(signature = (x, *, channels=false, diverged=None, clip=false))]
    fn evaluate_status<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        channels: bool,
        diverged: Option<f64>,
        clip: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (rows, flights) = self.fly(py, x, clip, channels, None)?;
        let (n, s) = (rows.n, self.meta.n_scenarios);
        let (costs, per_flight) = self.with(|p| {
            (
                p.costs(&flights.results, diverged),
                p.flight_costs(&flights.results, diverged),
            )
        })?;
        let div: Vec<bool> = flights.results.iter().map(is_diverged).collect();
        let steps: Vec<u32> = flights.results.iter().map(|f| f.steps_flown()).collect();
        let out = PyDict::new(py);
        out.set_item("cost", costs.into_pyarray(py))?;
        out.set_item(
            "flight_cost",
            Array2::from_shape_vec((n, s), per_flight)
                .map_err(shape_error)?
                .into_pyarray(py),
        )?;
        out.set_item(
            "diverged",
            Array2::from_shape_vec((n, s), div)
                .map_err(shape_error)?
                .into_pyarray(py),
        )?;
        out.set_item(
            "steps_flown",
            Array2::from_shape_vec((n, s), steps)
                .map_err(shape_error)?
                .into_pyarray(py),
        )?;
        if let Some(ch) = flights.channels {
            let flat: Vec<f64> = ch.iter().flatten().copied().collect();
            out.set_item(
                "itae",
                Array3::from_shape_vec((n, s, 6), flat)
                    .map_err(shape_error)?
                    .into_pyarray(py),
            )?;
        }
        Ok(out)
    }

    /// Flies X on scenarios start..stop only and returns the raw flights:
    /// (flight_cost (n, k) float64, diverged (n, k) bool, steps_flown (n, k)
    /// uint32). For `quadtune.ray`, whose driver aggregates blocks of
    /// (rows × scenarios) flown on several workers with `_aggregate`.
    #[pyo3(signature = (x, start, stop, *, clip=false))]
    fn _fly_block<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        start: usize,
        stop: usize,
        clip: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (rows, flights) = self.fly(py, x, clip, false, Some(start..stop))?;
        let k = stop.saturating_sub(start);
        let r = &flights.results;
        let cost: Vec<f64> = r.iter().map(|f| f.cost as f64).collect();
        let div: Vec<bool> = r.iter().map(is_diverged).collect();
        let steps: Vec<u32> = r.iter().map(|f| f.steps_flown()).collect();
        let n = rows.n;
        PyTuple::new(
            py,
            [
                Array2::from_shape_vec((n, k), cost)
                    .map_err(shape_error)?
                    .into_pyarray(py)
                    .into_any(),
                Array2::from_shape_vec((n, k), div)
                    .map_err(shape_error)?
                    .into_pyarray(py)
                    .into_any(),
                Array2::from_shape_vec((n, k), steps)
                    .map_err(shape_error)?
                    .into_pyarray(py)
                    .into_any(),
            ],
        )
    }

    /// X checked against the box (clip=True: clamped onto it) without
    /// flying it: (n, dim) float64, so a driver reports a bad row by its
    /// place in the whole X before splitting it.
    #[pyo3(signature = (x, *, clip=false))]
    fn _check<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        clip: bool,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let rows = points::extract(x, self.meta.dim)?;
        let checked = guard(|| {
            let g = self.lock();
            let p = g.as_ref().ok_or_else(closed)?;
            Ok(p.points(&rows.data, clip)?)
        })?;
        let flat: Vec<f64> = checked.into_iter().flatten().collect();
        Ok(Array2::from_shape_vec((rows.n, self.meta.dim), flat)
            .map_err(shape_error)?
            .into_pyarray(py))
    }

    /// The spec (settings and trained ANFIS) as JSON, as a pickle carries it.
    fn _spec(&self) -> String {
        self.meta.spec_json.clone()
    }

    /// Frees the backend (device, buffers); later calls raise ValueError.
    fn close(&self, py: Python<'_>) {
        let taken = py.detach(|| self.lock().take());
        drop(taken);
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, py: Python<'_>, _args: &Bound<'_, PyTuple>) -> bool {
        self.close(py);
        false
    }

    /// Pickles the settings and the trained ANFIS (not the device): the
    /// rebuilt Problem opens its own backend and flies the same bits.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let module = py.import("quadtune._quadtune")?;
        Ok((
            module.getattr("_rebuild_problem")?,
            (self.meta.spec_json.clone(),),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "quadtune.Problem(space='{}', dim={}, n_scenarios={}, aggregate='{}', device='{}'{})",
            self.meta.space,
            self.meta.dim,
            self.meta.n_scenarios,
            self.meta.aggregate,
            self.meta.device,
            if self.closed() { ", closed" } else { "" }
        )
    }
}

fn shape_error(e: numpy::ndarray::ShapeError) -> PyErr {
    PyValueError::new_err(format!("internal shape error: {e}"))
}

/// Unpickles a [`Problem`] from its spec; a worker may fly it on its own
/// device (`device`, `threads`, `adapter`, `adapter_index`: where given,
/// they replace the pickled ones).
#[pyfunction]
#[pyo3(signature = (spec, *, device=None, threads=None, adapter=None, adapter_index=None))]
pub fn _rebuild_problem(
    py: Python<'_>,
    spec: &str,
    device: Option<String>,
    threads: Option<usize>,
    adapter: Option<String>,
    adapter_index: Option<usize>,
) -> PyResult<Problem> {
    let mut spec = ProblemSpec::from_json(spec).map_err(Failure::from)?;
    if let Some(d) = device {
        spec.device.device = d;
    }
    if let Some(t) = threads {
        spec.device.threads = t;
    }
    if adapter.is_some() {
        spec.device.adapter = adapter;
    }
    if adapter_index.is_some() {
        spec.device.adapter_index = adapter_index;
    }
    Problem::from_spec(py, spec)
}

/// Each point's cost from its flights' costs and divergences, (n, S)
/// blocks gathered from several workers: the library's aggregation (the
/// swarm's), never a numpy re-sum.
#[pyfunction]
#[pyo3(signature = (aggregate, flight_cost, diverged, diverged_value=None))]
pub fn _aggregate<'py>(
    py: Python<'py>,
    aggregate: &str,
    flight_cost: numpy::PyReadonlyArray2<'py, f64>,
    diverged: numpy::PyReadonlyArray2<'py, bool>,
    diverged_value: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let agg: quadtune::engine::Aggregate = aggregate
        .parse()
        .map_err(|e| Failure::Input(format!("aggregate: {e}")))?;
    let (c, d) = (flight_cost.as_array(), diverged.as_array());
    if c.shape() != d.shape() {
        return Err(PyValueError::new_err(
            "flight_cost and diverged differ in shape",
        ));
    }
    let s = c.shape()[1];
    let flights: Vec<quadtune::engine::FlightResult> = c
        .iter()
        .zip(d.iter())
        .map(|(&cost, &div)| quadtune::engine::FlightResult {
            cost: cost as f32,
            status: if div {
                quadtune::engine::Status::Diverged as u32
            } else {
                quadtune::engine::Status::Finished as u32
            },
            step: 0,
            diverged_at: 0,
        })
        .collect();
    Ok(quadtune::engine::problem::costs(agg, s, &flights, diverged_value).into_pyarray(py))
}

/// Every GPU adapter wgpu sees, in `quadtune adapters`' order: index,
/// name, backend, device_type, pci_bus_id.
#[pyfunction]
pub fn _adapters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let list = py.detach(|| quadtune::engine::adapters(None));
    list.iter()
        .enumerate()
        .map(|(i, a)| {
            let d = PyDict::new(py);
            d.set_item("index", i)?;
            d.set_item("name", &a.name)?;
            d.set_item("backend", &a.backend)?;
            d.set_item("device_type", &a.device_type)?;
            d.set_item("pci_bus_id", &a.pci_bus_id)?;
            Ok(d)
        })
        .collect()
}
