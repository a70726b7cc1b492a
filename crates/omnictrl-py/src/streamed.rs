//! Runs without a log: a run's metrics (and error envelope) streamed in the
//! core, and many runs at once on the core's SIMD lanes.

use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use omnictrl_core::baselines::CascadeState;
use omnictrl_core::batch::{
    shareable, simulate_metrics as batch_metrics, simulate_trace, BatchMetrics, BatchRun, Isa, Run as BatchInput,
    Shared,
};
use omnictrl_core::metrics::simulate_metrics as run_streamed;
use omnictrl_core::metrics::{Accumulator, ErrorSampler, MetricsSpec, RunMetrics, DEFAULT_RMS_WINDOW};
use omnictrl_core::noise::Signals;
use omnictrl_core::reference::{Disturbance, Reference, SinusoidSum, Trajectory};
use omnictrl_core::sim::Summary;
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{Controller, TrackingController};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList};

use crate::config::{core_error, section, BoundsCfg, ConfigError};
use crate::{setup, Law, Setup};

/// Runs one law through the core's simulator, streaming its rows into the metrics.
#[allow(clippy::too_many_arguments)]
fn run_metrics<C, R, D>(
    s: &Setup,
    law: &C,
    reference: &R,
    disturbance: &D,
    noise: &Signals,
    state: &mut C::State,
    metrics: &MetricsSpec,
    sampler: Option<&mut ErrorSampler<'_>>,
) -> Result<RunMetrics, omnictrl_core::Error>
where
    C: TrackingController<f64>,
    R: Trajectory<f64>,
    D: Disturbance<f64>,
{
    run_streamed(
        &s.plant,
        law,
        reference,
        disturbance,
        noise,
        &s.faults,
        &s.spec,
        &s.q0,
        &s.v0,
        state,
        metrics,
        sampler,
    )
    .map(|(_, m)| m)
}

/// Runs a config without a log: its metrics, and `|q - q_r|` at `t_grid` if given.
fn streamed(
    py: Python<'_>,
    config: &Bound<'_, PyDict>,
    rms_window: f64,
    t_grid: Option<&[f64]>,
) -> PyResult<(RunMetrics, Vec<[f64; 3]>)> {
    if rms_window.is_nan() || rms_window <= 0.0 {
        return Err(PyValueError::new_err(format!("rms_window must be > 0 s, got {rms_window}")));
    }
    let s = setup(config)?;
    let bounds: BoundsCfg = section(config, "controller")?;
    let spec = MetricsSpec::for_run(&s.spec, bounds.b1.0, bounds.b2.0, rms_window);
    let reference = s.reference.get()?;
    let (disturbance, noise) = (s.disturbance, s.noise);
    let times = t_grid.unwrap_or(&[]);
    let mut envelope = vec![[f64::NAN; 3]; times.len()];
    let mut sampler = ErrorSampler::new(times, &mut envelope).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let metrics = py.detach(|| {
        let sampler = t_grid.map(|_| &mut sampler);
        match &s.law {
            Law::Paper(c) => run_metrics(&s, c, &reference, &disturbance, &noise, &mut s.state.clone(), &spec, sampler),
            Law::PaperF32 { ctrl, .. } => {
                run_metrics(&s, ctrl, &reference, &disturbance, &noise, &mut s.state.cast(), &spec, sampler)
            }
            Law::ComputedTorque(c) => run_metrics(&s, c, &reference, &disturbance, &noise, &mut (), &spec, sampler),
            Law::SlidingMode(c) => run_metrics(&s, c, &reference, &disturbance, &noise, &mut (), &spec, sampler),
            Law::CascadePi(c) => {
                run_metrics(&s, c, &reference, &disturbance, &noise, &mut CascadeState::default(), &spec, sampler)
            }
        }
    });
    Ok((metrics.map_err(core_error)?, envelope))
}

/// A float of the metrics dict: `None` when it is not finite.
fn clean(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The metrics as the dict `omnictrl.analysis.metrics.compute` returns: the
/// same keys in the same order, lists per axis (3 values) or per wheel (one
/// value per wheel of the robot, `m.wheels`), `None` for a non-finite value.
fn metrics_dict<'py>(py: Python<'py>, m: &RunMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let list = |v: &[f64; 3]| v.map(clean).to_vec();
    let n = m.wheels.min(MAX_WHEELS);
    let wheels = |v: &[f64; MAX_WHEELS]| v[..n].iter().map(|&x| clean(x)).collect::<Vec<_>>();
    d.set_item("duration_s", clean(m.duration_s))?;
    d.set_item("e1_max_abs", list(&m.e1_max_abs))?;
    d.set_item("e2_max_abs", list(&m.e2_max_abs))?;
    d.set_item("margin1_min", list(&m.margin1_min))?;
    d.set_item("margin2_min", list(&m.margin2_min))?;
    d.set_item("margin_min", clean(m.margin_min))?;
    d.set_item("constraint_held", m.constraint_held)?;
    d.set_item("first_violation_t", m.first_violation_t)?;
    d.set_item("first_invalid_t", m.first_invalid_t)?;
    d.set_item("own_constraint_held", m.own_constraint_held)?;
    d.set_item("own_violation_rows", m.own_violation_rows)?;
    d.set_item("true_bounds_held", m.true_bounds_held)?;
    d.set_item("true_violation_rows", m.true_violation_rows)?;
    d.set_item("true_violation_time_s", clean(m.true_violation_time_s))?;
    d.set_item("first_true_violation_t", m.first_true_violation_t)?;
    d.set_item("finite", m.finite)?;
    d.set_item("tracking_error_max_abs", list(&m.tracking_error_max_abs))?;
    d.set_item("velocity_error_max_abs", list(&m.velocity_error_max_abs))?;
    d.set_item("rms_error_last", list(&m.rms_error_last))?;
    d.set_item("rms_error_last_total", clean(m.rms_error_last_total))?;
    d.set_item("rms_window_s", clean(m.rms_window_s))?;
    d.set_item("iae", list(&m.iae))?;
    d.set_item("iae_total", clean(m.iae_total))?;
    d.set_item("ise", list(&m.ise))?;
    d.set_item("ise_total", clean(m.ise_total))?;
    d.set_item("itae", list(&m.itae))?;
    d.set_item("itae_total", clean(m.itae_total))?;
    d.set_item("tau_max_abs", wheels(&m.tau_max_abs))?;
    d.set_item("tau_peak", clean(m.tau_peak))?;
    d.set_item("tau_min_observed", wheels(&m.tau_min_observed))?;
    d.set_item("tau_max_observed", wheels(&m.tau_max_observed))?;
    d.set_item("sat_fraction", clean(m.sat_fraction))?;
    d.set_item("sat_fraction_wheel", wheels(&m.sat_fraction_wheel))?;
    d.set_item("control_energy", clean(m.control_energy))?;
    d.set_item("chattering", clean(m.chattering))?;
    Ok(d)
}

/// Runs a closed-loop simulation without a log; returns its metrics, the
/// dict `omnictrl.analysis.metrics.compute` returns for the logged run.
#[pyfunction]
#[pyo3(signature = (config, rms_window=DEFAULT_RMS_WINDOW))]
pub(crate) fn simulate_metrics<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    rms_window: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, _) = streamed(py, config, rms_window, None)?;
    metrics_dict(py, &m)
}

/// `(metrics, envelope)` of a run without a log: its metrics as
/// [`simulate_metrics`] and `|q - q_r|` at the times `t_grid` (finite,
/// non-decreasing), shape `(len(t_grid), 3)`, as `numpy.interp` gives it
/// from the logged rows.
#[pyfunction]
#[pyo3(signature = (config, t_grid, rms_window=DEFAULT_RMS_WINDOW))]
pub(crate) fn simulate_metrics_envelope<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t_grid: PyReadonlyArray1<'py, f64>,
    rms_window: f64,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyArray2<f64>>)> {
    let times: Vec<f64> = t_grid.as_array().iter().copied().collect();
    let (m, envelope) = streamed(py, config, rms_window, Some(&times))?;
    let flat: Vec<f64> = envelope.iter().flatten().copied().collect();
    let array = flat.into_pyarray(py).reshape([times.len(), 3])?;
    Ok((metrics_dict(py, &m)?, array))
}

/// The paper's controller of `s` if the run can go on the lanes: the
/// paper's law in f64, on any robot of 3 to 8 wheels and either allocation,
/// with any of the core's faults (a failing wheel too); any other run goes
/// alone, through the scalar simulator. The runs of one batch share their
/// wheel count and their faults' schedule ([`batches`]).
fn on_lanes(s: &Setup) -> Option<&Controller<f64>> {
    let Law::Paper(c) = &s.law else { return None };
    shareable(c, c).then_some(c)
}

/// Indices of `setups` in batches whose runs can share lanes ([`on_lanes`])
/// with the same law variants, reference, disturbance (and its noise),
/// timing and faults' schedule (the runs of a fault study's cell, which
/// differ by their seed). Every other run is a batch of its own.
fn batches(setups: &[Setup]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, s) in setups.iter().enumerate() {
        let Some(c) = on_lanes(s) else {
            groups.push(vec![i]);
            continue;
        };
        let joins = |g: &Vec<usize>| {
            let r = &setups[g[0]];
            on_lanes(r).is_some_and(|rc| shareable(rc, c))
                && r.plant.n_wheels() == s.plant.n_wheels()
                && r.reference == s.reference
                && r.disturbance == s.disturbance
                && r.noise.disturbance == s.noise.disturbance
                && r.spec == s.spec
                && r.faults.schedule_differs(&s.faults).is_none()
        };
        match groups.iter_mut().find(|g| joins(g)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The disturbance of a config, as the core evaluates it.
type BatchDisturbance = SinusoidSum<f64>;

/// Calls `f` with the lanes' inputs of one batch of [`batches`] (its runs of
/// the paper's law in f64) and what they share.
fn with_batch<R>(
    setups: &[Setup],
    batch: &[usize],
    f: impl FnOnce(&[BatchInput<'_, f64>], Shared<'_, f64, Reference<'_, f64>, BatchDisturbance>) -> R,
) -> PyResult<R> {
    let s0 = &setups[batch[0]];
    let reference = s0.reference.get()?;
    let disturbance = s0.disturbance;
    let runs: Vec<BatchInput<'_, f64>> = batch
        .iter()
        .filter_map(|&i| {
            let s = &setups[i];
            let c = on_lanes(s)?;
            let noise = s.noise.measurement;
            let faults = (!s.faults.is_none()).then_some(&s.faults);
            Some(BatchInput { plant: &s.plant, controller: c, q0: s.q0, v0: s.v0, state: s.state, noise, faults })
        })
        .collect();
    Ok(f(
        &runs,
        Shared {
            reference: &reference,
            disturbance: &disturbance,
            noise: s0.noise.disturbance.as_ref(),
            spec: &s0.spec,
        },
    ))
}

/// The instruction set named `isa`, if this CPU and build have it.
fn parse_isa(isa: &str) -> PyResult<Isa> {
    let choice = Isa::ALL.into_iter().find(|i| i.name() == isa).ok_or_else(|| {
        PyValueError::new_err(format!("isa = {isa:?}: allowed: \"auto\", \"avx512\", \"avx2\", \"scalar\""))
    })?;
    if !choice.available() {
        return Err(PyValueError::new_err(format!("isa = {isa:?}: this CPU or build does not have it")));
    }
    Ok(choice)
}

/// `(trace, width)` of many runs on the lanes: pose and applied torque of
/// every row of every config, shape `(len(configs), rows, 6)` as `[x, y,
/// theta, tau_1, tau_2, tau_3]`, and the widest lane vector used. Every
/// config must be of the paper's law in f64 with the same timing; those
/// that share their law's variants, reference and disturbance go in
/// lockstep (`isa` as [`simulate_batch`]).
#[pyfunction]
#[pyo3(signature = (configs, isa="auto"))]
pub(crate) fn simulate_batch_trace<'py>(
    py: Python<'py>,
    configs: Vec<Bound<'py, PyDict>>,
    isa: &str,
) -> PyResult<(Bound<'py, PyArray3<f64>>, usize)> {
    let isa = parse_isa(isa)?;
    let setups = configs.iter().map(|c| setup(c)).collect::<PyResult<Vec<_>>>()?;
    let Some(first) = setups.first() else {
        return Err(PyValueError::new_err("configs: at least one config is needed"));
    };
    for (i, s) in setups.iter().enumerate() {
        if !matches!(s.law, Law::Paper(_)) {
            return Err(PyValueError::new_err(format!(
                "configs[{i}]: the lanes run the paper's law (controller.law = \"blf-dsc\") in f64"
            )));
        }
        if s.spec != first.spec {
            return Err(PyValueError::new_err(format!(
                "configs[{i}].sim: every config needs the timing of configs[0]"
            )));
        }
    }
    let rows = first.spec.n_steps + 1;
    let mut trace = vec![[0.0; 6]; setups.len() * rows];
    let mut width = 1;
    for batch in batches(&setups) {
        let mut part = vec![[0.0; 6]; batch.len() * rows];
        let used =
            py.detach(|| with_batch(&setups, &batch, |runs, shared| simulate_trace(isa, runs, shared, &mut part)))?;
        width = width.max(used.map_err(core_error)?);
        for (j, &i) in batch.iter().enumerate() {
            trace[i * rows..(i + 1) * rows].copy_from_slice(&part[j * rows..(j + 1) * rows]);
        }
    }
    let flat: Vec<f64> = trace.iter().flatten().copied().collect();
    Ok((flat.into_pyarray(py).reshape([setups.len(), rows, 6])?, width))
}

/// `(metrics, envelope, width)` of many runs without their logs: the
/// metrics dict of [`simulate_metrics`] for each config, `|q - q_r|` at the
/// times `t_grid` for each (shape `(len(configs), len(t_grid), 3)`, `None`
/// without `t_grid`), and the widest lane vector used (1 when every run
/// went alone). Runs of the paper's law in f64 (any robot, either
/// allocation) that share their wheel count, law's variants, reference,
/// disturbance, timing and faults' schedule (their seeds may differ) go in
/// lockstep on SIMD lanes (`isa`: `"auto"`, `"avx512"`, `"avx2"` or
/// `"scalar"`); the others (any other law) one by one through the scalar
/// simulator. Each run's figures are those it has alone.
#[pyfunction]
#[pyo3(signature = (configs, rms_window=DEFAULT_RMS_WINDOW, t_grid=None, isa="auto"))]
#[allow(clippy::type_complexity)]
pub(crate) fn simulate_batch<'py>(
    py: Python<'py>,
    configs: Vec<Bound<'py, PyDict>>,
    rms_window: f64,
    t_grid: Option<PyReadonlyArray1<'py, f64>>,
    isa: &str,
) -> PyResult<(Vec<Bound<'py, PyDict>>, Option<Bound<'py, PyArray3<f64>>>, usize)> {
    let isa = parse_isa(isa)?;
    check_window(rms_window)?;
    let times: Option<Vec<f64>> = t_grid.map(|t| t.as_array().iter().copied().collect());
    let setups = configs.iter().map(|c| setup(c)).collect::<PyResult<Vec<_>>>()?;
    let (results, envelope, width) = run_setups(py, &configs, &setups, rms_window, times.as_deref(), isa)?;
    let dicts = results.iter().map(|m| metrics_dict(py, m)).collect::<PyResult<Vec<_>>>()?;
    Ok((dicts, envelope_array(py, envelope, times.as_deref(), setups.len())?, width))
}

/// `(metrics, envelope, width, refused)` of `runs` runs of one config with a
/// few of its values set per run, without their logs. `overrides` holds
/// `(path, values)`: `path` the keys of a value in `config` (`["plant",
/// "m"]`, `["measurement_noise", "seed"]`), `values` its value in each run,
/// shape `(runs,)` of floats or of unsigned integers (a number per run) or
/// `(runs, k)` of floats (a list of k numbers per run). Run `i` is `config`
/// with row `i` of every override set, built and checked by the core as
/// [`simulate_batch`] builds a config (a mass not > 0, an initial error
/// outside the barrier's bounds...); a run the core refuses is not run:
/// its metrics are `None`, its envelope NaN and `refused[i]` the
/// `ConfigError` (else `None`). The other runs go as in [`simulate_batch`].
#[pyfunction]
#[pyo3(signature = (config, runs, overrides, rms_window=DEFAULT_RMS_WINDOW, t_grid=None, isa="auto"))]
#[allow(clippy::type_complexity)]
pub(crate) fn simulate_batch_overrides<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    runs: usize,
    overrides: Vec<(Vec<String>, Bound<'py, PyAny>)>,
    rms_window: f64,
    t_grid: Option<PyReadonlyArray1<'py, f64>>,
    isa: &str,
) -> PyResult<(Vec<Option<Bound<'py, PyDict>>>, Option<Bound<'py, PyArray3<f64>>>, usize, Vec<Option<PyErr>>)> {
    let isa = parse_isa(isa)?;
    check_window(rms_window)?;
    let times: Option<Vec<f64>> = t_grid.map(|t| t.as_array().iter().copied().collect());
    let columns =
        overrides.iter().map(|(path, values)| Column::of(path, values, runs)).collect::<PyResult<Vec<_>>>()?;
    let (mut configs, mut setups, mut lanes) = (Vec::new(), Vec::new(), Vec::new());
    let mut refused: Vec<Option<PyErr>> = (0..runs).map(|_| None).collect();
    for (i, slot) in refused.iter_mut().enumerate() {
        let lane = config.copy()?;
        for (column, (path, _)) in columns.iter().zip(&overrides) {
            set_path(&lane, path, column.value(py, i)?)?;
        }
        match setup(&lane) {
            Ok(s) => {
                configs.push(lane);
                setups.push(s);
                lanes.push(i);
            }
            Err(e) if e.is_instance_of::<ConfigError>(py) => *slot = Some(e),
            Err(e) => return Err(e),
        }
    }
    let (results, envelope, width) = run_setups(py, &configs, &setups, rms_window, times.as_deref(), isa)?;
    let n_times = times.as_ref().map_or(0, Vec::len);
    let mut dicts: Vec<Option<Bound<'py, PyDict>>> = (0..runs).map(|_| None).collect();
    let mut all = vec![[f64::NAN; 3]; runs * n_times];
    for (j, &i) in lanes.iter().enumerate() {
        dicts[i] = Some(metrics_dict(py, &results[j])?);
        all[i * n_times..(i + 1) * n_times].copy_from_slice(&envelope[j * n_times..(j + 1) * n_times]);
    }
    Ok((dicts, envelope_array(py, all, times.as_deref(), runs)?, width, refused))
}

/// The values of one override, one per run.
enum Column<'py> {
    Floats(PyReadonlyArray1<'py, f64>),
    Integers(PyReadonlyArray1<'py, u64>),
    Rows(PyReadonlyArray2<'py, f64>),
}

impl<'py> Column<'py> {
    fn of(path: &[String], values: &Bound<'py, PyAny>, runs: usize) -> PyResult<Self> {
        let name = path.join(".");
        let column = if let Ok(v) = values.extract::<PyReadonlyArray1<'py, f64>>() {
            Column::Floats(v)
        } else if let Ok(v) = values.extract::<PyReadonlyArray1<'py, u64>>() {
            Column::Integers(v)
        } else if let Ok(v) = values.extract::<PyReadonlyArray2<'py, f64>>() {
            Column::Rows(v)
        } else {
            return Err(PyValueError::new_err(format!(
                "overrides {name}: expected an array of shape (runs,) of float64 or uint64, or (runs, k) of float64"
            )));
        };
        let given = match &column {
            Column::Floats(v) => v.len(),
            Column::Integers(v) => v.len(),
            Column::Rows(v) => v.shape()[0],
        };
        if given != runs || path.is_empty() {
            return Err(PyValueError::new_err(format!(
                "overrides {name}: expected a non-empty path and {runs} rows, got {given}"
            )));
        }
        Ok(column)
    }

    /// The value of run `i`: a float, an integer or a list of floats.
    fn value(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Column::Floats(v) => PyFloat::new(py, v.as_array()[i]).into_any(),
            Column::Integers(v) => v.as_array()[i].into_pyobject(py)?.into_any(),
            Column::Rows(v) => PyList::new(py, v.as_array().row(i).iter().copied())?.into_any(),
        })
    }
}

/// Sets `value` at the keys `path` of `config`, copying the tables on the
/// way so that no other config that shares them sees it.
fn set_path<'py>(config: &Bound<'py, PyDict>, path: &[String], value: Bound<'py, PyAny>) -> PyResult<()> {
    let Some((last, parents)) = path.split_last() else { return Ok(()) };
    let mut node = config.clone();
    for key in parents {
        let child = node
            .get_item(key)?
            .ok_or_else(|| PyValueError::new_err(format!("overrides {}: no {key:?} in the config", path.join("."))))?
            .cast_into::<PyDict>()?
            .copy()?;
        node.set_item(key, &child)?;
        node = child;
    }
    node.set_item(last, value)
}

fn check_window(rms_window: f64) -> PyResult<()> {
    if rms_window.is_nan() || rms_window <= 0.0 {
        return Err(PyValueError::new_err(format!("rms_window must be > 0 s, got {rms_window}")));
    }
    Ok(())
}

/// The envelope rows of `runs` runs as an array `(runs, len(times), 3)`, `None` without times.
fn envelope_array<'py>(
    py: Python<'py>,
    envelope: Vec<[f64; 3]>,
    times: Option<&[f64]>,
    runs: usize,
) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
    let Some(times) = times else { return Ok(None) };
    let flat: Vec<f64> = envelope.iter().flatten().copied().collect();
    Ok(Some(flat.into_pyarray(py).reshape([runs, times.len(), 3])?))
}

/// The metrics, the envelope rows (`len(times)` per run) and the widest
/// lane vector of runs already built from `configs` (see [`simulate_batch`]).
fn run_setups(
    py: Python<'_>,
    configs: &[Bound<'_, PyDict>],
    setups: &[Setup],
    rms_window: f64,
    times: Option<&[f64]>,
    isa: Isa,
) -> PyResult<(Vec<RunMetrics>, Vec<[f64; 3]>, usize)> {
    let n_times = times.map_or(0, <[f64]>::len);
    let bounds = configs
        .iter()
        .map(|c| section::<BoundsCfg>(c, "controller").map(|b| (b.b1.0, b.b2.0)))
        .collect::<PyResult<Vec<_>>>()?;
    let mut results: Vec<Option<RunMetrics>> = vec![None; setups.len()];
    let mut envelope = vec![[f64::NAN; 3]; setups.len() * n_times];
    let mut width = 1;
    for batch in batches(setups) {
        if on_lanes(&setups[batch[0]]).is_none() {
            let i = batch[0];
            let (m, env) = streamed(py, &configs[i], rms_window, times)?;
            results[i] = Some(m);
            envelope[i * n_times..(i + 1) * n_times].copy_from_slice(&env[..n_times.min(env.len())]);
            continue;
        }
        let b: Vec<_> = batch.iter().map(|&i| bounds[i]).collect();
        let blank = BatchRun { summary: Summary::default(), metrics: empty_metrics()? };
        let mut out = vec![blank; batch.len()];
        let mut env = vec![[f64::NAN; 3]; batch.len() * n_times];
        let used = py.detach(|| {
            let metrics = BatchMetrics { bounds: &b, rms_window, envelope_times: times.unwrap_or(&[]) };
            with_batch(setups, &batch, |runs, shared| batch_metrics(isa, runs, shared, metrics, &mut out, &mut env))
        })?;
        let used = used.map_err(core_error)?;
        width = width.max(used);
        for (j, &i) in batch.iter().enumerate() {
            results[i] = Some(out[j].metrics);
            envelope[i * n_times..(i + 1) * n_times].copy_from_slice(&env[j * n_times..(j + 1) * n_times]);
        }
    }
    let blank = empty_metrics()?;
    Ok((results.into_iter().map(|m| m.unwrap_or(blank)).collect(), envelope, width))
}

/// Metrics of no rows (a placeholder the batch overwrites).
fn empty_metrics() -> PyResult<RunMetrics> {
    let spec = MetricsSpec { b1: [0.0; 3], b2: [0.0; 3], t_end: 0.0, rms_window: 1.0 };
    Accumulator::new(spec).map(|a| a.finish()).map_err(core_error)
}
