//! The noise of a config: `disturbance.noise = {"std", "bandwidth", "seed"}`
//! and `measurement_noise = {"q_std", "V_std", "seed"}`, turned into the
//! core's generators (which stream the noise while the loop runs), and the
//! same signals as arrays for a loop that runs in Python.

use crate::config::{from_py, Num, V3};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use omnictrl_core::noise::{BandLimited, Signals, White};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;

/// `disturbance.noise`: band-limited noise added to d(t).
#[derive(Debug, Clone, Deserialize)]
struct DisturbanceNoiseCfg {
    std: V3,
    bandwidth: Num,
    seed: u64,
}

/// `measurement_noise`: white noise on what the controller reads.
#[derive(Debug, Clone, Deserialize)]
struct MeasurementNoiseCfg {
    q_std: V3,
    #[serde(rename = "V_std")]
    v_std: V3,
    seed: u64,
}

/// The table `key` of section `section` of `cfg`, when present and not `None`.
fn table<'py>(cfg: &Bound<'py, PyDict>, path: &[&str]) -> PyResult<Option<Bound<'py, PyAny>>> {
    let mut obj: Bound<'py, PyAny> = cfg.clone().into_any();
    for key in path {
        match obj.get_item(key).ok().filter(|x| !x.is_none()) {
            Some(next) => obj = next,
            None => return Ok(None),
        }
    }
    Ok(Some(obj))
}

/// The noise of `cfg` at the controller period `dt` (s); errors name the key.
pub fn signals(cfg: &Bound<'_, PyDict>, dt: f64) -> PyResult<Signals> {
    let disturbance = match table(cfg, &["disturbance", "noise"])? {
        Some(t) => {
            let n: DisturbanceNoiseCfg = from_py(&t, "disturbance.noise")?;
            Some(BandLimited::new(n.seed, n.std.0, n.bandwidth.0, dt).map_err(crate::config::core_error)?)
        }
        None => None,
    };
    let measurement = match table(cfg, &["measurement_noise"])? {
        Some(t) => {
            let n: MeasurementNoiseCfg = from_py(&t, "measurement_noise")?;
            Some(White::new(n.seed, n.q_std.0, n.v_std.0).map_err(crate::config::core_error)?)
        }
        None => None,
    };
    Ok(Signals { measurement, disturbance })
}

/// The noise signals of a config dict as arrays of shape `(n_steps + 1, 3)`,
/// row k at `t_k = k dt`, exactly what the core's loop adds:
/// `"disturbance_noise"` (m/s², m/s², rad/s²; between rows the loop
/// interpolates linearly), `"measurement_noise_q"` (m, m, rad) and
/// `"measurement_noise_V"` (m/s, m/s, rad/s). Only the signals the config
/// has are present.
#[pyfunction]
pub fn noise_signals<'py>(py: Python<'py>, config: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    let s = crate::setup(config)?;
    let rows = s.spec.n_steps + 1;
    let out = PyDict::new(py);
    let array = |values: Vec<[f64; 3]>| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = values.iter().flatten().copied().collect();
        flat.into_pyarray(py).reshape([values.len(), 3])
    };
    if let Some(band) = &s.noise.disturbance {
        let values = py.detach(|| {
            let mut state = band.start();
            (0..rows).map(|_| band.next(&mut state)).collect::<Vec<_>>()
        });
        out.set_item("disturbance_noise", array(values)?)?;
    }
    if let Some(white) = &s.noise.measurement {
        let (q, v): (Vec<_>, Vec<_>) = py.detach(|| (0..rows).map(|k| white.at::<f64>(k)).unzip());
        out.set_item("measurement_noise_q", array(q)?)?;
        out.set_item("measurement_noise_V", array(v)?)?;
    }
    Ok(out)
}

/// The stationary standard deviation of the disturbance noise filter's
/// output for unit white input, at the cut-off `bandwidth` (Hz) and the
/// period `dt` (s): what the noise is scaled by. Raises `ConfigError` for a
/// cut-off the core does not design (`disturbance.noise_bandwidth`).
#[pyfunction]
pub fn noise_filter_gain(bandwidth: f64, dt: f64) -> PyResult<f64> {
    let filter = omnictrl_core::noise::Butterworth::new(bandwidth, dt).map_err(crate::config::core_error)?;
    Ok(filter.gain())
}
