//! Python bindings of `omnictrl-core`: conversions between Python objects
//! and the core's types, nothing else. All maths lives in the core.
//!
//! The config dict is deserialised with serde (`config`); the functions that
//! expose the model's maths to Python are in `maths`.

mod config;
mod maths;

use config::{
    config_error, core_error, from_py, model_section, plant_params, section, BaselineCfg, BoundsCfg, ConfigError,
    DisturbanceCfg, InitialCfg, LawCfg, Num, ReferenceCfg, SimCfg, Vec3,
};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use omnictrl_core::baselines::{BaselineCommon, CascadePi, CascadeState, ComputedTorque, SlidingMode};
use omnictrl_core::batch::{
    shareable, simulate_metrics as batch_metrics, BatchMetrics, BatchRun, Isa, Run as BatchInput, Shared,
};
use omnictrl_core::log::{write_row, COLUMNS, N_COLUMNS};
use omnictrl_core::metrics::simulate_metrics as run_streamed;
use omnictrl_core::metrics::{ErrorSampler, MetricsSpec, RunMetrics, DEFAULT_RMS_WINDOW};
use omnictrl_core::precision::Cast;
use omnictrl_core::reference::{PiecewiseCubic, Reference, SampledDisturbance, Sinusoid, SinusoidSum, Sum, Trajectory};
use omnictrl_core::sim::Summary;
use omnictrl_core::sim::{simulate as run_loop, SampledNoise, SimSpec};
use omnictrl_core::{
    AuxState, Controller, ControllerParams, Lyapunov, ParamGroup, Plant, RefPoint, State, StepOutput,
    TrackingController,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Largest number of recorded rows one call may produce (memory guard).
const MAX_ROWS: f64 = 2.0e7;

fn vec3_arg(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<Vec3> {
    let v: Vec<f64> = obj.extract().map_err(|_| PyValueError::new_err(format!("{field}: expected 3 numbers")))?;
    <[f64; 3]>::try_from(v.as_slice())
        .map_err(|_| PyValueError::new_err(format!("{field}: expected 3 numbers, got {}", v.len())))
}

/// Any of the control laws, built from the config's `controller.law`.
#[allow(clippy::large_enum_variant)] // built once per run, never moved in a loop
enum Law {
    Paper(Controller<f64>),
    /// The paper's law computed in f32 (as on a microcontroller); `design` is
    /// the same controller in f64, used to validate and initialise.
    PaperF32 {
        ctrl: Cast<Controller<f32>, f32>,
        design: Controller<f64>,
    },
    ComputedTorque(ComputedTorque<f64>),
    SlidingMode(SlidingMode<f64>),
    CascadePi(CascadePi<f64>),
}

impl Law {
    /// The paper's controller in f64 (for the f32 law: its f64 design).
    fn paper_f64(&self) -> Option<&Controller<f64>> {
        match self {
            Law::Paper(c) | Law::PaperF32 { design: c, .. } => Some(c),
            _ => None,
        }
    }
}

/// The paper's controller of a config (`controller` and `model` or `plant`):
/// each block reads its keys of the `[controller]` table.
fn paper_controller(cfg: &Bound<'_, PyDict>) -> PyResult<Controller<f64>> {
    let c = "controller";
    let params = ControllerParams {
        model: plant_params(cfg, model_section(cfg)?)?,
        rbf: section(cfg, c)?,
        backstepping: section(cfg, c)?,
        aux: section(cfg, c)?,
        surface: section(cfg, c)?,
        barrier: section(cfg, c)?,
        saturation: section(cfg, c)?,
    };
    Controller::new(params).map_err(core_error)
}

fn law(cfg: &Bound<'_, PyDict>) -> PyResult<Law> {
    let choice: LawCfg = section(cfg, "controller")?;
    let (kind, precision) = (choice.law(), choice.precision()?);
    if kind == "blf-dsc" {
        let design = paper_controller(cfg)?;
        if precision == "f32" {
            let ctrl = Cast::new(Controller::new(design.params().cast()).map_err(core_error)?);
            return Ok(Law::PaperF32 { ctrl, design });
        }
        return Ok(Law::Paper(design));
    }
    if precision == "f32" {
        return Err(config_error(
            "controller.precision",
            format!("controller.precision = \"f32\": allowed only with controller.law = \"blf-dsc\", not {kind:?}"),
        ));
    }
    let known = ["computed-torque", "sliding-mode", "cascade-pi"];
    if !known.contains(&kind) {
        return Err(config_error(
            "controller.law",
            format!(
                "controller.law = {kind:?}: allowed values: \"blf-dsc\", \"computed-torque\", \"sliding-mode\", \"cascade-pi\""
            ),
        ));
    }
    let c: BaselineCfg = section(cfg, "controller")?;
    let common = BaselineCommon::new(plant_params(cfg, model_section(cfg)?)?, c.tau_min.0, c.tau_max.0, c.b1.0, c.b2.0)
        .map_err(core_error)?;
    let c = "controller";
    Ok(match kind {
        "computed-torque" => Law::ComputedTorque(ComputedTorque::new(common, section(cfg, c)?).map_err(core_error)?),
        "sliding-mode" => Law::SlidingMode(SlidingMode::new(common, section(cfg, c)?).map_err(core_error)?),
        _ => Law::CascadePi(CascadePi::new(common, section(cfg, c)?).map_err(core_error)?),
    })
}

/// The reference's tables, owned here and borrowed by the core's types.
#[derive(PartialEq)]
enum RefData {
    Sinusoid(Sinusoid<f64>),
    Spline { breaks: Vec<f64>, coeffs: Vec<[[f64; 4]; 3]> },
}

impl RefData {
    fn get(&self) -> PyResult<Reference<'_, f64>> {
        Ok(match self {
            RefData::Sinusoid(s) => Reference::Sinusoid(*s),
            RefData::Spline { breaks, coeffs } => {
                Reference::Spline(PiecewiseCubic::new(breaks, coeffs).map_err(core_error)?)
            }
        })
    }
}

fn reference(cfg: &Bound<'_, PyDict>) -> PyResult<RefData> {
    let name = "reference";
    let r: ReferenceCfg = section(cfg, name)?;
    match r.kind.0.as_str() {
        "sinusoid" => {
            let need = |v: Option<config::V3>, key: &str| {
                v.map(|v| v.0).ok_or_else(|| config_error(&format!("{name}.{key}"), format!("{name}.{key}: missing")))
            };
            let s = Sinusoid {
                amplitude: need(r.amplitude, "amplitude")?,
                omega: need(r.omega, "omega")?,
                phase: need(r.phase, "phase")?,
                offset: need(r.offset, "offset")?,
                rate: r.rate.map_or([0.0; 3], |v| v.0),
            };
            for (key, v) in [
                ("amplitude", s.amplitude),
                ("omega", s.omega),
                ("phase", s.phase),
                ("offset", s.offset),
                ("rate", s.rate),
            ] {
                check_finite3(name, key, &v)?;
            }
            Ok(RefData::Sinusoid(s))
        }
        "spline" => {
            let breaks =
                r.breaks.ok_or_else(|| config_error("reference.breaks", "reference.breaks: missing".into()))?;
            let raw = r.coeffs.ok_or_else(|| config_error("reference.coeffs", "reference.coeffs: missing".into()))?;
            let field = "reference.coeffs";
            let mut coeffs = Vec::with_capacity(raw.len());
            for (j, seg) in raw.iter().enumerate() {
                let mut block = [[0.0; 4]; 3];
                if seg.len() != 3 {
                    return Err(config_error(field, format!("{field}[{j}]: expected 3 axes, got {}", seg.len())));
                }
                for (b, axis) in block.iter_mut().zip(seg) {
                    if axis.len() != 4 {
                        return Err(config_error(
                            field,
                            format!("{field}[{j}]: expected 4 coefficients per axis, got {}", axis.len()),
                        ));
                    }
                    for (dst, src) in b.iter_mut().zip(axis) {
                        *dst = src.0;
                    }
                }
                coeffs.push(block);
            }
            let data = RefData::Spline { breaks: breaks.iter().map(|b| b.0).collect(), coeffs };
            data.get()?;
            Ok(data)
        }
        other => Err(config_error(
            "reference.type",
            format!("reference.type = {other:?}: allowed values: \"sinusoid\", \"spline\""),
        )),
    }
}

/// A `(rows, 3)` table from a float64 numpy array or nested lists.
fn table3(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<Vec<Vec3>> {
    if let Ok(arr) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let view = arr.as_array();
        if view.ncols() != 3 {
            return Err(config_error(
                field,
                format!("{field}: expected shape (rows, 3), got (rows, {})", view.ncols()),
            ));
        }
        return Ok(view.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect());
    }
    let rows: Vec<Vec<f64>> =
        obj.extract().map_err(|_| config_error(field, format!("{field}: expected a (rows, 3) array of numbers")))?;
    rows.iter()
        .enumerate()
        .map(|(k, r)| {
            <[f64; 3]>::try_from(r.as_slice())
                .map_err(|_| config_error(field, format!("{field}[{k}]: expected 3 numbers, got {}", r.len())))
        })
        .collect()
}

fn check_table(field: &str, t: &[Vec3]) -> PyResult<()> {
    for (k, r) in t.iter().enumerate() {
        if !r.iter().all(|x| x.is_finite()) {
            return Err(config_error(field, format!("{field}[{k}] = {r:?}: allowed range: finite")));
        }
    }
    Ok(())
}

/// The disturbance: a sum of sinusoids plus bias, and an optional sampled table.
#[derive(PartialEq)]
struct DistData {
    sinusoid: SinusoidSum<f64>,
    table: Option<(f64, Vec<Vec3>)>,
}

impl DistData {
    fn get(&self) -> PyResult<Sum<SinusoidSum<f64>, Option<SampledDisturbance<'_, f64>>>> {
        let table = match &self.table {
            Some((dt, values)) => Some(SampledDisturbance::new(*dt, values).map_err(core_error)?),
            None => None,
        };
        Ok(Sum(self.sinusoid, table))
    }
}

fn disturbance(cfg: &Bound<'_, PyDict>) -> PyResult<DistData> {
    let name = "disturbance";
    let s: DisturbanceCfg = section(cfg, name)?;
    for (key, rows) in [("amplitude", &s.amplitude.0), ("omega", &s.omega.0), ("phase", &s.phase.0)] {
        for v in rows {
            check_finite3(name, key, v)?;
        }
    }
    check_finite3(name, "bias", &s.bias.0)?;
    let d = SinusoidSum::new(&s.amplitude.0, &s.omega.0, &s.phase.0, s.bias.0).map_err(core_error)?;
    let field = "disturbance.noise";
    let noise = cfg.get_item(name)?.and_then(|sec| sec.get_item("noise").ok()).filter(|n| !n.is_none());
    let table = match noise {
        Some(n) => {
            let n = n.cast_into::<PyDict>().map_err(|_| config_error(field, format!("{field}: expected a table")))?;
            let dt = from_py::<Num>(&item(&n, field, "dt")?, &format!("{field}.dt"))?.0;
            let values = table3(&item(&n, field, "values")?, field)?;
            Some((dt, values))
        }
        None => None,
    };
    let data = DistData { sinusoid: d, table };
    data.get()?;
    Ok(data)
}

fn item<'py>(sec: &Bound<'py, PyDict>, name: &str, key: &str) -> PyResult<Bound<'py, PyAny>> {
    sec.get_item(key)?.ok_or_else(|| config_error(&format!("{name}.{key}"), format!("{name}.{key}: missing")))
}

fn check_finite3(name: &str, key: &str, v: &Vec3) -> PyResult<()> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            let field = format!("{name}.{key}");
            return Err(config_error(&field, format!("{field}[{i}] = {x}: allowed range: finite")));
        }
    }
    Ok(())
}

/// Everything a run needs, built and validated from a config dict.
struct Setup {
    plant: Plant<f64>,
    law: Law,
    reference: RefData,
    disturbance: DistData,
    noise: (Vec<Vec3>, Vec<Vec3>),
    spec: SimSpec<f64>,
    q0: Vec3,
    v0: Vec3,
    /// The paper controller's initial state (unused by the baselines).
    state: State<f64>,
}

fn setup(cfg: &Bound<'_, PyDict>) -> PyResult<Setup> {
    let plant = Plant::new(plant_params(cfg, "plant")?, ParamGroup::Plant).map_err(core_error)?;
    let law = law(cfg)?;
    let reference = reference(cfg)?;
    let disturbance = disturbance(cfg)?;
    let init: InitialCfg = section(cfg, "initial")?;
    let (q0, v0) = (init.q.0, init.V.0);
    let aux = AuxState { beta1: init.beta1.0, beta2: init.beta2.0 };
    let weights = cfg.get_item("initial")?.and_then(|i| i.get_item("W").ok()).filter(|w| !w.is_none());
    for (key, v) in [("q", q0), ("V", v0), ("beta1", aux.beta1), ("beta2", aux.beta2)] {
        check_finite3("initial", key, &v)?;
    }
    let sim: SimCfg = section(cfg, "sim")?;
    let (dt, duration, substeps) = (sim.dt.0, sim.duration.0, sim.substeps.0);
    let spec = SimSpec { dt, substeps, n_steps: 0 };
    spec.validate().map_err(core_error)?;
    if !(duration.is_finite() && duration > 0.0) {
        return Err(config_error("sim.duration", format!("sim.duration = {duration}: allowed range: > 0 and finite")));
    }
    let steps = (duration / dt).round();
    if steps + 1.0 > MAX_ROWS {
        return Err(config_error(
            "sim.duration",
            format!(
                "sim.duration = {duration}: allowed range: at most {MAX_ROWS:e} controller periods (duration / dt)"
            ),
        ));
    }
    let spec = SimSpec { n_steps: steps as usize, ..spec };
    let noise = match cfg.get_item("measurement_noise")?.filter(|n| !n.is_none()) {
        Some(n) => {
            let n = n
                .cast_into::<PyDict>()
                .map_err(|_| config_error("measurement_noise", "measurement_noise: expected a table".to_owned()))?;
            let q = table3(&item(&n, "measurement_noise", "q")?, "measurement_noise.q")?;
            let v = table3(&item(&n, "measurement_noise", "V")?, "measurement_noise.V")?;
            for (field, t) in [("measurement_noise.q", &q), ("measurement_noise.V", &v)] {
                check_table(field, t)?;
                if t.len() != spec.n_steps + 1 {
                    return Err(config_error(
                        field,
                        format!("{field}: {} rows given, the run has n_steps + 1 = {} rows", t.len(), spec.n_steps + 1),
                    ));
                }
            }
            (q, v)
        }
        None => (Vec::new(), Vec::new()),
    };
    let r0 = reference.get()?.eval(0.0);
    let mut state = match law.paper_f64() {
        Some(c) => c.init_state(&q0, &v0, &r0, &aux),
        None => State::with_aux(aux),
    };
    if let (Some(w), Some(controller)) = (weights, law.paper_f64()) {
        let field = "initial.W";
        let nodes = controller.params().rbf.nodes;
        let rows: Vec<Vec<f64>> =
            w.extract().map_err(|_| config_error(field, format!("{field}: expected 3 rows of {nodes} weights")))?;
        if rows.len() != 3 || rows.iter().any(|r| r.len() != nodes) {
            return Err(config_error(field, format!("{field}: expected shape (3, {nodes}) (3 axes x rbf_nodes)")));
        }
        for (dst, src) in state.weights.w.iter_mut().zip(&rows) {
            for (d, &x) in dst.iter_mut().zip(src) {
                if !x.is_finite() {
                    return Err(config_error(field, format!("{field} = {x}: allowed range: finite")));
                }
                *d = x;
            }
        }
    }
    if let Some(controller) = law.paper_f64() {
        if controller.barrier().params().lyapunov == Lyapunov::Barrier {
            controller.check_inside(&state, &q0, &v0, &r0).map_err(core_error)?;
        }
    }
    Ok(Setup { plant, law, reference, disturbance, noise, spec, q0, v0, state })
}

/// Checks a config dict completely (parameters, B, initial state) without running it.
#[pyfunction]
fn validate(config: &Bound<'_, PyDict>) -> PyResult<()> {
    setup(config).map(|_| ())
}

/// The column names of a simulation log, in order.
#[pyfunction]
fn columns() -> Vec<&'static str> {
    COLUMNS.to_vec()
}

/// Runs one law through the core's simulator.
fn run<C, R, D, F>(
    s: &Setup,
    law: &C,
    reference: &R,
    disturbance: &D,
    noise: &SampledNoise<'_, f64>,
    state: &mut C::State,
    sink: F,
) -> Summary
where
    C: TrackingController<f64>,
    R: Trajectory<f64>,
    D: omnictrl_core::reference::Disturbance<f64>,
    F: FnMut(&omnictrl_core::sim::Record<f64>),
{
    run_loop(&s.plant, law, reference, disturbance, noise, &s.spec, &s.q0, &s.v0, state, sink)
}

/// `(data, columns, info)` of a run.
type SimOutput<'py> = (Bound<'py, PyArray2<f64>>, Vec<&'static str>, Bound<'py, PyDict>);

/// Runs a closed-loop simulation; returns `(data, columns, info)`.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, config: &Bound<'py, PyDict>) -> PyResult<SimOutput<'py>> {
    let s = setup(config)?;
    let rows = s.spec.n_steps + 1;
    let reference = s.reference.get()?;
    let disturbance = s.disturbance.get()?;
    let noise = SampledNoise { q: &s.noise.0, v: &s.noise.1 };
    let (data, summary) = py.detach(|| {
        let mut data: Vec<f64> = Vec::with_capacity(rows * N_COLUMNS);
        let mut row = [0.0; N_COLUMNS];
        let sink = |rec: &omnictrl_core::sim::Record<f64>| {
            write_row(rec, &mut row);
            data.extend_from_slice(&row);
        };
        let summary = match &s.law {
            Law::Paper(c) => run(&s, c, &reference, &disturbance, &noise, &mut s.state.clone(), sink),
            Law::PaperF32 { ctrl, .. } => run(&s, ctrl, &reference, &disturbance, &noise, &mut s.state.cast(), sink),
            Law::ComputedTorque(c) => run(&s, c, &reference, &disturbance, &noise, &mut (), sink),
            Law::SlidingMode(c) => run(&s, c, &reference, &disturbance, &noise, &mut (), sink),
            Law::CascadePi(c) => run(&s, c, &reference, &disturbance, &noise, &mut CascadeState::default(), sink),
        };
        (data, summary)
    });
    let array = data.into_pyarray(py).reshape([rows, N_COLUMNS])?;
    let info = PyDict::new(py);
    let m = match &s.law {
        Law::Paper(c) | Law::PaperF32 { design: c, .. } => *c.model(),
        _ => Plant::new(plant_params(config, model_section(config)?)?, ParamGroup::Model).map_err(core_error)?,
    };
    let t_of = |k: Option<usize>| k.map_or(f64::NAN, |k| k as f64 * s.spec.dt);
    info.set_item("n_steps", s.spec.n_steps)?;
    info.set_item("dt", s.spec.dt)?;
    let p = &s.plant;
    for (key, value) in [("a1", p.a1), ("a2", p.a2), ("a3", p.a3), ("b1", p.b1), ("b2", p.b2)] {
        info.set_item(key, value)?;
    }
    info.set_item("B", PyList::new(py, p.B.iter().map(|r| r.to_vec()))?)?;
    info.set_item("B_model", PyList::new(py, m.B.iter().map(|r| r.to_vec()))?)?;
    info.set_item("first_violation_t", t_of(summary.first_violation))?;
    info.set_item("first_invalid_t", t_of(summary.first_invalid))?;
    Ok((array, COLUMNS.to_vec(), info))
}

/// Runs one law through the core's simulator, streaming its rows into the metrics.
#[allow(clippy::too_many_arguments)]
fn run_metrics<C, R, D>(
    s: &Setup,
    law: &C,
    reference: &R,
    disturbance: &D,
    noise: &SampledNoise<'_, f64>,
    state: &mut C::State,
    metrics: &MetricsSpec,
    sampler: Option<&mut ErrorSampler<'_>>,
) -> Result<RunMetrics, omnictrl_core::Error>
where
    C: TrackingController<f64>,
    R: Trajectory<f64>,
    D: omnictrl_core::reference::Disturbance<f64>,
{
    run_streamed(&s.plant, law, reference, disturbance, noise, &s.spec, &s.q0, &s.v0, state, metrics, sampler)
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
    let disturbance = s.disturbance.get()?;
    let noise = SampledNoise { q: &s.noise.0, v: &s.noise.1 };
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
/// same keys in the same order, lists per axis or wheel, `None` for a
/// non-finite value.
fn metrics_dict<'py>(py: Python<'py>, m: &RunMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let list = |v: &[f64; 3]| v.map(clean).to_vec();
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
    d.set_item("tau_max_abs", list(&m.tau_max_abs))?;
    d.set_item("tau_peak", clean(m.tau_peak))?;
    d.set_item("tau_min_observed", list(&m.tau_min_observed))?;
    d.set_item("tau_max_observed", list(&m.tau_max_observed))?;
    d.set_item("sat_fraction", clean(m.sat_fraction))?;
    d.set_item("sat_fraction_wheel", list(&m.sat_fraction_wheel))?;
    d.set_item("control_energy", clean(m.control_energy))?;
    d.set_item("chattering", clean(m.chattering))?;
    Ok(d)
}

/// Runs a closed-loop simulation without a log; returns its metrics, the
/// dict `omnictrl.analysis.metrics.compute` returns for the logged run.
#[pyfunction]
#[pyo3(signature = (config, rms_window=DEFAULT_RMS_WINDOW))]
fn simulate_metrics<'py>(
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
fn simulate_metrics_envelope<'py>(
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

/// Indices of `setups` in batches whose runs can share lanes: the paper's
/// law in f64 with the same variants, reference, disturbance and timing.
/// Every other run is a batch of its own.
fn batches(setups: &[Setup]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, s) in setups.iter().enumerate() {
        let Law::Paper(c) = &s.law else {
            groups.push(vec![i]);
            continue;
        };
        let joins = |g: &Vec<usize>| {
            let r = &setups[g[0]];
            matches!(&r.law, Law::Paper(rc) if shareable(rc, c))
                && r.reference == s.reference
                && r.disturbance == s.disturbance
                && r.spec == s.spec
        };
        match groups.iter_mut().find(|g| joins(g)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// Runs one batch of [`batches`] into `out` (metrics) and `envelope`.
fn run_batch(
    setups: &[Setup],
    batch: &[usize],
    metrics: BatchMetrics<'_>,
    isa: Isa,
    out: &mut [BatchRun],
    envelope: &mut [[f64; 3]],
) -> Result<usize, omnictrl_core::Error> {
    let s0 = &setups[batch[0]];
    let reference = s0.reference.get().map_err(|_| omnictrl_core::Error::MixedBatch { field: "reference", run: 0 })?;
    let disturbance =
        s0.disturbance.get().map_err(|_| omnictrl_core::Error::MixedBatch { field: "disturbance", run: 0 })?;
    let runs: Vec<BatchInput<'_, f64>> = batch
        .iter()
        .filter_map(|&i| {
            let s = &setups[i];
            let Law::Paper(c) = &s.law else { return None };
            let noise = (!s.noise.0.is_empty() || !s.noise.1.is_empty())
                .then_some(SampledNoise { q: &s.noise.0, v: &s.noise.1 });
            Some(BatchInput { plant: &s.plant, controller: c, q0: s.q0, v0: s.v0, state: s.state, noise })
        })
        .collect();
    let shared = Shared { reference: &reference, disturbance: &disturbance, spec: &s0.spec };
    batch_metrics(isa, &runs, shared, metrics, out, envelope)
}

/// `(metrics, envelope, width)` of many runs without their logs: the
/// metrics dict of [`simulate_metrics`] for each config, `|q - q_r|` at the
/// times `t_grid` for each (shape `(len(configs), len(t_grid), 3)`, `None`
/// without `t_grid`), and the widest lane vector used (1 when every run
/// went alone). Runs of the paper's law in f64 that share their law's
/// variants, reference, disturbance and timing go in lockstep on SIMD
/// lanes (`isa`: `"auto"`, `"avx512"`, `"avx2"` or `"scalar"`); the others
/// one by one. Each run's figures are those it has alone.
#[pyfunction]
#[pyo3(signature = (configs, rms_window=DEFAULT_RMS_WINDOW, t_grid=None, isa="auto"))]
#[allow(clippy::type_complexity)]
fn simulate_batch<'py>(
    py: Python<'py>,
    configs: Vec<Bound<'py, PyDict>>,
    rms_window: f64,
    t_grid: Option<PyReadonlyArray1<'py, f64>>,
    isa: &str,
) -> PyResult<(Vec<Bound<'py, PyDict>>, Option<Bound<'py, numpy::PyArray3<f64>>>, usize)> {
    let isa = Isa::ALL.into_iter().find(|i| i.name() == isa).ok_or_else(|| {
        PyValueError::new_err(format!("isa = {isa:?}: allowed: \"auto\", \"avx512\", \"avx2\", \"scalar\""))
    })?;
    if !isa.available() {
        return Err(PyValueError::new_err(format!("isa = {:?}: this CPU or build does not have it", isa.name())));
    }
    if rms_window.is_nan() || rms_window <= 0.0 {
        return Err(PyValueError::new_err(format!("rms_window must be > 0 s, got {rms_window}")));
    }
    let times: Option<Vec<f64>> = t_grid.map(|t| t.as_array().iter().copied().collect());
    let n_times = times.as_ref().map_or(0, Vec::len);
    let setups = configs.iter().map(|c| setup(c)).collect::<PyResult<Vec<_>>>()?;
    let bounds = configs
        .iter()
        .map(|c| section::<BoundsCfg>(c, "controller").map(|b| (b.b1.0, b.b2.0)))
        .collect::<PyResult<Vec<_>>>()?;
    let mut results: Vec<Option<RunMetrics>> = vec![None; setups.len()];
    let mut envelope = vec![[f64::NAN; 3]; setups.len() * n_times];
    let mut width = 1;
    for batch in batches(&setups) {
        if batch.len() == 1 && !matches!(setups[batch[0]].law, Law::Paper(_)) {
            let i = batch[0];
            let (m, env) = streamed(py, &configs[i], rms_window, times.as_deref())?;
            results[i] = Some(m);
            envelope[i * n_times..(i + 1) * n_times].copy_from_slice(&env[..n_times.min(env.len())]);
            continue;
        }
        let b: Vec<_> = batch.iter().map(|&i| bounds[i]).collect();
        let blank = BatchRun { summary: Summary::default(), metrics: empty_metrics()? };
        let mut out = vec![blank; batch.len()];
        let mut env = vec![[f64::NAN; 3]; batch.len() * n_times];
        let used = py
            .detach(|| {
                let metrics = BatchMetrics { bounds: &b, rms_window, envelope_times: times.as_deref().unwrap_or(&[]) };
                run_batch(&setups, &batch, metrics, isa, &mut out, &mut env)
            })
            .map_err(core_error)?;
        width = width.max(used);
        for (j, &i) in batch.iter().enumerate() {
            results[i] = Some(out[j].metrics);
            envelope[i * n_times..(i + 1) * n_times].copy_from_slice(&env[j * n_times..(j + 1) * n_times]);
        }
    }
    let dicts = results
        .iter()
        .map(|m| m.as_ref().map_or_else(|| Ok(PyDict::new(py)), |m| metrics_dict(py, m)))
        .collect::<PyResult<Vec<_>>>()?;
    let envelope = match times {
        Some(_) => {
            let flat: Vec<f64> = envelope.iter().flatten().copied().collect();
            Some(flat.into_pyarray(py).reshape([setups.len(), n_times, 3])?)
        }
        None => None,
    };
    Ok((dicts, envelope, width))
}

/// Metrics of no rows (a placeholder the batch overwrites).
fn empty_metrics() -> PyResult<RunMetrics> {
    let spec = MetricsSpec { b1: [0.0; 3], b2: [0.0; 3], t_end: 0.0, rms_window: 1.0 };
    omnictrl_core::metrics::Accumulator::new(spec).map(|a| a.finish()).map_err(core_error)
}

/// The controller's state between steps (opaque; create with `Controller.init_state`).
#[pyclass(module = "omnictrl._core")]
struct ControllerState {
    /// The paper's controller's state (unused by the baselines but `beta`).
    inner: State<f64>,
    /// The same in f32, for `controller.precision = "f32"` (then it is the live one).
    inner32: Option<State<f32>>,
    /// The cascade baseline's integrators.
    cascade: CascadeState<f64>,
}

impl ControllerState {
    /// The live state, in f64 (a copy for the f32 controller).
    fn live(&self) -> State<f64> {
        self.inner32.map_or(self.inner, |s| s.cast())
    }
}

#[pymethods]
impl ControllerState {
    /// Auxiliary states `(beta1, beta2)`.
    #[getter]
    fn beta(&self) -> (Vec3, Vec3) {
        let s = self.live();
        (s.aux.beta1, s.aux.beta2)
    }
    /// Differentiator states `(xi1, xi2)`.
    #[getter]
    fn xi(&self) -> (Vec3, Vec3) {
        let s = self.live();
        (s.surface.xi1, s.surface.xi2)
    }
}

/// The controller a config selects (`controller.law`: the paper's or a
/// baseline) for use in a user's own loop (f64).
#[pyclass(module = "omnictrl._core", frozen)]
struct PyController {
    inner: Law,
}

/// A step's output as a dict: the common terms and the law's terms in the
/// paper's layout (`LawTerms::paper_layout`, as in the log).
fn output_dict<'py>(py: Python<'py>, out: &StepOutput<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let r = &out.report;
    let p = r.law.paper_layout();
    let arr = |v: &Vec3| PyArray1::from_slice(py, v);
    d.set_item("tau_cmd", arr(&out.tau_cmd))?;
    d.set_item("tau", arr(&out.tau))?;
    for (k, v) in [
        ("e1", &r.e1),
        ("e2", &r.e2),
        ("alpha", &p.alpha),
        ("alpha_dot", &p.alpha_dot),
        ("lambda1", &p.lambda1),
        ("lambda2", &p.lambda2),
        ("nn", &p.nn),
        ("beta1", &p.beta1),
        ("beta2", &p.beta2),
        ("dtau", &p.dtau),
        ("margin1", &r.margin1),
        ("margin2", &r.margin2),
    ] {
        d.set_item(k, arr(v))?;
    }
    d.set_item("constraint_ok", r.constraint_ok)?;
    d.set_item("clipped", p.clipped)?;
    d.set_item("input_ok", r.input_ok)?;
    d.set_item("finite_ok", r.finite_ok)?;
    d.set_item("saturated", r.saturated.to_vec())?;
    Ok(d)
}

#[pymethods]
impl PyController {
    /// Builds the controller from a config dict (`controller` and `model`, or
    /// `plant`, sections); `controller.law` selects the paper's law (default)
    /// or a baseline.
    #[new]
    fn new(config: &Bound<'_, PyDict>) -> PyResult<Self> {
        Ok(PyController { inner: law(config)? })
    }

    /// The law: `"blf-dsc"`, `"computed-torque"`, `"sliding-mode"` or `"cascade-pi"`.
    #[getter]
    fn law(&self) -> &'static str {
        match &self.inner {
            Law::Paper(_) | Law::PaperF32 { .. } => "blf-dsc",
            Law::ComputedTorque(_) => "computed-torque",
            Law::SlidingMode(_) => "sliding-mode",
            Law::CascadePi(_) => "cascade-pi",
        }
    }

    /// Initial state: given beta, W = 0, xi1 = alpha(0), xi2 = 0.
    #[pyo3(signature = (q, v, qr, qr_dot, beta1=None, beta2=None))]
    fn init_state(
        &self,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        qr: &Bound<'_, PyAny>,
        qr_dot: &Bound<'_, PyAny>,
        beta1: Option<&Bound<'_, PyAny>>,
        beta2: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<ControllerState> {
        let aux = AuxState {
            beta1: beta1.map(|b| vec3_arg(b, "beta1")).transpose()?.unwrap_or_default(),
            beta2: beta2.map(|b| vec3_arg(b, "beta2")).transpose()?.unwrap_or_default(),
        };
        let r = RefPoint { q: vec3_arg(qr, "qr")?, dq: vec3_arg(qr_dot, "qr_dot")?, ddq: [0.0; 3] };
        let (q, v) = (vec3_arg(q, "q")?, vec3_arg(v, "v")?);
        let inner = match self.inner.paper_f64() {
            Some(c) => c.init_state(&q, &v, &r, &aux),
            None => State::with_aux(aux),
        };
        let inner32 = matches!(self.inner, Law::PaperF32 { .. }).then(|| inner.cast());
        Ok(ControllerState { inner, inner32, cascade: CascadeState::default() })
    }

    /// One control period; returns a dict with `tau_cmd`, `tau` and the report's terms.
    /// `qr_ddot` (the reference acceleration) is needed only by `surface = "exact"`.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (state, t, q, v, qr, qr_dot, dt, qr_ddot=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        state: &mut ControllerState,
        t: f64,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        qr: &Bound<'py, PyAny>,
        qr_dot: &Bound<'py, PyAny>,
        dt: f64,
        qr_ddot: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ddq = qr_ddot.map(|a| vec3_arg(a, "qr_ddot")).transpose()?.unwrap_or_default();
        let r = RefPoint { q: vec3_arg(qr, "qr")?, dq: vec3_arg(qr_dot, "qr_dot")?, ddq };
        let (q, v) = (vec3_arg(q, "q")?, vec3_arg(v, "v")?);
        let out = match &self.inner {
            Law::Paper(c) => c.step(&mut state.inner, t, &q, &v, &r, dt),
            Law::PaperF32 { ctrl, .. } => {
                // a state made by another controller starts the f32 one from its f64 values
                let inner = state.inner;
                let s32 = state.inner32.get_or_insert_with(|| inner.cast());
                ctrl.step(s32, t, &q, &v, &r, dt)
            }
            Law::ComputedTorque(c) => c.step(&mut (), t, &q, &v, &r, dt),
            Law::SlidingMode(c) => c.step(&mut (), t, &q, &v, &r, dt),
            Law::CascadePi(c) => c.step(&mut state.cascade, t, &q, &v, &r, dt),
        };
        output_dict(py, &out)
    }
}

/// Native core of omnictrl.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_metrics_envelope, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    maths::register(m)?;
    m.add_class::<PyController>()?;
    m.add_class::<ControllerState>()?;
    m.add("Controller", m.getattr("PyController")?)?;
    Ok(())
}
