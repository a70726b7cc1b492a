//! `[robot]`, the allocation keys of `[controller]` and `[faults.wheel]`:
//! the robot's wheels, how a body-frame demand becomes wheel torques, and a
//! wheel that fails; and `robot_model`, the model the core derives from them.

use crate::config::{config_error, core_error, section, Num, Text};
use numpy::PyArray2;
use omnictrl_core::allocation::{AllocationMode, DEFAULT_MAX_ITERATIONS, DEFAULT_REGULARISATION};
use omnictrl_core::wheels::MAX_WHEELS;
use omnictrl_core::{Geometry, Layout, ParamGroup, Plant, Preset, Wheel, WheelFault};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde::Deserialize;

/// One wheel of `robot.wheels` (SI units but the roller angle, in degrees).
#[derive(Debug, Clone, Deserialize)]
struct WheelCfg {
    position: [Num; 2],
    direction: [Num; 2],
    radius: Num,
    roller_angle_deg: Option<Num>,
}

/// `[robot]`: a preset, or the wheels one by one.
#[derive(Debug, Clone, Deserialize)]
struct RobotCfg {
    preset: Option<Text>,
    wheels: Option<Vec<WheelCfg>>,
}

/// The presets by name.
const PRESETS: [Preset; 3] = [Preset::Kiwi, Preset::Omni4, Preset::Mecanum4];

/// The robot's layout (`[robot]`; the paper's robot when there is none).
pub fn layout(cfg: &Bound<'_, PyDict>) -> PyResult<Layout<f64>> {
    if !cfg.contains("robot")? {
        return Ok(Layout::default());
    }
    let r: RobotCfg = section(cfg, "robot")?;
    match (r.preset, r.wheels) {
        (Some(_), Some(_)) => Err(config_error("robot", "robot: give either preset or wheels, not both".into())),
        (None, None) => Ok(Layout::default()),
        (Some(Text(name)), None) => {
            PRESETS.iter().find(|p| p.name() == name).map(|p| Layout::Preset(*p)).ok_or_else(|| {
                config_error(
                    "robot.preset",
                    format!("robot.preset = {name:?}: allowed values: \"kiwi\", \"omni4\", \"mecanum4\""),
                )
            })
        }
        (None, Some(ws)) => {
            if ws.len() > MAX_WHEELS {
                return Err(config_error(
                    "robot.wheels",
                    format!("robot.wheels: {} wheels given: allowed range: from 3 to 8 wheels", ws.len()),
                ));
            }
            let wheels: Vec<Wheel<f64>> = ws
                .iter()
                .map(|w| Wheel {
                    position: [w.position[0].0, w.position[1].0],
                    direction: [w.direction[0].0, w.direction[1].0],
                    radius: w.radius.0,
                    roller_angle: w.roller_angle_deg.map_or(0.0, |g| g.0.to_radians()),
                })
                .collect();
            Geometry::new(&wheels).map(Layout::Custom).map_err(core_error)
        }
    }
}

/// The allocation keys of `[controller]`.
#[derive(Debug, Clone, Deserialize)]
struct AllocationCfg {
    allocation: Option<Text>,
    allocation_regularisation: Option<Num>,
    allocation_max_iterations: Option<u32>,
}

/// `controller.allocation` (default `"clip"`, the paper's) and its options.
pub fn allocation(cfg: &Bound<'_, PyDict>) -> PyResult<AllocationMode<f64>> {
    let a: AllocationCfg = section(cfg, "controller")?;
    let name = a.allocation.map_or_else(|| "clip".to_owned(), |t| t.0);
    match name.as_str() {
        "clip" => Ok(AllocationMode::Clip),
        "optimal" => Ok(AllocationMode::Optimal {
            regularisation: a.allocation_regularisation.map_or(DEFAULT_REGULARISATION, |x| x.0),
            max_iterations: a.allocation_max_iterations.unwrap_or(DEFAULT_MAX_ITERATIONS),
        }),
        other => Err(config_error(
            "controller.allocation",
            format!("controller.allocation = {other:?}: allowed values: \"clip\", \"optimal\""),
        )),
    }
}

/// The allocation keys of `[controller]` with their defaults (the paper's clip;
/// the optimal allocation's options), as `defaults()` writes them.
pub fn allocation_defaults(py: Python<'_>) -> PyResult<[(&'static str, Bound<'_, PyAny>); 3]> {
    Ok([
        ("allocation", "clip".into_pyobject(py)?.into_any()),
        ("allocation_regularisation", DEFAULT_REGULARISATION.into_pyobject(py)?.into_any()),
        ("allocation_max_iterations", DEFAULT_MAX_ITERATIONS.into_pyobject(py)?.into_any()),
    ])
}

/// `[faults.wheel]`.
#[derive(Debug, Clone, Deserialize)]
struct WheelFaultCfg {
    wheel: u32,
    effectiveness: Num,
    start: Num,
    known: Option<bool>,
}

/// The failing wheel of `[faults.wheel]`, if any, and whether the controller
/// is told of it (`known`).
pub fn wheel_fault(cfg: &Bound<'_, PyDict>) -> PyResult<Option<(WheelFault<f64>, bool)>> {
    let Some(faults) = cfg.get_item("faults")?.filter(|f| !f.is_none()) else { return Ok(None) };
    let Some(w) = faults.get_item("wheel").ok().filter(|w| !w.is_none()) else { return Ok(None) };
    let f: WheelFaultCfg = crate::config::from_py(&w, "faults.wheel")?;
    if f.wheel == 0 {
        return Err(config_error(
            "faults.wheel.wheel",
            "faults.wheel.wheel = 0: allowed range: a wheel of the robot, from 1 to its number of wheels".into(),
        ));
    }
    let fault = WheelFault { wheel: f.wheel as usize - 1, effectiveness: f.effectiveness.0, start: f.start.0 };
    Ok(Some((fault, f.known.unwrap_or(false))))
}

/// The model the core derives for a config's robot (its `[robot]` and the
/// `[plant]` section, or `section`): the wheels (`position` (2,) m,
/// `direction` (2,), `radius` m, `roller_angle` rad), `n_wheels`, `preset`
/// (or `None`), the input matrix `B` (3, N), its right inverse `B_inv`
/// (N, 3), the damping `A` and the Coriolis coupling `K` (3, 3), the
/// wheel-speed Jacobian `J` (N, 3) and the mass matrix `M` (3, 3).
#[pyfunction]
#[pyo3(signature = (config, section="plant"))]
pub fn robot_model<'py>(py: Python<'py>, config: &Bound<'py, PyDict>, section: &str) -> PyResult<Bound<'py, PyDict>> {
    let group = if section == "model" { ParamGroup::Model } else { ParamGroup::Plant };
    let params = crate::config::plant_params(config, section)?;
    let p = Plant::with_layout(params, &layout(config)?, group).map_err(core_error)?;
    let g = p.geometry();
    let n = g.n();
    let d = PyDict::new(py);
    let wheels = PyList::empty(py);
    for w in g.wheels() {
        let wd = PyDict::new(py);
        wd.set_item("position", w.position.to_vec())?;
        wd.set_item("direction", w.direction.to_vec())?;
        wd.set_item("radius", w.radius)?;
        wd.set_item("roller_angle", w.roller_angle)?;
        wheels.append(wd)?;
    }
    d.set_item("wheels", wheels)?;
    d.set_item("n_wheels", n)?;
    d.set_item("preset", g.preset_kind().map(|p| p.name()))?;
    let rows = |m: Vec<Vec<f64>>| PyArray2::from_vec2(py, &m);
    d.set_item("B", rows(p.B.iter().map(|r| r[..n].to_vec()).collect())?)?;
    d.set_item("B_inv", rows(p.B_inv[..n].iter().map(|r| r.to_vec()).collect())?)?;
    d.set_item("A", rows(p.A.iter().map(|r| r.to_vec()).collect())?)?;
    d.set_item("K", rows(p.K.iter().map(|r| r.to_vec()).collect())?)?;
    d.set_item("J", rows(g.jacobian()[..n].iter().map(|r| r.to_vec()).collect())?)?;
    let mass = g.model(p.params()).map_err(core_error)?.mass;
    d.set_item("M", rows(mass.iter().map(|r| r.to_vec()).collect())?)?;
    Ok(d)
}
