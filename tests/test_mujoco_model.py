"""The parts of omnictrl.mujoco that need no MuJoCo: geometry, MJCF text, fit, stepped loop."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from omnictrl.mujoco import (
    DRIVE_DIRECTIONS,
    IdealStepper,
    ModelOptions,
    build_model,
    closed_loop,
    fit_coefficients,
    model_geometry,
    plant_coefficients,
    roller_design,
    rolling_radius,
)
from omnictrl.mujoco.identify import excitation
from omnictrl.run.simulate import simulate
from omnictrl.scenario import PlantParams, builtin_scenarios, load_scenario

PAPER = {"m": 9.0, "L": 0.4, "r": 0.05, "Iv": 11.0, "Iw": 0.05, "c": 0.02, "n": 1.0}


def test_coefficients_are_the_corrected_models() -> None:
    k = plant_coefficients(PAPER)
    d1 = 3 * 0.05 + 2 * 9 * 0.05**2
    d2 = 3 * 0.05 * 0.4**2 + 11 * 0.05**2
    assert k["a1"] == pytest.approx(-3 * 0.02 / d1)
    assert k["a3"] == pytest.approx(-3 * 0.02 * 0.16 / d2)
    b1, b2 = 0.05 / d1, 0.05 * 0.4 / d2
    s3 = math.sqrt(3.0)
    expected = [[-b1, -b1, 2 * b1], [s3 * b1, -s3 * b1, 0], [b2, b2, b2]]
    np.testing.assert_allclose(k["B"], expected)


def test_B_follows_from_the_wheel_geometry() -> None:
    """B = (wheel map)^T scaled by the reduced inertias, from r w_i = d_i . v + L omega."""
    k = plant_coefficients(PAPER)
    jac = np.array([[dx, dy, PAPER["L"]] for dx, dy in DRIVE_DIRECTIONS])  # r w = J V
    # generalised force of wheel torques tau: J^T tau / r; V' = M^-1 J^T tau / r
    mass = np.diag([k["D1"] / (2 * PAPER["r"] ** 2)] * 2 + [k["D2"] / PAPER["r"] ** 2])
    big_b = np.linalg.solve(mass, jac.T) / PAPER["r"]
    np.testing.assert_allclose(big_b, k["B"], rtol=1e-12)


@pytest.mark.parametrize(("shape", "n"), [("ellipsoid", 8), ("ellipsoid", 4), ("capsule", 12)])
def test_rolling_radius_varies_less_than_two_percent(shape: str, n: int) -> None:
    design = roller_design(0.05, ModelOptions(roller_shape=shape, n_rollers=n))
    _, radius = rolling_radius(design)
    ripple = (radius.max() - radius.min()) / 0.05
    assert ripple < 0.02
    assert abs(radius.mean() - 0.05) < 0.01 * 0.05


def test_sphere_rollers_ripple_more_than_ellipsoids() -> None:
    sphere = model_geometry(PAPER, ModelOptions(roller_shape="sphere"))
    ellipsoid = model_geometry(PAPER)
    assert ellipsoid.radius_ripple < 0.001 < sphere.radius_ripple


def test_geometry_adds_up_to_the_plant() -> None:
    g = model_geometry(PAPER)
    n = g.rollers.n
    assert g.chassis_mass + 3 * g.assembly_mass == pytest.approx(PAPER["m"])
    yaw = g.chassis_inertia[2] + 3 * (g.assembly_yaw_inertia + g.assembly_mass * 0.4**2)
    assert yaw == pytest.approx(PAPER["Iv"])
    assert g.armature + g.assembly_axle_inertia == pytest.approx(PAPER["Iw"])
    ixx, iyy, izz = g.chassis_inertia
    assert ixx + iyy >= izz and ixx + izz >= iyy  # triangle inequality
    for i, (dx, dy) in enumerate(DRIVE_DIRECTIONS):
        np.testing.assert_allclose(g.wheel_positions[i], [0.4 * dy, -0.4 * dx])
        assert math.cos(g.wheel_yaws[i]) == pytest.approx(dx)
        assert math.sin(g.wheel_yaws[i]) == pytest.approx(dy)
    assert n >= 3


def test_mjcf_text_has_the_robot() -> None:
    xml = build_model(PlantParams(), tau_min=[-1, -2, -3], tau_max=[1, 2, 3], friction=0.8)
    root = ET.fromstring(xml)
    bodies = {b.get("name") for b in root.iter("body")}
    assert {"chassis", "wheel1", "wheel2", "wheel3"} <= bodies
    rollers = [j for j in root.iter("joint") if "_roller" in (j.get("name") or "")]
    assert len(rollers) == 3 * ModelOptions().n_rollers
    wheel_joints = {j.get("name"): j for j in root.iter("joint") if j.get("name", "")[-1:] in "123"}
    for i in (1, 2, 3):
        assert float(wheel_joints[f"wheel{i}"].get("damping")) == pytest.approx(0.02)
    motors = list(root.iter("motor"))
    assert [m.get("ctrlrange") for m in motors] == ["-1.0 1.0", "-2.0 2.0", "-3.0 3.0"]
    assert all(float(m.get("gear")) == 1.0 for m in motors)
    floor = next(g for g in root.iter("geom") if g.get("name") == "floor")
    assert floor.get("friction").split()[0] == "0.8"
    sensors = {s.get("name") for s in next(root.iter("sensor"))}
    assert {"pos", "quat", "linvel", "gyro", "wheel1_vel"} <= sensors


def test_invalid_options_are_refused() -> None:
    with pytest.raises(ValueError, match="n_rollers"):
        ModelOptions(n_rollers=2)
    with pytest.raises(ValueError, match="roller_shape"):
        ModelOptions(roller_shape="cube")
    with pytest.raises(ValueError, match="outweigh"):
        model_geometry({**PAPER, "m": 0.1})


def test_fit_recovers_the_ideal_model() -> None:
    """Least squares on data of the ideal plant itself gives its coefficients back."""
    k = plant_coefficients(PAPER)
    a1, a2, a3, big_b = k["a1"], k["a2"], k["a3"], k["B"]
    dt = 1e-3
    t = np.arange(0.0, 20.0, dt)
    tau = excitation(t, amplitude=0.4, seed=3)
    v = np.zeros((t.size, 3))
    dv = np.zeros_like(v)
    for j in range(t.size - 1):
        x = v[j]
        dv[j] = [a1 * x[0] + a2 * x[2] * x[1], a1 * x[1] - a2 * x[2] * x[0], a3 * x[2]]
        dv[j] += big_b @ tau[j]
        v[j + 1] = x + dt * dv[j]
    fit = fit_coefficients(v[:-1], dv[:-1], tau[:-1])
    for name in ("a1", "a2", "a3", "b1", "b2"):
        assert fit[name] == pytest.approx(k[name], rel=1e-8)
    np.testing.assert_allclose(fit["B"], big_b, atol=1e-9)


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_stepped_loop_matches_the_native_simulator(name: str) -> None:
    """The Python loop the MuJoCo run uses reproduces omnictrl.simulate on the ideal plant."""
    scenario = load_scenario(name, overrides=["sim.duration=2"])
    config = scenario.to_config()
    if config["initial"].get("W"):
        pytest.skip("the stepped loop starts the RBF weights at W(0) = 0")
    log = closed_loop(config, IdealStepper(config))
    native = simulate(scenario)
    assert log.columns == list(native.columns)
    # the plant is the core's RK4 (plant_step); what remains is rounding: the
    # loop logs d and V_r in numpy, and the simulator carries d(t_k) from the
    # end of the previous period where plant_step evaluates it at t_k
    np.testing.assert_allclose(log.data, native.data, rtol=0, atol=1e-12)


@pytest.mark.parametrize("law", ["computed-torque", "sliding-mode", "cascade-pi"])
def test_stepped_loop_runs_the_baselines_like_the_native_simulator(law: str) -> None:
    scenario = load_scenario("paper-tight", overrides=[f'controller.law="{law}"', "sim.duration=2"])
    config = scenario.to_config()
    log = closed_loop(config, IdealStepper(config))
    native = simulate(scenario)
    np.testing.assert_allclose(log.data, native.data, rtol=0, atol=1e-12)
