//! `faults`: the faults of a run (besides the failing wheel, see
//! [`crate::robot::wheel_fault`]) into the core's [`FaultSpec`], validated
//! by [`Faults::new`] against the plant and the controller period.
//!
//! Each fault is a table of the `faults` section with its size, `start` and
//! `duration` (s); absent, the fault does not act. The `slip` table is the
//! MuJoCo plant's (the rigid-body plant has no floor): it is not read here,
//! and the Python layer refuses it for a run on the rigid-body plant.

use crate::config::{config_error, core_error, from_py, Num, Text, V3};
use omnictrl_core::faults::{
    Bias, Delay, Encoders, FaultSpec, Faults, Jitter, Outliers, Payload, Pulse, Random, ReferenceJump, Stuck,
    StuckSensor, TorqueLimit, Window,
};
use omnictrl_core::{Plant, Saturation};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;

/// A fault's window from its `start` and `duration`.
fn window(start: Num, duration: Num) -> Window<f64> {
    Window { start: start.0, duration: duration.0 }
}

#[derive(Debug, Clone, Deserialize)]
struct DelayCfg {
    periods: u64,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct RateCfg {
    rate: Num,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct JitterCfg {
    max: Num,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct EncodersCfg {
    counts_per_rev: Num,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct OutliersCfg {
    size: Num,
    rate: Num,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct StuckCfg {
    sensor: Text,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
#[allow(non_snake_case)]
struct BiasCfg {
    q: V3,
    V: V3,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct TorqueLimitCfg {
    min: Vec<Num>,
    max: Vec<Num>,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct PayloadCfg {
    mass: Num,
    inertia: Num,
    start: Num,
    duration: Num,
}

#[derive(Debug, Clone, Deserialize)]
struct VectorCfg {
    value: V3,
    start: Num,
    duration: Num,
}

/// The table `key` of the faults section, deserialised, if given.
fn table<T: serde::de::DeserializeOwned>(faults: &Bound<'_, PyAny>, key: &str) -> PyResult<Option<T>> {
    match faults.get_item(key).ok().filter(|t| !t.is_none()) {
        Some(t) => from_py(&t, &format!("faults.{key}")).map(Some),
        None => Ok(None),
    }
}

/// The config's faults for `plant` at the period `dt` (no fault without a `faults` section).
pub fn faults(cfg: &Bound<'_, PyDict>, plant: &Plant<f64>, dt: f64) -> PyResult<Faults<f64>> {
    let Some(f) = cfg.get_item("faults")?.filter(|f| !f.is_none()) else { return Ok(Faults::none()) };
    let seed: Option<u64> = table(&f, "seed")?;
    let stuck = match table::<StuckCfg>(&f, "stuck")? {
        None => None,
        Some(s) => {
            let sensor = match s.sensor.0.as_str() {
                "pose" => StuckSensor::Pose,
                "velocity" => StuckSensor::Velocity,
                "both" => StuckSensor::Both,
                other => {
                    return Err(config_error(
                        "faults.stuck",
                        format!("faults.stuck = {other:?}: allowed values: \"pose\", \"velocity\", \"both\""),
                    ))
                }
            };
            Some(Stuck { sensor, window: window(s.start, s.duration) })
        }
    };
    let spec = FaultSpec {
        seed: seed.unwrap_or(0),
        delay: table::<DelayCfg>(&f, "delay")?.map(|d| Delay {
            periods: usize::try_from(d.periods).unwrap_or(usize::MAX),
            window: window(d.start, d.duration),
        }),
        missed: table::<RateCfg>(&f, "missed")?.map(|r| Random { rate: r.rate.0, window: window(r.start, r.duration) }),
        jitter: table::<JitterCfg>(&f, "jitter")?.map(|j| Jitter { max: j.max.0, window: window(j.start, j.duration) }),
        encoders: table::<EncodersCfg>(&f, "encoders")?
            .map(|e| Encoders { counts_per_rev: e.counts_per_rev.0, window: window(e.start, e.duration) }),
        dropout: table::<RateCfg>(&f, "dropout")?
            .map(|r| Random { rate: r.rate.0, window: window(r.start, r.duration) }),
        outliers: table::<OutliersCfg>(&f, "outliers")?.map(|o| Outliers {
            size: o.size.0,
            events: Random { rate: o.rate.0, window: window(o.start, o.duration) },
        }),
        stuck,
        bias: table::<BiasCfg>(&f, "bias")?.map(|b| Bias { q: b.q.0, v: b.V.0, window: window(b.start, b.duration) }),
        torque_limit: table::<TorqueLimitCfg>(&f, "torque_limit")?.map(|l| {
            let (min, max): (Vec<f64>, Vec<f64>) =
                (l.min.iter().map(|x| x.0).collect(), l.max.iter().map(|x| x.0).collect());
            TorqueLimit { limits: Saturation::from_slices(&min, &max), window: window(l.start, l.duration) }
        }),
        payload: table::<PayloadCfg>(&f, "payload")?.map(|p| Payload {
            mass: p.mass.0,
            inertia: p.inertia.0,
            window: window(p.start, p.duration),
        }),
        pulse: table::<VectorCfg>(&f, "pulse")?.map(|p| Pulse { d: p.value.0, window: window(p.start, p.duration) }),
        reference_jump: table::<VectorCfg>(&f, "reference_jump")?
            .map(|j| ReferenceJump { q: j.value.0, window: window(j.start, j.duration) }),
    };
    Faults::new(spec, plant, dt).map_err(core_error)
}
