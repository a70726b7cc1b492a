"""The paper's controller closed on four-wheeled MuJoCo robots (skipped without MuJoCo).

Each robot runs the paper's reference for 10 s in MuJoCo (``simulate_mujoco``)
and on the ideal model of the same config (``omnictrl._core.simulate``); the
runs are made once per module and shared. The deviation bounds sit a little
above the figures measured with MuJoCo 3 (stated next to each bound); MuJoCo
is deterministic for one build, the margin covers others.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

import omnictrl
from omnictrl import _core
from omnictrl.errors import ConfigError
from omnictrl.mujoco import ModelOptions, MujocoRobot, build_model
from omnictrl.mujoco.layout import config_wheels, wheel_layout
from omnictrl.mujoco.run import _Stepper, check_runnable, simulate_mujoco

DURATION = 10.0  # s
#: Largest |q_mujoco - q_ideal| over the run, (m, m, rad) alike, per case.
#: omni4: measured 1.51e-4 (y; x 9.5e-5, theta 1.29e-4).
#: mecanum4: measured 1.47e-3 (y; x 7.2e-4, theta 6.5e-4): the rollers' axles tilt out of
#: the floor's plane away from the bottom, which takes about 2 % off the lateral row of B
#: (see test_mujoco_robots.B_TOLERANCE).
#: omni4, optimal allocation, |tau| <= 2 N m: measured 1.47e-4 (y).
#: omni4, wheel 2 dead from 2 s, the controller not told: measured 4.04e-4 (y).
Q_BOUND = {"omni4": 2.5e-4, "mecanum4": 2.0e-3, "omni4-optimal": 2.5e-4, "omni4-dead": 6.0e-4}
#: Per-wheel controller keys of the paper's scenario.
WHEEL_KEYS = ("tau_min", "tau_max", "dtau_max", "cascade_kp", "cascade_ki")
DEAD = {"wheel": 2, "effectiveness": 0.0, "start": 2.0, "known": False}


def _config(
    preset: str,
    *,
    allocation: str | None = None,
    torque_limit: float | None = None,
    fault: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The paper's scenario on ``preset`` for :data:`DURATION`, one per-wheel value per wheel."""
    config = copy.deepcopy(omnictrl.load_scenario("paper").to_config())
    config["robot"] = {"preset": preset}
    n = len(wheel_layout(preset, config["plant"]["L"], config["plant"]["r"]))
    ctl = config["controller"]
    for key in WHEEL_KEYS:
        ctl[key] = [ctl[key][0]] * n
    if torque_limit is not None:
        ctl["tau_min"] = [-torque_limit] * n
        ctl["tau_max"] = [torque_limit] * n
    if allocation is not None:
        ctl["allocation"] = allocation
    if fault is not None:
        config["faults"] = {"wheel": dict(fault)}
    config["sim"]["duration"] = DURATION
    return config


class Pair:
    """A config run on MuJoCo and on the ideal model."""

    def __init__(self, config: dict[str, Any]) -> None:
        self.config = config
        self.data, self.columns, self.info = simulate_mujoco(config)
        self.ideal, self.ideal_columns, self.ideal_info = _core.simulate(config)
        self.col = {name: i for i, name in enumerate(self.columns)}

    def block(self, data: np.ndarray, names: list[str]) -> np.ndarray:
        return data[:, [self.col[n] for n in names]]

    def q(self, data: np.ndarray) -> np.ndarray:
        return self.block(data, ["x", "y", "theta"])

    def dq_max(self) -> np.ndarray:
        """Largest |q_mujoco - q_ideal| per axis, (m, m, rad)."""
        return np.max(np.abs(self.q(self.data) - self.q(self.ideal)), axis=0)


CASES: dict[str, dict[str, Any]] = {
    "omni4": {"preset": "omni4"},
    "mecanum4": {"preset": "mecanum4"},
    "omni4-optimal": {"preset": "omni4", "allocation": "optimal", "torque_limit": 2.0},
    "omni4-dead": {"preset": "omni4", "fault": DEAD},
}


@pytest.fixture(scope="module")
def runs() -> dict[str, Pair]:
    return {name: Pair(_config(**case)) for name, case in CASES.items()}


def test_the_loop_builds_the_cores_wheels() -> None:
    for preset in ("kiwi", "omni4", "mecanum4"):
        config = _config(preset)
        wheels = config_wheels(config)
        expected = wheel_layout(preset, config["plant"]["L"], config["plant"]["r"])
        assert len(wheels) == len(expected)
        for got, want in zip(wheels, expected, strict=True):
            np.testing.assert_allclose(got.position, want.position, rtol=0, atol=1e-15)
            np.testing.assert_allclose(got.direction, want.direction, rtol=0, atol=1e-15)
            assert got.radius == want.radius
            assert got.roller_angle == pytest.approx(want.roller_angle, abs=1e-15)
        robot = MujocoRobot(config["plant"], wheels=wheels)
        assert robot.geometry.name == preset
        # the same MJCF as the preset's own table (the kiwi's stays the validated text)
        assert robot.xml == build_model(config["plant"], wheels=preset)


@pytest.mark.parametrize("name", list(CASES))
def test_columns_are_the_cores_for_every_wheel(runs: dict[str, Pair], name: str) -> None:
    run = runs[name]
    assert run.columns == list(_core.columns(4)) == list(run.ideal_columns)
    assert run.info["wheels"] == 4
    assert run.data.shape == run.ideal.shape == (round(DURATION / 0.001) + 1, 88)
    assert np.all(np.isfinite(run.data))
    # every wheel's torque is logged by name and is the controller's (close to the ideal run's)
    for i in range(1, 5):
        tau = run.data[:, run.col[f"tau_{i}"]]
        assert np.max(np.abs(tau)) > 0.1
        np.testing.assert_allclose(
            tau, run.ideal[:, run.col[f"tau_{i}"]], rtol=0, atol=0.2 * np.max(np.abs(tau))
        )
    for key in ("e1_x", "unmet_theta", "margin2_theta", "vr_y", "d_x", "x_ref"):
        np.testing.assert_allclose(
            run.data[:, run.col[key]], run.ideal[:, run.col[key]], rtol=0, atol=0.05
        )


@pytest.mark.parametrize("name", list(CASES))
def test_bounds_hold_and_the_robot_follows_the_ideal_model(
    runs: dict[str, Pair], name: str
) -> None:
    run = runs[name]
    assert np.isnan(run.info["first_violation_t"]), run.info
    assert np.isnan(run.info["first_invalid_t"])
    assert np.all(run.data[:, run.col["constraint_ok"]] == 1.0)
    assert np.isnan(run.ideal_info["first_violation_t"])
    b1 = np.asarray(run.config["controller"]["b1"])
    e1 = run.block(run.data, ["e1_x", "e1_y", "e1_theta"])
    assert np.all(np.max(np.abs(e1), axis=0) < b1)
    dq = run.dq_max()
    assert np.max(dq) < Q_BOUND[name], dq


def test_optimal_allocation_is_exercised(runs: dict[str, Pair]) -> None:
    run = runs["omni4-optimal"]
    sat = run.block(run.data, [f"sat_{i}" for i in range(1, 5)])
    assert np.any(sat > 0.5)  # the 2 N m limit binds in the initial transient
    tau = run.block(run.data, [f"tau_{i}" for i in range(1, 5)])
    assert np.max(np.abs(tau)) <= 2.0 + 1e-12
    # the optimal allocation keeps the yaw demand whole where clipping drops some
    assert np.max(np.abs(run.data[:, run.col["unmet_theta"]])) < 1e-6
    clip = _core.simulate(_config("omni4", allocation="clip", torque_limit=2.0))[0]
    assert np.max(np.abs(clip[:, run.col["unmet_theta"]])) > 0.1


def test_a_dead_wheel_reaches_the_mujoco_robot(runs: dict[str, Pair]) -> None:
    run = runs["omni4-dead"]
    intact = runs["omni4"]
    # the MuJoCo run follows the faulted ideal model, not the intact one
    q_mj = run.q(run.data)
    faulted = np.max(np.abs(q_mj - run.q(run.ideal)))
    unfaulted = np.max(np.abs(q_mj - intact.q(intact.ideal)))
    assert faulted < 0.5 * unfaulted, (faulted, unfaulted)
    # the motor of wheel 2 delivers nothing over the periods from 2 s on
    robot = MujocoRobot(run.config["plant"], wheels=config_wheels(run.config))
    stepper = _Stepper(robot, run.config, 10, 0.001, fault=(1, 0.0, 2.0))
    assert stepper.delivered(1.999, [1.0, 2.0, 3.0, 4.0]) == [1.0, 2.0, 3.0, 4.0]
    assert stepper.delivered(2.0, [1.0, 2.0, 3.0, 4.0]) == [1.0, 0.0, 3.0, 4.0]


def test_check_runnable_refuses_what_does_not_fit_the_robot() -> None:
    config = _config("omni4")
    check_runnable(config, ModelOptions())
    three = copy.deepcopy(config)
    three["controller"]["tau_max"] = three["controller"]["tau_max"][:3]
    with pytest.raises(ConfigError) as exc:
        check_runnable(three, ModelOptions())
    assert exc.value.field == "controller.tau_max"
    for key, value, field in (
        ("wheel", 5, "faults.wheel.wheel"),
        ("effectiveness", 1.5, "faults.wheel.effectiveness"),
    ):
        bad = copy.deepcopy(config)
        bad["faults"] = {"wheel": {**DEAD, key: value}}
        with pytest.raises(ConfigError) as exc:
            check_runnable(bad, ModelOptions())
        assert exc.value.field == field
