//! The model's maths for Python: the core's own functions evaluated on
//! arrays, each taking the config sections the rest of the binding accepts,
//! so that Python never recomputes what the core decides.

use crate::config::{config_error, core_error, from_py, to_py, PlantCfg, Vec3, LAW_DEFAULTS};
use crate::{check_finite3, paper_controller, reference};
use numpy::ndarray::ArrayD;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn};
use omnictrl_core::barrier::{self, BarrierParams};
use omnictrl_core::baselines::{CascadePiGains, ComputedTorqueGains, SlidingModeGains};
use omnictrl_core::linalg::det;
use omnictrl_core::noise::{Segment, WithNoise};
use omnictrl_core::plant::{input_matrix as core_input_matrix, invert_input_matrix};
use omnictrl_core::reference::{Disturbance, Sinusoid, SinusoidDisturbance, Trajectory};
use omnictrl_core::sim::{rk4_step, Initial, SimSpec};
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{ControllerParams, ParamGroup, Plant, PlantParams, RefPoint};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A plant section (`plant` or `model` layout), validated like the core's.
fn plant_section(obj: &Bound<'_, PyAny>) -> PyResult<PlantParams<f64>> {
    let p = from_py::<PlantCfg>(obj, "plant")?.params();
    p.validate(ParamGroup::Plant).map_err(core_error)?;
    Ok(p)
}

/// `obj` as a float64 array (any shape).
fn array<'py>(obj: &Bound<'py, PyAny>, field: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let np = obj.py().import("numpy")?;
    let a = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|_| config_error(field, format!("{field}: expected numbers")))?;
    a.extract().map_err(|_| config_error(field, format!("{field}: expected an array of numbers")))
}

/// Rows of 3-vectors from a `(3,)` or `(n, 3)` array; `true` for a single vector.
fn rows(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<(Vec<Vec3>, bool)> {
    let a = array(obj, field)?;
    let v = a.as_array();
    let shape = v.shape().to_vec();
    let flat: Vec<f64> = v.iter().copied().collect();
    match shape.as_slice() {
        [3] => Ok((vec![[flat[0], flat[1], flat[2]]], true)),
        [_, 3] => Ok((flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(), false)),
        _ => Err(config_error(field, format!("{field}: expected shape (3,) or (n, 3), got {shape:?}"))),
    }
}

/// The rows as a `(3,)` array when `one`, else `(n, 3)`.
fn rows_out<'py>(py: Python<'py>, rows: &[Vec3], one: bool) -> PyResult<Bound<'py, PyAny>> {
    if one {
        return Ok(PyArray1::from_slice(py, &rows[0]).into_any());
    }
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Ok(flat.into_pyarray(py).reshape([rows.len(), 3])?.into_any())
}

fn mat<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    flat.into_pyarray(py).reshape([3, 3])
}

/// The input matrix B of (5) for a plant section, its inverse and whether
/// the core counts it invertible (the test `Plant::new` applies).
///
/// Returns `{"B": (3, 3), "B_inv": (3, 3) or None, "invertible": bool, "det": float}`.
#[pyfunction]
fn input_matrix<'py>(py: Python<'py>, plant: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let c = plant_section(plant)?.coefficients();
    let b = core_input_matrix(c.b1, c.b2);
    let inv = invert_input_matrix(&b);
    let d = PyDict::new(py);
    d.set_item("B", mat(py, &b)?)?;
    d.set_item("B_inv", inv.map(|m| mat(py, &m)).transpose()?)?;
    d.set_item("invertible", inv.is_some())?;
    d.set_item("det", det(&b))?;
    Ok(d)
}

/// The coefficients `a1, a2, a3, b1, b2` of (5) for a plant section.
#[pyfunction]
fn model_coefficients<'py>(py: Python<'py>, plant: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let c = plant_section(plant)?.coefficients();
    let d = PyDict::new(py);
    for (k, v) in [("a1", c.a1), ("a2", c.a2), ("a3", c.a3), ("b1", c.b1), ("b2", c.b2)] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The drift `A1 V + F(V)` of (5) for body velocities `V`, shape `(3,)` or
/// `(n, 3)` (same shape out).
#[pyfunction]
fn drift<'py>(py: Python<'py>, plant: &Bound<'py, PyAny>, v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let p = Plant::new(plant_section(plant)?, ParamGroup::Plant).map_err(core_error)?;
    let (vs, one) = rows(v, "V")?;
    let out: Vec<Vec3> = vs.iter().map(|x| p.drift(x)).collect();
    rows_out(py, &out, one)
}

/// The barrier terms (16), (18) element-wise for errors `e` and bounds `b`
/// (broadcast to the shape of `e`): `h`, `lambda`, `cos2` and the margin
/// `b - |e|`. With `clip`, the terms are taken at the error clipped to
/// `(1 - clip) b` as the controller does (`clipped` says where).
#[pyfunction]
#[pyo3(signature = (e, b, clip=None))]
fn barrier_terms<'py>(
    py: Python<'py>,
    e: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    clip: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let e = array(e, "e")?;
    let b = array(b, "b")?;
    let (e, b) = (e.as_array(), b.as_array());
    let b = b.broadcast(e.raw_dim()).ok_or_else(|| {
        config_error("b", format!("b: shape {:?} does not broadcast to e's {:?}", b.shape(), e.shape()))
    })?;
    if let Some(c) = clip {
        let bp = BarrierParams { clip: c, ..BarrierParams::<f64>::paper() };
        bp.validate().map_err(core_error)?;
    }
    let shape = e.shape().to_vec();
    let n = e.len();
    let (mut h, mut lambda, mut cos2, mut margin) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut clipped = vec![false; n];
    for (k, (&e, &b)) in e.iter().zip(b.iter()).enumerate() {
        let (ec, was) = match clip {
            Some(c) => barrier::clip(e, b, c),
            None => (e, false),
        };
        let t = barrier::terms(ec, b); // (16), (18)
        (h[k], lambda[k], cos2[k], margin[k], clipped[k]) = (t.h, t.lambda, t.cos2, barrier::margin(e, b), was);
    }
    let shaped = |v: Vec<f64>| ArrayD::from_shape_vec(shape.clone(), v).map(|a| PyArrayDyn::from_owned_array(py, a));
    let bad = |_| config_error("e", "e: inconsistent shape".to_owned());
    let d = PyDict::new(py);
    d.set_item("h", shaped(h).map_err(bad)?)?;
    d.set_item("lambda", shaped(lambda).map_err(bad)?)?;
    d.set_item("cos2", shaped(cos2).map_err(bad)?)?;
    d.set_item("margin", shaped(margin).map_err(bad)?)?;
    let flags = ArrayD::from_shape_vec(shape.clone(), clipped).map_err(bad)?;
    d.set_item("clipped", PyArrayDyn::from_owned_array(py, flags))?;
    Ok(d)
}

/// The nominal bounds a config's controller moves its constraint set along
/// (F5)–(F8) of docs/funnels.md, at the times `t` (1-D, s): the upper sides
/// `b1`, `b2` and their rates `db1`, `db2` (each `(n, 3)`), and the lower
/// sides' ratios `lower1`, `lower2` (`(3,)`: the lower side is the ratio
/// times the upper, so it moves at the same relative rate).
#[pyfunction]
fn nominal_bounds<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let ctrl = paper_controller(config)?;
    let p = ctrl.barrier().params();
    let times = array(t, "t")?;
    let times: Vec<f64> = times.as_array().iter().copied().collect();
    let d = PyDict::new(py);
    for (name, b0, shape, lower) in [("1", &p.b1, &p.shape1, &p.lower1), ("2", &p.b2, &p.shape2, &p.lower2)] {
        let mut b = Vec::with_capacity(times.len());
        let mut db = Vec::with_capacity(times.len());
        for &t in &times {
            let m: [_; 3] = core::array::from_fn(|i| shape.at(i, b0[i], t)); // (F5)–(F8)
            b.push([m[0].b, m[1].b, m[2].b]);
            db.push([m[0].db, m[1].db, m[2].db]);
        }
        d.set_item(format!("b{name}"), rows_out(py, &b, false)?)?;
        d.set_item(format!("db{name}"), rows_out(py, &db, false)?)?;
        d.set_item(format!("lower{name}"), PyArray1::from_slice(py, lower))?;
    }
    Ok(d)
}

/// The virtual control (18) of the paper's controller a config builds
/// (`controller` and `model` or `plant`), at poses `q` with the reference
/// `q_r`, `q_r'` and the auxiliary state `beta1` (zero if not given); each
/// `(3,)` or `(n, 3)`.
///
/// Returns `{"alpha", "e1", "h1", "lambda1", "world"}` (arrays shaped like
/// `q`) and `"clipped"` (bool, same shape).
#[pyfunction]
#[pyo3(signature = (config, q, q_r, q_r_dot, beta1=None))]
fn virtual_control<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    q: &Bound<'py, PyAny>,
    q_r: &Bound<'py, PyAny>,
    q_r_dot: &Bound<'py, PyAny>,
    beta1: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ctrl = paper_controller(config)?;
    let (qs, one) = rows(q, "q")?;
    let n = qs.len();
    let take = |obj: &Bound<'py, PyAny>, field: &str| -> PyResult<Vec<Vec3>> {
        let (r, single) = rows(obj, field)?;
        match (single, r.len()) {
            (true, _) => Ok(vec![r[0]; n]),
            (false, m) if m == n => Ok(r),
            _ => Err(config_error(field, format!("{field}: {} rows for {n} poses", r.len()))),
        }
    };
    let (qr, dqr) = (take(q_r, "q_r")?, take(q_r_dot, "q_r_dot")?);
    let b1 = match beta1 {
        Some(b) => take(b, "beta1")?,
        None => vec![[0.0; 3]; n],
    };
    let mut out: [Vec<Vec3>; 5] = Default::default();
    let mut clipped = Vec::with_capacity(n);
    for k in 0..n {
        let r = RefPoint { q: qr[k], dq: dqr[k], ddq: [0.0; 3] };
        let vc = ctrl.virtual_control(&qs[k], &r, &b1[k]);
        let terms = vc.terms;
        out[0].push(vc.alpha);
        out[1].push(vc.e1);
        out[2].push([terms[0].h, terms[1].h, terms[2].h]);
        out[3].push([terms[0].lambda, terms[1].lambda, terms[2].lambda]);
        out[4].push(vc.world);
        clipped.push(vc.clipped);
    }
    let d = PyDict::new(py);
    for (key, v) in ["alpha", "e1", "h1", "lambda1", "world"].iter().zip(&out) {
        d.set_item(*key, rows_out(py, v, one)?)?;
    }
    let flags: Vec<Vec<bool>> = clipped.iter().map(|c| c.to_vec()).collect();
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (flags, "bool"))?;
    d.set_item("clipped", if one { arr.get_item(0)? } else { arr })?;
    Ok(d)
}

/// `(q, V)` as two `(3,)` arrays.
type PoseVelocity<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// A disturbance held constant.
struct Held(Vec3);

impl Disturbance<f64> for Held {
    fn eval(&self, _t: f64) -> Vec3 {
        self.0
    }
}

/// `n` RK4 steps of length `h` of the core's plant (a plant section) from
/// `(q, V)` with the torque `tau` held: the disturbance is `d` held (zero if
/// not given) or, with `disturbance` (a config with a `disturbance`
/// section), that disturbance evaluated at the stage times from `t`, plus,
/// with `noise = (start, end)`, the disturbance noise's samples at `t` and
/// `t + n h`, interpolated linearly as the simulator does.
///
/// `robot` (a config with a `robot` section, and a `faults` section if a
/// wheel fails) gives the wheels (the paper's robot without it); `tau` has
/// one torque per wheel, and a failing wheel delivers its share of it from
/// its start time (evaluated at `t`, then held, as the simulator does).
///
/// Returns `(q, V)` at `t + n h`, arrays of shape (3,).
#[pyfunction]
#[pyo3(signature = (plant, q, v, tau, h, d=None, n=1, t=0.0, disturbance=None, robot=None, noise=None))]
#[allow(clippy::too_many_arguments)]
fn plant_step<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    h: f64,
    d: Option<&Bound<'py, PyAny>>,
    n: usize,
    t: f64,
    disturbance: Option<&Bound<'py, PyDict>>,
    robot: Option<&Bound<'py, PyDict>>,
    noise: Option<(Vec3, Vec3)>,
) -> PyResult<PoseVelocity<'py>> {
    let params = plant_section(plant)?;
    let mut p = match robot {
        Some(cfg) => Plant::with_layout(params, &crate::robot::layout(cfg)?, ParamGroup::Plant),
        None => Plant::new(params, ParamGroup::Plant),
    }
    .map_err(core_error)?;
    if let Some((fault, _)) = robot.map(crate::robot::wheel_fault).transpose()?.flatten() {
        p = p.with_fault(fault).map_err(core_error)?;
    }
    let wheels: Vec<f64> = tau
        .extract()
        .map_err(|_| config_error("tau", format!("tau: expected {} numbers (one per wheel)", p.n_wheels())))?;
    if wheels.len() != p.n_wheels() {
        return Err(config_error(
            "tau",
            format!("tau: {} numbers given for a robot of {} wheels", wheels.len(), p.n_wheels()),
        ));
    }
    let mut held = [0.0; MAX_WHEELS];
    held[..wheels.len()].copy_from_slice(&wheels);
    let tau_wheels = p.delivered(t, &held); // a failing wheel delivers lambda tau_i
    let one = |obj: &Bound<'py, PyAny>, field: &str| -> PyResult<Vec3> {
        match rows(obj, field)? {
            (r, true) => Ok(r[0]),
            _ => Err(config_error(field, format!("{field}: expected 3 numbers"))),
        }
    };
    let (mut qv, mut vv) = (one(q, "q")?, one(v, "V")?);
    if !(h.is_finite() && h > 0.0) {
        return Err(config_error("h", format!("h = {h}: allowed range: > 0 and finite")));
    }
    match disturbance {
        Some(cfg) => {
            let base = crate::disturbance(cfg)?;
            if let Some((a, b)) = &noise {
                check_finite3("plant_step", "noise", a)?;
                check_finite3("plant_step", "noise", b)?;
            }
            let segment = noise.map(|(start, end)| Segment { t0: t, dt: n as f64 * h, start, end });
            let dist = WithNoise { base: &base, noise: segment };
            let mut d = dist.eval(t); // d at the start of the step, then carried as the simulator does
            for k in 0..n {
                d = rk4_step(&p, &dist, t + k as f64 * h, h, &mut qv, &mut vv, &tau_wheels, &d);
            }
        }
        None => {
            let held_d = Held(d.map(|d| one(d, "d")).transpose()?.unwrap_or([0.0; 3]));
            check_finite3("plant_step", "d", &held_d.0)?;
            for k in 0..n {
                rk4_step(&p, &held_d, t + k as f64 * h, h, &mut qv, &mut vv, &tau_wheels, &held_d.0);
            }
        }
    }
    Ok((PyArray1::from_slice(py, &qv), PyArray1::from_slice(py, &vv)))
}

/// The reference of a config (its `reference` section) at the times `t`
/// (a number or a 1-D array): `{"q": q_r, "dq": q_r', "ddq": q_r''}`, each
/// of shape `(n, 3)` (`(3,)` for a number).
#[pyfunction]
fn eval_reference<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyDict>,
    t: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let data = reference(config)?;
    let r = data.get()?;
    let ts = array(t, "t")?;
    let ts_view = ts.as_array();
    let one = ts_view.ndim() == 0;
    if ts_view.ndim() > 1 {
        return Err(config_error("t", "t: expected a number or a 1-D array".to_owned()));
    }
    let points: Vec<RefPoint<f64>> = ts_view.iter().map(|&t| r.eval(t)).collect();
    let d = PyDict::new(py);
    let part = |f: fn(&RefPoint<f64>) -> Vec3| points.iter().map(f).collect::<Vec<_>>();
    d.set_item("q", rows_out(py, &part(|p| p.q), one)?)?;
    d.set_item("dq", rows_out(py, &part(|p| p.dq), one)?)?;
    d.set_item("ddq", rows_out(py, &part(|p| p.ddq), one)?)?;
    Ok(d)
}

fn list<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyList>> {
    PyList::new(py, v)
}

fn plant_dict<'py>(py: Python<'py>, p: &PlantParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [("m", p.m), ("L", p.l), ("r", p.r), ("Iv", p.iv), ("Iw", p.iw), ("c", p.c), ("n", p.n)] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The core's defaults (the paper's scenario) as a config dict in the
/// layout every function of this module accepts: sections `plant`, `model`,
/// `controller` (every key, the alternatives' defaults included),
/// `reference`, `disturbance`, `initial` and `sim`.
#[pyfunction]
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = ControllerParams::<f64>::paper();
    let cfg = PyDict::new(py);
    cfg.set_item("plant", plant_dict(py, &PlantParams::paper())?)?;
    cfg.set_item("model", plant_dict(py, &p.model)?)?;
    let c = PyDict::new(py);
    // Every block's and every law's keys with their defaults, as the core writes them.
    let blocks = [
        to_py(py, &p.backstepping)?,
        to_py(py, &p.barrier)?,
        to_py(py, &p.surface)?,
        to_py(py, &p.rbf)?,
        to_py(py, &p.aux)?,
        to_py(py, &p.saturation)?,
        to_py(py, &p.frontend)?,
        to_py(py, &LAW_DEFAULTS)?,
        to_py(py, &ComputedTorqueGains::<f64>::default())?,
        to_py(py, &SlidingModeGains::<f64>::default())?,
        to_py(py, &CascadePiGains::<f64>::default())?,
    ];
    for block in blocks {
        c.update(block.cast::<PyDict>()?.as_mapping())?;
    }
    for (key, value) in crate::robot::allocation_defaults(py)? {
        c.set_item(key, value)?;
    }
    cfg.set_item("controller", c)?;
    let s = Sinusoid::<f64>::paper();
    let r = PyDict::new(py);
    r.set_item("type", "sinusoid")?;
    for (k, v) in
        [("amplitude", s.amplitude), ("omega", s.omega), ("phase", s.phase), ("offset", s.offset), ("rate", s.rate)]
    {
        r.set_item(k, list(py, &v)?)?;
    }
    cfg.set_item("reference", r)?;
    let dist = SinusoidDisturbance::<f64>::paper();
    let d = PyDict::new(py);
    for (k, v) in [("amplitude", dist.amplitude), ("omega", dist.omega), ("phase", dist.phase), ("bias", dist.bias)] {
        d.set_item(k, list(py, &v)?)?;
    }
    cfg.set_item("disturbance", d)?;
    let init = Initial::<f64>::paper();
    let i = PyDict::new(py);
    for (k, v) in [("q", init.q), ("V", init.v), ("beta1", init.aux.beta1), ("beta2", init.aux.beta2)] {
        i.set_item(k, list(py, &v)?)?;
    }
    cfg.set_item("initial", i)?;
    let spec = SimSpec::<f64>::paper();
    let sim = PyDict::new(py);
    sim.set_item("duration", spec.duration())?;
    sim.set_item("dt", spec.dt)?;
    sim.set_item("substeps", spec.substeps)?;
    cfg.set_item("sim", sim)?;
    Ok(cfg)
}

/// Adds the functions of this module to `omnictrl._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(input_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(model_coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(drift, m)?)?;
    m.add_function(wrap_pyfunction!(barrier_terms, m)?)?;
    m.add_function(wrap_pyfunction!(virtual_control, m)?)?;
    m.add_function(wrap_pyfunction!(nominal_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(plant_step, m)?)?;
    m.add_function(wrap_pyfunction!(eval_reference, m)?)?;
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    Ok(())
}
