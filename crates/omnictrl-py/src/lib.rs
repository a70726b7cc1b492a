//! Python bindings of `omnictrl-core`: conversions between Python objects
//! and the core's types, nothing else. All maths lives in the core.
//!
//! The config dict is deserialised with serde (`config`) into a run's
//! [`Setup`] here, which also runs it with its full log; runs without a log
//! (one, or many on SIMD lanes) are in `streamed`, the controller for a
//! user's own loop in `controller`, and the functions that expose the
//! model's maths to Python in `maths`.

mod config;
mod controller;
mod faults;
mod maths;
mod noise;
mod robot;
mod streamed;

use config::{
    config_error, core_error, model_section, plant_params, section, BaselineCfg, ConfigError, DisturbanceCfg,
    InitialCfg, LawCfg, ReferenceCfg, SimCfg, Vec3,
};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use omnictrl_core::baselines::{BaselineCommon, BaselineSpec, CascadePi, CascadeState, ComputedTorque, SlidingMode};
use omnictrl_core::faults::Faults;
use omnictrl_core::log::{column, n_columns, write_row, MAX_COLUMNS, N_COLUMNS};
use omnictrl_core::noise::Signals;
use omnictrl_core::precision::Cast;
use omnictrl_core::reference::{PiecewiseCubic, Reference, Sinusoid, SinusoidSum, Trajectory};
use omnictrl_core::sim::Summary;
use omnictrl_core::sim::{simulate_faulty as run_loop, SimSpec};
use omnictrl_core::{AuxState, Controller, ControllerParams, Lyapunov, ParamGroup, Plant, State, TrackingController};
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
        robot: robot::layout(cfg)?,
        allocation: robot::allocation(cfg)?,
        known_fault: robot::wheel_fault(cfg)?.and_then(|(f, known)| known.then_some(f)),
        frontend: section(cfg, c)?,
    };
    Controller::new(params).map_err(core_error)
}

/// The key of the first block of the measurement front end that is on, if any.
fn frontend_field(c: &Controller<f64>) -> Option<&'static str> {
    let f = c.params().frontend;
    if f.gate.is_some() {
        Some("controller.frontend_gate")
    } else {
        f.observer.is_some().then_some("controller.frontend_observer")
    }
}

fn law(cfg: &Bound<'_, PyDict>) -> PyResult<Law> {
    let choice: LawCfg = section(cfg, "controller")?;
    let (kind, precision) = (choice.law(), choice.precision()?);
    if kind == "blf-dsc" {
        let design = paper_controller(cfg)?;
        if precision == "f32" {
            if let Some(field) = frontend_field(&design) {
                return Err(config_error(
                    "controller.precision",
                    format!("controller.precision = \"f32\": not with {field} = true (the front end runs in f64)"),
                ));
            }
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
    let spec = BaselineSpec {
        model: plant_params(cfg, model_section(cfg)?)?,
        robot: robot::layout(cfg)?,
        saturation: section(cfg, "controller")?,
        allocation: robot::allocation(cfg)?,
        b1: c.b1.0,
        b2: c.b2.0,
    };
    let common = BaselineCommon::new(spec).map_err(core_error)?;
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

/// The disturbance: a sum of sinusoids plus bias (its noise is part of the run's [`Signals`]).
fn disturbance(cfg: &Bound<'_, PyDict>) -> PyResult<SinusoidSum<f64>> {
    let name = "disturbance";
    let s: DisturbanceCfg = section(cfg, name)?;
    for (key, rows) in [("amplitude", &s.amplitude.0), ("omega", &s.omega.0), ("phase", &s.phase.0)] {
        for v in rows {
            check_finite3(name, key, v)?;
        }
    }
    check_finite3(name, "bias", &s.bias.0)?;
    SinusoidSum::new(&s.amplitude.0, &s.omega.0, &s.phase.0, s.bias.0).map_err(core_error)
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
    disturbance: SinusoidSum<f64>,
    /// The measurement and disturbance noise, generated as the loop runs.
    noise: Signals,
    /// The faults injected (none without a `faults` section).
    faults: Faults<f64>,
    spec: SimSpec<f64>,
    q0: Vec3,
    v0: Vec3,
    /// The paper controller's initial state (unused by the baselines).
    state: State<f64>,
}

fn setup(cfg: &Bound<'_, PyDict>) -> PyResult<Setup> {
    let mut plant =
        Plant::with_layout(plant_params(cfg, "plant")?, &robot::layout(cfg)?, ParamGroup::Plant).map_err(core_error)?;
    if let Some((fault, _)) = robot::wheel_fault(cfg)? {
        plant = plant.with_fault(fault).map_err(core_error)?;
    }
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
    let noise = noise::signals(cfg, spec.dt)?;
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
    let faults = faults::faults(cfg, &plant, spec.dt)?;
    Ok(Setup { plant, law, reference, disturbance, noise, faults, spec, q0, v0, state })
}

/// Checks a config dict completely (parameters, B, initial state) without running it.
#[pyfunction]
fn validate(config: &Bound<'_, PyDict>) -> PyResult<()> {
    setup(config).map(|_| ())
}

/// The column names of a simulation log of a robot of `wheels` wheels, in order.
#[pyfunction]
#[pyo3(signature = (wheels=3))]
fn columns(wheels: usize) -> Vec<&'static str> {
    column_names(wheels)
}

/// The names of [`columns`].
fn column_names(wheels: usize) -> Vec<&'static str> {
    (0..n_columns(wheels)).map_while(|i| column(i, wheels)).collect()
}

/// Runs one law through the core's simulator.
fn run<C, R, D, F>(
    s: &Setup,
    law: &C,
    reference: &R,
    disturbance: &D,
    noise: &Signals,
    state: &mut C::State,
    sink: F,
) -> Summary
where
    C: TrackingController<f64>,
    R: Trajectory<f64>,
    D: omnictrl_core::reference::Disturbance<f64>,
    F: FnMut(&omnictrl_core::sim::Record<f64>),
{
    run_loop(&s.plant, law, reference, disturbance, noise, &s.faults, &s.spec, &s.q0, &s.v0, state, sink)
}

/// `(data, columns, info)` of a run.
type SimOutput<'py> = (Bound<'py, PyArray2<f64>>, Vec<&'static str>, Bound<'py, PyDict>);

/// Runs a closed-loop simulation; returns `(data, columns, info)`.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, config: &Bound<'py, PyDict>) -> PyResult<SimOutput<'py>> {
    let s = setup(config)?;
    let rows = s.spec.n_steps + 1;
    let reference = s.reference.get()?;
    let (disturbance, noise) = (s.disturbance, s.noise);
    let wheels = s.plant.n_wheels();
    let width = n_columns(wheels);
    let (data, summary) = py.detach(|| {
        // Not zeroed first (a pass over the whole log). Three wheels: each
        // row, of a size known when compiled, is written where it stays;
        // more: built on the stack and appended.
        let three = width == N_COLUMNS;
        let mut data3: Vec<[f64; N_COLUMNS]> = Vec::with_capacity(if three { rows } else { 0 });
        let mut data: Vec<f64> = Vec::with_capacity(if three { 0 } else { rows * width });
        let mut row = [0.0; MAX_COLUMNS];
        let sink = |rec: &omnictrl_core::sim::Record<f64>| {
            if three {
                let mut row3 = [0.0; N_COLUMNS];
                write_row(rec, 3, &mut row3);
                data3.push(row3);
            } else {
                write_row(rec, wheels, &mut row);
                data.extend_from_slice(&row[..width]);
            }
        };
        let summary = match &s.law {
            Law::Paper(c) => run(&s, c, &reference, &disturbance, &noise, &mut s.state.clone(), sink),
            Law::PaperF32 { ctrl, .. } => run(&s, ctrl, &reference, &disturbance, &noise, &mut s.state.cast(), sink),
            Law::ComputedTorque(c) => run(&s, c, &reference, &disturbance, &noise, &mut (), sink),
            Law::SlidingMode(c) => run(&s, c, &reference, &disturbance, &noise, &mut (), sink),
            Law::CascadePi(c) => run(&s, c, &reference, &disturbance, &noise, &mut CascadeState::default(), sink),
        };
        (if three { data3.into_flattened() } else { data }, summary)
    });
    let array = data.into_pyarray(py).reshape([rows, width])?;
    let info = PyDict::new(py);
    let m = match &s.law {
        Law::Paper(c) | Law::PaperF32 { design: c, .. } => *c.model(),
        _ => Plant::with_layout(
            plant_params(config, model_section(config)?)?,
            &robot::layout(config)?,
            ParamGroup::Model,
        )
        .map_err(core_error)?,
    };
    let t_of = |k: Option<usize>| k.map_or(f64::NAN, |k| k as f64 * s.spec.dt);
    info.set_item("n_steps", s.spec.n_steps)?;
    info.set_item("dt", s.spec.dt)?;
    let p = &s.plant;
    for (key, value) in [("a1", p.a1), ("a2", p.a2), ("a3", p.a3), ("b1", p.b1), ("b2", p.b2)] {
        info.set_item(key, value)?;
    }
    info.set_item("B", PyList::new(py, p.B.iter().map(|r| r[..wheels].to_vec()))?)?;
    info.set_item("B_model", PyList::new(py, m.B.iter().map(|r| r[..wheels].to_vec()))?)?;
    info.set_item("wheels", wheels)?;
    info.set_item("first_violation_t", t_of(summary.first_violation))?;
    info.set_item("first_invalid_t", t_of(summary.first_invalid))?;
    let f = &summary.frontend;
    info.set_item("frontend_gated", f.gated)?;
    info.set_item("frontend_longest_run", f.longest_run)?;
    info.set_item("frontend_accepted_after_k", f.accepted_after_k)?;
    info.set_item("frontend_invalid", f.invalid)?;
    Ok((array, column_names(wheels), info))
}

/// Native core of omnictrl.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(streamed::simulate_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(streamed::simulate_metrics_envelope, m)?)?;
    m.add_function(wrap_pyfunction!(streamed::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(streamed::simulate_batch_trace, m)?)?;
    m.add_function(wrap_pyfunction!(streamed::simulate_batch_overrides, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    m.add_function(wrap_pyfunction!(noise::noise_signals, m)?)?;
    m.add_function(wrap_pyfunction!(noise::noise_filter_gain, m)?)?;
    m.add_function(wrap_pyfunction!(robot::robot_model, m)?)?;
    maths::register(m)?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<controller::ControllerState>()?;
    m.add("Controller", m.getattr("PyController")?)?;
    Ok(())
}
