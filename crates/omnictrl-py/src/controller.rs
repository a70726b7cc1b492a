//! The controller for a user's own loop: the law a config selects, stepped
//! from Python, with its state.

use numpy::PyArray1;
use omnictrl_core::baselines::CascadeState;
use omnictrl_core::{AuxState, RefPoint, State, StepOutput, TrackingController};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::Vec3;
use crate::{law, vec3_arg, Law};

/// The controller's state between steps (opaque; create with `Controller.init_state`).
#[pyclass(module = "omnictrl._core")]
pub(crate) struct ControllerState {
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
pub(crate) struct PyController {
    inner: Law,
    /// The robot's number of wheels.
    wheels: usize,
}

/// A step's output as a dict: the common terms and the law's terms in the
/// paper's layout (`LawTerms::paper_layout`, as in the log).
fn output_dict<'py>(py: Python<'py>, out: &StepOutput<f64>, wheels: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let r = &out.report;
    let p = r.law.paper_layout();
    let arr = |v: &Vec3| PyArray1::from_slice(py, v);
    let n = wheels;
    d.set_item("tau_cmd", PyArray1::from_slice(py, &out.tau_cmd[..n]))?;
    d.set_item("tau", PyArray1::from_slice(py, &out.tau[..n]))?;
    d.set_item("dtau", PyArray1::from_slice(py, &p.dtau[..n]))?;
    d.set_item("unmet", arr(&r.unmet))?;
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
        ("margin1", &r.margin1),
        ("margin2", &r.margin2),
        ("b1_upper", &p.bounds.upper1),
        ("b1_lower", &p.bounds.lower1),
        ("b2_upper", &p.bounds.upper2),
        ("b2_lower", &p.bounds.lower2),
        ("b1_before", &p.bounds.before1),
        ("b2_before", &p.bounds.before2),
    ] {
        d.set_item(k, arr(v))?;
    }
    d.set_item("reopened1", p.bounds.reopened1.to_vec())?;
    d.set_item("reopened2", p.bounds.reopened2.to_vec())?;
    d.set_item("bounds_nominal", p.bounds.nominal)?;
    d.set_item("constraint_ok", r.constraint_ok)?;
    d.set_item("clipped", p.clipped)?;
    d.set_item("input_ok", r.input_ok)?;
    d.set_item("finite_ok", r.finite_ok)?;
    d.set_item("saturated", r.saturated[..n].to_vec())?;
    Ok(d)
}

#[pymethods]
impl PyController {
    /// Builds the controller from a config dict (`controller` and `model`, or
    /// `plant`, sections); `controller.law` selects the paper's law (default)
    /// or a baseline.
    #[new]
    fn new(config: &Bound<'_, PyDict>) -> PyResult<Self> {
        let wheels = crate::robot::layout(config)?.n_wheels();
        Ok(PyController { inner: law(config)?, wheels })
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

    /// The robot's number of wheels (the length of `tau`).
    #[getter]
    fn wheels(&self) -> usize {
        self.wheels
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
        output_dict(py, &out, self.wheels)
    }
}
