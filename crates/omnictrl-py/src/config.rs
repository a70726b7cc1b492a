//! The config dict, deserialised with serde ([`PyDe`]): the sections other
//! than `[controller]` into one struct each here, the `[controller]` table
//! into the core's own parameter structs (each law's gains and each block of
//! the paper's law reads its keys of that one flat table; the core's `serde`
//! feature names their fields by the keys), so a gain added to the core
//! needs no change here.
//!
//! Errors name the field as the core's do: `ConfigError(message, field)`
//! with `field` the dotted key (`controller.k1`) and the message starting
//! with the key and, for an element, its index (`controller.k2[1]: expected
//! a number`). Unknown keys are ignored (the Python layer reports them).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::de::{self, DeserializeOwned, Deserializer, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

use omnictrl_core::{Error, PlantParams};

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

/// Marks the messages of this module's leaf types and of [`PyDe`], so that
/// the error translation can tell them from serde's own.
const MARK: char = '\u{1}';

/// Marks a message that follows the key without a colon (`= "x": allowed values: ...`).
const VALUE_MARK: char = '\u{2}';

fn marked<E: de::Error>(msg: impl core::fmt::Display) -> E {
    E::custom(format!("{MARK}{msg}"))
}

/// The error of [`PyDe`]: a message.
#[derive(Debug)]
pub struct DeError(String);

impl core::fmt::Display for DeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DeError {}

impl de::Error for DeError {
    fn custom<M: core::fmt::Display>(msg: M) -> Self {
        DeError(msg.to_string())
    }
}

/// A serde deserialiser over the plain Python values of a config (dicts
/// with string keys, lists, numbers, booleans, strings, `None`; see
/// [`plain`]). A value of the wrong kind is refused in the words of the type
/// asked for: `expected a number` (a float), `expected a list of 3 numbers`
/// and `expected 3 numbers, got 2` (an array: the core's arrays hold
/// numbers), `expected true or false`, `expected a non-negative integer`
/// (`u64`, `usize`), `expected a string`, and for a name of the core's
/// enums (`surface = "x"`) the allowed names.
pub struct PyDe<'py>(Bound<'py, PyAny>);

/// The items of a Python list.
struct PySeq<'py> {
    items: Vec<Bound<'py, PyAny>>,
    next: usize,
}

impl<'de, 'py> SeqAccess<'de> for PySeq<'py> {
    type Error = DeError;
    fn next_element_seed<S: de::DeserializeSeed<'de>>(&mut self, seed: S) -> Result<Option<S::Value>, DeError> {
        match self.items.get(self.next) {
            Some(item) => {
                self.next += 1;
                seed.deserialize(PyDe(item.clone())).map(Some)
            }
            None => Ok(None),
        }
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len() - self.next)
    }
}

/// The entries of a Python dict.
struct PyMap<'py> {
    entries: Vec<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    next: usize,
}

impl<'de, 'py> MapAccess<'de> for PyMap<'py> {
    type Error = DeError;
    fn next_key_seed<K: de::DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, DeError> {
        match self.entries.get(self.next) {
            Some((k, _)) => seed.deserialize(PyDe(k.clone())).map(Some),
            None => Ok(None),
        }
    }
    fn next_value_seed<V: de::DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let (_, v) = self.entries.get(self.next).ok_or_else(|| DeError("a value without a key".into()))?;
        self.next += 1;
        seed.deserialize(PyDe(v.clone()))
    }
}

impl<'py> PyDe<'py> {
    fn list(&self) -> Option<PySeq<'py>> {
        let list = self.0.cast::<PyList>().ok()?;
        Some(PySeq { items: list.iter().collect(), next: 0 })
    }

    fn map(&self) -> Option<PyMap<'py>> {
        let dict = self.0.cast::<PyDict>().ok()?;
        Some(PyMap { entries: dict.iter().collect(), next: 0 })
    }

    fn text(&self) -> Option<String> {
        self.0.cast::<PyString>().ok().and_then(|s| s.to_str().ok().map(str::to_owned))
    }
}

/// An integer type the config does not use for a count: an unmarked error
/// (the leaf type that asked says what it expected).
macro_rules! integer {
    ($($method:ident => $visit:ident: $t:ty),*) => {$(
        fn $method<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
            match self.0.extract::<$t>() {
                Ok(x) => v.$visit(x),
                Err(_) => Err(DeError("expected an integer".into())),
            }
        }
    )*};
}

impl<'de, 'py> Deserializer<'de> for PyDe<'py> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        let obj = &self.0;
        if obj.is_none() {
            v.visit_unit()
        } else if let Ok(b) = obj.cast::<PyBool>() {
            v.visit_bool(b.is_true())
        } else if obj.is_instance_of::<PyInt>() {
            match obj.extract::<i64>() {
                Ok(x) => v.visit_i64(x),
                Err(_) => obj
                    .extract::<u64>()
                    .map_err(|_| DeError("integer out of range".into()))
                    .and_then(|x| v.visit_u64(x)),
            }
        } else if let Ok(x) = obj.cast::<PyFloat>() {
            v.visit_f64(x.value())
        } else if let Some(s) = self.text() {
            v.visit_str(&s)
        } else if let Some(seq) = self.list() {
            v.visit_seq(seq)
        } else if let Some(map) = self.map() {
            v.visit_map(map)
        } else {
            Err(DeError("unsupported value".into()))
        }
    }

    fn deserialize_bool<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.0.cast::<PyBool>() {
            Ok(b) => v.visit_bool(b.is_true()),
            Err(_) => Err(marked("expected true or false")),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.0.extract::<f64>() {
            Ok(x) => v.visit_f64(x),
            Err(_) => Err(marked("expected a number")),
        }
    }

    fn deserialize_f32<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        self.deserialize_f64(v)
    }

    fn deserialize_u64<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.0.extract::<u64>() {
            Ok(x) => v.visit_u64(x),
            Err(_) => Err(marked("expected a non-negative integer")),
        }
    }

    integer!(
        deserialize_i8 => visit_i8: i8, deserialize_i16 => visit_i16: i16, deserialize_i32 => visit_i32: i32,
        deserialize_i64 => visit_i64: i64, deserialize_u8 => visit_u8: u8, deserialize_u16 => visit_u16: u16,
        deserialize_u32 => visit_u32: u32
    );

    fn deserialize_str<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.text() {
            Some(s) => v.visit_str(&s),
            None => Err(marked("expected a string")),
        }
    }

    fn deserialize_string<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        self.deserialize_str(v)
    }

    fn deserialize_identifier<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        self.deserialize_str(v)
    }

    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        if self.0.is_none() {
            v.visit_none()
        } else {
            v.visit_some(self)
        }
    }

    fn deserialize_seq<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.list() {
            Some(seq) => v.visit_seq(seq),
            None => Err(marked("expected a list")),
        }
    }

    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, v: V) -> Result<V::Value, DeError> {
        match self.list() {
            Some(seq) if seq.items.len() == len => v.visit_seq(seq),
            Some(seq) => Err(marked(format!("expected {len} numbers, got {}", seq.items.len()))),
            None => Err(marked(format!("expected a list of {len} numbers"))),
        }
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(self, _: &'static str, len: usize, v: V) -> Result<V::Value, DeError> {
        self.deserialize_tuple(len, v)
    }

    fn deserialize_map<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        match self.map() {
            Some(map) => v.visit_map(map),
            None => Err(DeError("expected a table".into())),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _: &'static str,
        _: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, DeError> {
        self.deserialize_map(v)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        variants: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, DeError> {
        let name = self.text().ok_or_else(|| marked("expected a string"))?;
        if !variants.contains(&name.as_str()) {
            let allowed: Vec<String> = variants.iter().map(|n| format!("{n:?}")).collect();
            return Err(DeError(format!("{VALUE_MARK} = {name:?}: allowed values: {}", allowed.join(", "))));
        }
        v.visit_enum(name.into_deserializer())
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _: &'static str, v: V) -> Result<V::Value, DeError> {
        v.visit_newtype_struct(self)
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, DeError> {
        v.visit_unit()
    }

    serde::forward_to_deserialize_any! { i128 u128 char bytes byte_buf unit unit_struct }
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
    // Python's own numbers and strings are plain already (a numpy scalar is of a subclass).
    if obj.is_exact_instance_of::<PyFloat>()
        || obj.is_exact_instance_of::<PyInt>()
        || obj.is_exact_instance_of::<PyString>()
        || obj.is_exact_instance_of::<PyBool>()
        || obj.is_none()
    {
        return Ok(obj.clone());
    }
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

/// `value` as plain Python values (arrays as lists): what [`from_py`] reads.
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let obj = pythonize::pythonize(py, value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    plain(&obj)
}

/// Deserialises `obj` (the value at `prefix`) into `T`; errors name the field.
pub fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, prefix: &str) -> PyResult<T> {
    let obj = plain(obj)?;
    serde_path_to_error::deserialize(PyDe(obj)).map_err(|e| {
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
    if let Some(m) = msg.strip_prefix(MARK) {
        return config_error(&field, format!("{path}: {m}"));
    }
    if let Some(m) = msg.strip_prefix(VALUE_MARK) {
        return config_error(&field, format!("{path}{m}"));
    }
    // A core error (a block refusing its keys): its message starts with its field.
    let section = path.split('.').next().unwrap_or(path);
    if !section.is_empty() && msg.starts_with(&format!("{section}.")) {
        let end = msg.find([' ', ':', '[', '=']).unwrap_or(msg.len());
        return config_error(&msg[..end], msg.to_owned());
    }
    // Only a section (a struct) is left to the deserialiser itself.
    config_error(&field, format!("{path}: expected a table"))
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

/// The defaults of [`LawCfg`], as written by `defaults()`.
#[derive(Debug, Clone, Serialize)]
pub struct LawDefaults {
    /// The paper's law.
    pub law: &'static str,
    /// Double precision.
    pub precision: &'static str,
}

/// The default law and precision.
pub const LAW_DEFAULTS: LawDefaults = LawDefaults { law: "blf-dsc", precision: "f64" };

impl LawCfg {
    /// `controller.law` (default: the paper's, `"blf-dsc"`).
    pub fn law(&self) -> &str {
        self.law.as_ref().map_or(LAW_DEFAULTS.law, |t| t.0.as_str())
    }

    /// `controller.precision` (default `"f64"`), checked.
    pub fn precision(&self) -> PyResult<&str> {
        let p = self.precision.as_ref().map_or(LAW_DEFAULTS.precision, |t| t.0.as_str());
        if p != "f64" && p != "f32" {
            return Err(config_error(
                "controller.precision",
                format!("controller.precision = {p:?}: allowed values: \"f64\", \"f32\""),
            ));
        }
        Ok(p)
    }
}

/// The report bounds of `[controller]` every baseline reads (the torque
/// limits are the core's `Saturation` keys).
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct BaselineCfg {
    /// Report bounds on `e1`.
    pub b1: V3,
    /// Report bounds on `e2`.
    pub b2: V3,
}

/// The bounds of `[controller]` every law reports against (the true-bound
/// test of the streamed metrics reads them too).
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct BoundsCfg {
    /// Bounds on `e1` and on the true pose error, m, m, rad.
    pub b1: V3,
    /// Bounds on `e2` and on the true velocity error, m/s, m/s, rad/s.
    pub b2: V3,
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
