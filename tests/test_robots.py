"""Robots other than the paper's: the ``[robot]`` and ``[faults]`` sections,
the model the core derives (against the independent oracle), the CLI's
refusals of bad geometry, and closed loops on four wheels."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import oracle
import pytest
from omnictrl import ConfigError, load_scenario, simulate
from omnictrl.cli import main

core = pytest.importorskip("omnictrl._core")

#: A five-wheeled robot with omni and mecanum wheels of two sizes, placed off
#: centre (its mass matrix is not diagonal).
CUSTOM = [
    'robot.preset="custom"',
    "robot.position_x=[0.3, -0.1, -0.25, 0.05, 0.2]",
    "robot.position_y=[0.05, 0.3, -0.1, -0.3, -0.2]",
    "robot.drive_angle_deg=[90, 170, 260, 10, 300]",
    "robot.radius=[0.05, 0.05, 0.04, 0.06, 0.05]",
    "robot.roller_angle_deg=[0, 45, 0, -45, 30]",
]


def oracle_model(config: dict[str, Any], wheels: list[dict[str, Any]]) -> dict[str, Any]:
    """The oracle's model for the core's wheel list and the config's plant."""
    p = config["plant"]
    items = [
        SimpleNamespace(
            position=w["position"],
            direction=w["direction"],
            radius=w["radius"],
            roller_angle=w["roller_angle"],
        )
        for w in wheels
    ]
    return oracle.robot_model(items, p["m"], p["Iv"], p["Iw"], p["c"], p["n"])


@pytest.mark.parametrize("name", ["omni4", "mecanum4"])
def test_presets_have_the_documented_wheels(name: str) -> None:
    s = load_scenario(name)
    config = s.to_config()
    assert s.robot.n_wheels == 4 and config["robot"] == {"preset": name}
    assert len(config["controller"]["tau_min"]) == 4
    model = core.robot_model(config)
    L, r = config["plant"]["L"], config["plant"]["r"]
    positions = np.array([w["position"] for w in model["wheels"]])
    np.testing.assert_allclose(np.hypot(*positions.T), L, rtol=1e-12)
    assert all(w["radius"] == r for w in model["wheels"])
    gammas = [math.degrees(w["roller_angle"]) for w in model["wheels"]]
    expected = [0.0] * 4 if name == "omni4" else [-45.0, 45.0, 45.0, -45.0]
    np.testing.assert_allclose(gammas, expected, atol=1e-12)
    want = oracle_model(config, model["wheels"])
    np.testing.assert_allclose(model["B"], want["B"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(model["B"] @ model["B_inv"], np.eye(3), atol=1e-12)


def test_the_kiwi_preset_is_the_papers_model() -> None:
    config = load_scenario("paper").to_config()
    assert "robot" not in config
    model = core.robot_model(config)
    paper = oracle.plant_coefficients(config["plant"])
    np.testing.assert_array_equal(model["B"], core.input_matrix(config["plant"])["B"])
    np.testing.assert_allclose(model["B"], paper.B, rtol=1e-14)
    want = oracle_model(config, model["wheels"])
    np.testing.assert_allclose(model["B"], want["B"], rtol=1e-12, atol=1e-15)


def test_a_custom_robot_is_the_oracles() -> None:
    s = load_scenario("paper", overrides=CUSTOM)
    config = s.to_config()
    model = core.robot_model(config)
    assert model["n_wheels"] == 5 and model["preset"] is None
    want = oracle_model(config, model["wheels"])
    np.testing.assert_allclose(model["J"], want["J"], rtol=1e-12)
    np.testing.assert_allclose(model["B"], want["B"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(model["A"], want["A"], rtol=1e-12, atol=1e-15)
    assert abs(want["M"][0, 2]) > 1e-3  # the layout couples translation and yaw
    # the scenario's angles reach the core as unit drive directions and radians
    d = np.radians([90, 170, 260, 10, 300])
    got = np.array([w["direction"] for w in model["wheels"]])
    np.testing.assert_allclose(got, np.stack([np.cos(d), np.sin(d)], axis=1), atol=1e-15)
    np.testing.assert_allclose(
        [w["roller_angle"] for w in model["wheels"]], np.radians([0, 45, 0, -45, 30])
    )


def test_a_custom_robot_runs_with_every_wheel_in_the_log() -> None:
    s = load_scenario("paper", overrides=[*CUSTOM, "sim.duration=5"])
    r = simulate(s)
    assert r.columns[-6:] == ("tau_cmd_4", "tau_cmd_5", "tau_4", "tau_5", "sat_4", "sat_5")
    assert r.info["wheels"] == 5 and np.all(np.isfinite(r.data))
    assert np.all(r["constraint_ok"] == 1.0)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (
            ["robot.position_x=[0.3, 0.3, -0.25]", "robot.position_y=[0.0, 0.0, 0.1]"],
            "robot.position_x",
        ),
        (
            [
                "robot.drive_angle_deg=[0, 0, 0]",
                "robot.position_x=[0, 0, 0]",
                "robot.position_y=[0.2, 0, -0.2]",
            ],
            "robot",
        ),
        (["robot.position_x=[0.3, 0.1]"], "robot.position_x"),
        (["robot.position_x=[1, 2, 3, 4, 5, 6, 7, 8, 9]"], "robot.position_x"),
        (["robot.radius=[0.05, 0, 0.05]"], "robot.radius"),
        (["robot.roller_angle_deg=[0, 85, 0]"], "robot.roller_angle_deg"),
        (["robot.position_y=[0.1, 0.2]"], "robot.position_y"),
    ],
)
def test_bad_geometry_exits_2_naming_the_field(
    overrides: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    sets = [x for o in ['robot.preset="custom"', *overrides] for x in ("--set", o)]
    code = main(["run", "paper", "--out", str(out), *sets])
    err = capsys.readouterr().err
    assert code == 2 and field in err, err
    assert not out.exists()
    with pytest.raises(ConfigError) as info:
        load_scenario("paper", overrides=['robot.preset="custom"', *overrides])
    assert info.value.field == field


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (['robot.preset="omni4"', "controller.tau_min=[-1, -1, -1]"], "controller.tau_min"),
        (['robot.preset="omni4"', "faults.wheel=5"], "faults.wheel"),
        (['robot.preset="hexa"'], "robot.preset"),
        (["faults.wheel_effectiveness=1.5"], "faults.wheel_effectiveness"),
        (['controller.allocation="best"'], "controller.allocation"),
    ],
)
def test_robot_and_fault_keys_name_the_field(overrides: list[str], field: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario("paper", overrides=overrides)
    assert info.value.field == field


@pytest.mark.parametrize("n", [0, 2, 9])
def test_a_custom_robot_of_too_few_or_many_wheels_gets_one_error_on_the_count(n: int) -> None:
    # Not one error per per-wheel list (robot.*, controller.tau_min, ...): the count alone.
    xs = list(range(n))
    ys = [0.0] * n
    with pytest.raises(ConfigError) as info:
        load_scenario(
            "paper",
            overrides=[
                'robot.preset="custom"',
                f"robot.position_x={xs}",
                f"robot.position_y={ys}",
                f"robot.radius={[0.05] * n}",
                f"controller.dtau_max={[0.1] * n}",
            ],
        )
    assert [e.field for e in info.value.errors] == ["robot.position_x"]
    assert info.value.message == (
        f"robot.position_x = {xs}: a robot of {n} wheels: allowed range: 3 to 8 wheels"
        ' (robot.preset = "custom": one value per wheel in each of its lists)'
    )


def test_per_wheel_defaults_follow_the_robot() -> None:
    s = load_scenario("paper").with_values({"robot.preset": "mecanum4"})
    assert s.controller.tau_min == (-300.0,) * 4 and s.controller.cascade_ki == (4.0,) * 4
    back = s.with_values({"robot.preset": "kiwi"})
    assert back.controller.tau_max == (300.0,) * 3


def test_the_controller_gives_a_torque_per_wheel() -> None:
    config = load_scenario("mecanum4").to_config()
    for precision in ("f64", "f32"):
        config["controller"]["precision"] = precision
        c = core.Controller(config)
        assert c.wheels == 4
        q, v, qr, dqr = [0.4, -0.4, 0.3], [0.1, 0.1, 0.1], [0.0] * 3, [0.15, 0.2, 0.1]
        state = c.init_state(q, v, qr, dqr)
        out = c.step(state, 0.0, q, v, qr, dqr, 1e-3)
        assert out["tau"].shape == (4,) and len(out["saturated"]) == 4
        assert np.all(np.isfinite(out["tau"])) and out["unmet"].shape == (3,)
        # nothing saturates: the wheels deliver the demand exactly
        assert np.max(np.abs(out["unmet"])) < (1e-4 if precision == "f32" else 1e-12)


@pytest.mark.parametrize("name", ["omni4", "mecanum4", "omni4-wheel-fault"])
def test_four_wheeled_builtins_hold_the_bounds(name: str) -> None:
    r = simulate(load_scenario(name))
    assert math.isnan(r.info["first_violation_t"])
    tau = np.stack([r[f"tau_{w}"] for w in range(1, 5)], axis=1)
    assert np.all(np.abs(tau) <= 300.0)


def test_a_dead_wheel_on_three_wheels_loses_the_robot() -> None:
    # The same fault as omni4-wheel-fault (wheel 1 dead from 20 s, not told):
    # four wheels keep the bounds, three do not (measured: out at 29.7 s).
    s = load_scenario(
        "paper",
        overrides=["faults.wheel=1", "faults.wheel_effectiveness=0", "faults.wheel_start=20"],
    )
    r = simulate(s)
    assert 25.0 < r.info["first_violation_t"] < 35.0
    sound = simulate(load_scenario("paper"))
    before = r.t < 20.0
    np.testing.assert_array_equal(r["x"][before], sound["x"][before])


def test_a_known_fault_is_shared_among_the_sound_wheels() -> None:
    base = [
        "faults.wheel=2",
        "faults.wheel_effectiveness=0",
        "faults.wheel_start=2",
        "sim.duration=6",
    ]
    told = simulate(load_scenario("omni4", overrides=[*base, "faults.wheel_known=true"]))
    after = told.t >= 2.0
    assert np.all(told["tau_2"][after] == 0.0)  # the allocation gives the dead wheel nothing
    blind = simulate(load_scenario("omni4", overrides=base))
    assert np.max(np.abs(blind["tau_2"][after])) > 1e-3
    sound = simulate(load_scenario("omni4", overrides=["sim.duration=6"]))
    err = {k: np.max(np.abs(v["x"] - sound["x"])) for k, v in (("told", told), ("blind", blind))}
    assert err["told"] < err["blind"]
