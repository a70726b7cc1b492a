//! The config dict, deserialised with serde (`pythonize`): one struct per
//! section in the layout the Python package sends, then the core's types.
//!
//! Errors name the field as the core's do: `ConfigError(message, field)`
//! with `field` the dotted key (`controller.k1`) and the message starting
//! with the key and, for an element, its index (`controller.k2[1]: expected
//! a number`). Unknown keys are ignored (the Python layer reports them).

use omnictrl_core::differentiator::Levant;
use omnictrl_core::rbf::Rbf;
use omnictrl_core::{
    Auxiliary, Backstepping, BarrierParams, Compensation, ControllerParams, CrossTerm, Error, Lyapunov, PlantParams,
    RbfParams, Saturation, Surface,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use pythonize::Depythonizer;
use serde::de::{self, DeserializeOwned, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

create_exception!(_core, ConfigError, PyValueError, "A configuration the core refuses: args = (message, field).");

/// A 3-vector over the axes (x, y, theta) or the wheels.
pub type Vec3 = [f64; 3];

/// `ConfigError(message, field)`.
pub fn config_error(field: &str, message: String) -> PyErr {
    ConfigError::new_err((message, field.to_owned()))
}

/// A core error as a `ConfigError`.
pub fn core_error(e: Error) -> PyErr {
    config_error(e.field(), e.to_string())
}

/// Marks the messages of this module's leaf types, so that the error
/// translation can tell them from the deserialiser's own.
const MARK: char = '\u{1}';

fn marked<E: de::Error>(msg: impl core::fmt::Display) -> E {
    E::custom(format!("{MARK}{msg}"))
}

/// `e` if it is one of ours or serde's "missing field" (which reaches a leaf
/// type through its `Deserialize`), else the marked `expected {what}`.
fn expected<E: de::Error>(e: E, what: &str) -> E {
    let msg = e.to_string();
    if msg.starts_with(MARK) || msg.starts_with("missing field") {
        e
    } else {
        marked(format!("expected {what}"))
    }
}

/// A number (`int` or `float`).
#[derive(Debug, Clone, Copy)]
pub struct Num(pub f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        f64::deserialize(d).map(Num).map_err(|e| expected(e, "a number"))
    }
}

/// A string.
#[derive(Debug, Clone)]
pub struct Text(pub String);

impl<'de> Deserialize<'de> for Text {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        String::deserialize(d).map(Text).map_err(|e| expected(e, "a string"))
    }
}

/// `true` or `false`.
#[derive(Debug, Clone, Copy)]
pub struct Flag(pub bool);

/// Accepts a boolean only (not any truthy value).
struct FlagVisitor;

impl Visitor<'_> for FlagVisitor {
    type Value = Flag;
    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("true or false")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Flag, E> {
        Ok(Flag(v))
    }
}

impl<'de> Deserialize<'de> for Flag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(FlagVisitor).map_err(|e| expected(e, "true or false"))
    }
}

/// A non-negative integer.
#[derive(Debug, Clone, Copy)]
pub struct Count(pub u64);

impl<'de> Deserialize<'de> for Count {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        u64::deserialize(d).map(Count).map_err(|e| expected(e, "a non-negative integer"))
    }
}

/// A list of exactly `K` numbers; `what` names it in the error.
struct NumbersVisitor<const K: usize>(&'static str);

impl<'de, const K: usize> Visitor<'de> for NumbersVisitor<K> {
    type Value = [f64; K];
    fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.0)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = [0.0; K];
        let mut n = 0;
        while let Some(Num(x)) = seq.next_element::<Num>()? {
            if n < K {
                out[n] = x;
            }
            n += 1;
        }
        if n != K {
            return Err(marked(format!("expected {K} numbers, got {n}")));
        }
        Ok(out)
    }
}

/// Deserialises `K` numbers, turning the deserialiser's own refusal (not a
/// sequence) into `expected {what}`.
fn numbers<'de, D: Deserializer<'de>, const K: usize>(d: D, what: &'static str) -> Result<[f64; K], D::Error> {
    d.deserialize_seq(NumbersVisitor::<K>(what)).map_err(|e| expected(e, what))
}

/// `[a, b, c]`.
#[derive(Debug, Clone, Copy)]
pub struct V3(pub Vec3);

impl<'de> Deserialize<'de> for V3 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        numbers::<D, 3>(d, "a list of 3 numbers").map(V3)
    }
}

/// `[a, b]`.
#[derive(Debug, Clone, Copy)]
pub struct V2(pub [f64; 2]);

impl<'de> Deserialize<'de> for V2 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        numbers::<D, 2>(d, "2 numbers").map(V2)
    }
}

/// One 3-vector `[a, b, c]` or rows of them `[[a, b, c], ...]`.
#[derive(Debug, Clone)]
pub struct Rows3(pub Vec<Vec3>);

impl<'de> Deserialize<'de> for Rows3 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum OneOrMany {
            One(V3),
            Many(Vec<V3>),
        }
        match OneOrMany::deserialize(d) {
            Ok(OneOrMany::One(v)) => Ok(Rows3(vec![v.0])),
            Ok(OneOrMany::Many(rows)) => Ok(Rows3(rows.into_iter().map(|r| r.0).collect())),
            Err(e) => Err(expected(e, "a list of 3 numbers or rows of them")),
        }
    }
}

/// Keys whose values are tables read as numpy arrays, not deserialised.
const TABLES: [&str; 2] = ["noise", "W"];

/// `obj` with numpy arrays and scalars turned into lists and floats
/// (`tolist()`), tuples into lists, recursively: the deserialiser takes
/// lists, and a config may hold numpy values where the old parser accepted
/// them. The tables of [`TABLES`] are left out (they are read as arrays).
fn plain<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    if let Ok(d) = obj.cast::<PyDict>() {
        let out = PyDict::new(py);
        for (k, v) in d.iter() {
            let table = k.extract::<&str>().is_ok_and(|k| TABLES.contains(&k));
            if !table {
                out.set_item(k, plain(&v)?)?;
            }
        }
        return Ok(out.into_any());
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'py, PyAny>> = obj.try_iter()?.map(|x| plain(&x?)).collect::<PyResult<_>>()?;
        return Ok(PyList::new(py, items)?.into_any());
    }
    let numpy = obj.get_type().module().is_ok_and(|m| m.to_str().is_ok_and(|m| m == "numpy"));
    if numpy && obj.hasattr("tolist")? {
        return obj.call_method0("tolist");
    }
    Ok(obj.clone())
}

/// Deserialises `obj` (the value at `prefix`) into `T`; errors name the field.
pub fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, prefix: &str) -> PyResult<T> {
    let obj = plain(obj)?;
    let mut de = Depythonizer::from_object(&obj);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let inner = e.path().to_string();
        let path = match (prefix.is_empty(), inner.as_str()) {
            (_, ".") => prefix.to_owned(),
            (true, p) => p.to_owned(),
            (false, p) => format!("{prefix}.{p}"),
        };
        translate(&path, &e.into_inner().to_string())
    })
}

/// The `ConfigError` for a deserialisation error `msg` at `path`.
fn translate(path: &str, msg: &str) -> PyErr {
    if let Some(key) = msg.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`')) {
        let field = if path.is_empty() { key.to_owned() } else { format!("{path}.{key}") };
        return config_error(&field, format!("{field}: missing"));
    }
    let field = strip_indices(path);
    match msg.strip_prefix(MARK) {
        Some(m) => config_error(&field, format!("{path}: {m}")),
        // Only a section (a struct) is left to the deserialiser itself.
        None => config_error(&field, format!("{path}: expected a table")),
    }
}

/// `controller.k2[1]` → `controller.k2`.
fn strip_indices(path: &str) -> String {
    path.split('[').next().unwrap_or(path).to_owned()
}

/// A section of the config dict, deserialised.
pub fn section<T: DeserializeOwned>(cfg: &Bound<'_, PyDict>, name: &str) -> PyResult<T> {
    match cfg.get_item(name)? {
        Some(v) => from_py(&v, name),
        None => Err(config_error(name, format!("{name}: missing section"))),
    }
}

/// The nominal model's section: `model`, or `plant` when there is none.
pub fn model_section(cfg: &Bound<'_, PyDict>) -> PyResult<&'static str> {
    Ok(if cfg.contains("model")? { "model" } else { "plant" })
}

/// `[plant]` and `[model]`: the robot's parameters (SI units).
#[derive(Debug, Clone, Copy, Deserialize)]
#[allow(non_snake_case)]
pub struct PlantCfg {
    m: Num,
    L: Num,
    r: Num,
    Iv: Num,
    Iw: Num,
    c: Num,
    n: Num,
}

impl PlantCfg {
    /// The core's parameters.
    pub fn params(&self) -> PlantParams<f64> {
        PlantParams { m: self.m.0, l: self.L.0, r: self.r.0, iv: self.Iv.0, iw: self.Iw.0, c: self.c.0, n: self.n.0 }
    }
}

/// The `[plant]` or `[model]` section as the core's parameters.
pub fn plant_params(cfg: &Bound<'_, PyDict>, name: &str) -> PyResult<PlantParams<f64>> {
    Ok(section::<PlantCfg>(cfg, name)?.params())
}

/// The keys of `[controller]` that select the law and its arithmetic.
#[derive(Debug, Clone, Deserialize)]
pub struct LawCfg {
    law: Option<Text>,
    precision: Option<Text>,
}

impl LawCfg {
    /// `controller.law` (default: the paper's, `"blf-dsc"`).
    pub fn law(&self) -> &str {
        self.law.as_ref().map_or("blf-dsc", |t| t.0.as_str())
    }

    /// `controller.precision` (default `"f64"`), checked.
    pub fn precision(&self) -> PyResult<&str> {
        let p = self.precision.as_ref().map_or("f64", |t| t.0.as_str());
        if p != "f64" && p != "f32" {
            return Err(config_error(
                "controller.precision",
                format!("controller.precision = {p:?}: allowed values: \"f64\", \"f32\""),
            ));
        }
        Ok(p)
    }
}

/// The keys of `[controller]` the paper's law reads.
#[derive(Debug, Clone, Deserialize)]
#[allow(non_snake_case)]
pub struct PaperCfg {
    k1: V3,
    k2: V3,
    b1: V3,
    b2: V3,
    L1: V3,
    L2: V3,
    r1: Num,
    r2: Num,
    rho: Num,
    rho_w: Num,
    rbf_nodes: Count,
    rbf_centres: Option<Vec<V3>>,
    rbf_centre_range: Option<V2>,
    rbf_width: Num,
    tau_min: V3,
    tau_max: V3,
    cross_term: Text,
    cross_eps: Option<Num>,
    compensation: Text,
    barrier_clip: Num,
    surface: Option<Text>,
    tau_f: Option<Num>,
    lyapunov: Option<Text>,
    rbf: Option<Flag>,
    dtau_max: Option<V3>,
    beta2_max: Option<V3>,
}

/// `Some(value)` or the error of a missing key.
fn required<T: Copy>(value: Option<T>, field: &str) -> PyResult<T> {
    value.ok_or_else(|| config_error(field, format!("{field}: missing")))
}

/// The error of a string option outside its values.
fn not_allowed(field: &str, value: &str, allowed: &str) -> PyErr {
    config_error(field, format!("{field} = {value:?}: allowed values: {allowed}"))
}

impl PaperCfg {
    /// The core's parameters, with the nominal model `model`.
    pub fn params(&self, model: PlantParams<f64>) -> PyResult<ControllerParams<f64>> {
        let nodes = usize::try_from(self.rbf_nodes.0).unwrap_or(usize::MAX);
        let mut centres = [[0.0; 3]; 64];
        match &self.rbf_centres {
            Some(rows) => {
                let field = "controller.rbf_centres";
                if rows.len() != nodes {
                    return Err(config_error(
                        field,
                        format!("{field}: {} centres given for rbf_nodes = {nodes}", rows.len()),
                    ));
                }
                for (dst, src) in centres.iter_mut().zip(rows) {
                    *dst = src.0;
                }
            }
            None => {
                let range = required(self.rbf_centre_range, "controller.rbf_centre_range")?.0;
                centres = Rbf::<f64, 64>::uniform_centres(nodes, range[0], range[1]);
            }
        }
        let num = |v: Option<Num>, field: &str| required(v, field).map(|n| n.0);
        let vec = |v: Option<V3>, field: &str| required(v, field).map(|n| n.0);
        let cross_term = match self.cross_term.0.as_str() {
            "nonsingular" => CrossTerm::NonSingular,
            "paper" => CrossTerm::Paper { eps: num(self.cross_eps, "controller.cross_eps")? },
            other => return Err(not_allowed("controller.cross_term", other, "\"nonsingular\", \"paper\"")),
        };
        let compensation = match self.compensation.0.as_str() {
            "eq7" => Compensation::Eq7,
            "eq21" => Compensation::Eq21,
            "off" => Compensation::Off,
            "limited" => Compensation::Limited {
                dtau_max: vec(self.dtau_max, "controller.dtau_max")?,
                beta2_max: vec(self.beta2_max, "controller.beta2_max")?,
            },
            other => {
                return Err(not_allowed("controller.compensation", other, "\"eq7\", \"eq21\", \"off\", \"limited\""))
            }
        };
        let surface = match self.surface.as_ref().map_or("levant", |t| t.0.as_str()) {
            "levant" => Surface::Levant(Levant { r1: self.r1.0, r2: self.r2.0 }),
            "first-order" => Surface::FirstOrder { tau_f: num(self.tau_f, "controller.tau_f")? },
            "exact" => Surface::Exact,
            other => return Err(not_allowed("controller.surface", other, "\"levant\", \"first-order\", \"exact\"")),
        };
        let lyapunov = match self.lyapunov.as_ref().map_or("barrier", |t| t.0.as_str()) {
            "barrier" => Lyapunov::Barrier,
            "quadratic" => Lyapunov::Quadratic,
            other => return Err(not_allowed("controller.lyapunov", other, "\"barrier\", \"quadratic\"")),
        };
        Ok(ControllerParams {
            model,
            backstepping: Backstepping { k1: self.k1.0, k2: self.k2.0, cross_term },
            barrier: BarrierParams { b1: self.b1.0, b2: self.b2.0, lyapunov, clip: self.barrier_clip.0 },
            surface,
            rbf: RbfParams {
                enabled: self.rbf.is_none_or(|f| f.0),
                nodes,
                centres,
                width: self.rbf_width.0,
                rho: self.rho.0,
                rho_w: self.rho_w.0,
            },
            aux: Auxiliary { l1: self.L1.0, l2: self.L2.0, compensation },
            saturation: Saturation { min: self.tau_min.0, max: self.tau_max.0 },
        })
    }
}

/// The keys of `[controller]` every baseline reads.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct BaselineCfg {
    /// Lower torque limits, N m.
    pub tau_min: V3,
    /// Upper torque limits, N m.
    pub tau_max: V3,
    /// Report bounds on `e1`.
    pub b1: V3,
    /// Report bounds on `e2`.
    pub b2: V3,
}

/// Computed-torque gains.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct ComputedTorqueCfg {
    /// Pose gain, 1/s².
    pub ct_kp: V3,
    /// Rate gain, 1/s.
    pub ct_kd: V3,
}

/// Sliding-mode gains.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct SlidingModeCfg {
    /// Surface slope, 1/s.
    pub smc_lambda: V3,
    /// Switching gain.
    pub smc_k: V3,
    /// Boundary-layer width.
    pub smc_phi: V3,
}

/// Cascade PI gains.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct CascadePiCfg {
    /// Outer pose gain, 1/s.
    pub cascade_kp_pose: V3,
    /// Wheel proportional gain.
    pub cascade_kp: V3,
    /// Wheel integral gain.
    pub cascade_ki: V3,
}

/// `[reference]`: the keys of both types (`sinusoid`, `spline`).
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceCfg {
    /// `"sinusoid"` or `"spline"`.
    #[serde(rename = "type")]
    pub kind: Text,
    /// Sinusoid amplitudes.
    pub amplitude: Option<V3>,
    /// Sinusoid angular frequencies, rad/s.
    pub omega: Option<V3>,
    /// Sinusoid phases, rad.
    pub phase: Option<V3>,
    /// Offsets.
    pub offset: Option<V3>,
    /// Constant rates added to the sinusoid.
    pub rate: Option<V3>,
    /// Spline break times, s.
    pub breaks: Option<Vec<Num>>,
    /// Spline coefficients `[segment][axis][4]`.
    pub coeffs: Option<Vec<Vec<Vec<Num>>>>,
}

/// `[disturbance]`, without its sampled table (read as an array).
#[derive(Debug, Clone, Deserialize)]
pub struct DisturbanceCfg {
    /// Amplitudes per sinusoid (one row or several).
    pub amplitude: Rows3,
    /// Angular frequencies per sinusoid, rad/s.
    pub omega: Rows3,
    /// Phases per sinusoid, rad.
    pub phase: Rows3,
    /// Constant bias.
    pub bias: V3,
}

/// `[initial]`, without the weights (read as an array).
#[derive(Debug, Clone, Copy, Deserialize)]
#[allow(non_snake_case)]
pub struct InitialCfg {
    /// Pose.
    pub q: V3,
    /// Body velocity.
    pub V: V3,
    /// Auxiliary state beta1.
    pub beta1: V3,
    /// Auxiliary state beta2.
    pub beta2: V3,
}

/// `[sim]`.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct SimCfg {
    /// Controller period, s.
    pub dt: Num,
    /// Duration, s.
    pub duration: Num,
    /// RK4 sub-steps per period.
    pub substeps: SubSteps,
}

/// `sim.substeps`: an integer >= 1 (checked by the core).
#[derive(Debug, Clone, Copy)]
pub struct SubSteps(pub u32);

impl<'de> Deserialize<'de> for SubSteps {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        u32::deserialize(d).map(SubSteps).map_err(|e| expected(e, "an integer >= 1"))
    }
}
