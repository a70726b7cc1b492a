"""Faults from the scenario file to the core and back: each fault's
documented outcome on ``paper``, the errors, the fault study and its
command, and the slip on MuJoCo."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omnictrl import ConfigError, load_scenario, simulate
from omnictrl.cli import main
from omnictrl.experiments.faults import (
    DEFAULT_SIZES,
    fault_study,
    parse_fault,
    recovery_time,
)
from omnictrl.mujoco import MujocoPlant
from omnictrl.run.simulate import metrics_in_core
from omnictrl.scenario.faults import FAULT_KINDS

#: The paper's scenario shortened to 30 s, the fault from 10 s.
BASE = ["sim.duration=30"]
START = 10.0


def outcome(*overrides: str) -> tuple[bool, float]:
    """(whether the true bounds held, the peak true error from 10 s on) of ``paper``."""
    scenario = load_scenario("paper", overrides=[*BASE, *overrides])
    grid = np.linspace(0.0, 30.0, 3001)
    metrics, envelope, _ = metrics_in_core(scenario, t_grid=grid)
    return bool(metrics["true_bounds_held"]), float(np.max(envelope[grid >= START]))


def fault(kind: str, size: float, **extra: object) -> list[str]:
    """The ``--set`` overrides of one fault of ``size`` from 10 s on."""
    changes = FAULT_KINDS[kind].changes(size, start=START, duration=math.inf)
    out = []
    for key, value in {**changes, **{f"faults.{k}": v for k, v in extra.items()}}.items():
        if isinstance(value, tuple):
            value = "[" + ",".join(str(v) for v in value) + "]"
        elif isinstance(value, str):
            value = f'"{value}"'
        out.append(f"{key}={value}")
    return out


# ----------------------------------------------------------------------------
# each fault's documented outcome for the paper's controller (docs/failure-modes.md)
# ----------------------------------------------------------------------------

#: (fault, size it survives, size that loses it; None: none in the grid).
OUTCOMES = [
    ("delay", 64, None),
    ("missed", 0.9, 1.0),
    ("jitter", 9e-4, None),
    ("encoders", 2048, 1024),
    ("dropout", 0.99, 1.0),
    ("outliers", 0.45, 1.0),
    ("stuck", 3.0, 10.0),
    ("torque_limit", 3e-4, 1e-4),
    ("payload", 81.0, None),
    ("pulse", 30.0, 50.0),
    ("reference_jump", 0.45, 0.6),
    ("wheel", 0.2, 0.0),
]


@pytest.mark.parametrize(("kind", "held", "lost"), OUTCOMES, ids=[o[0] for o in OUTCOMES])
def test_each_fault_has_its_documented_outcome_on_paper(
    kind: str, held: float, lost: float | None
) -> None:
    nominal = outcome()
    ok, peak = outcome(*fault(kind, held))
    assert ok, f"{kind} = {held} should hold"
    assert peak < 0.5
    if lost is not None:
        ok, peak = outcome(*fault(kind, lost))
        assert not ok, f"{kind} = {lost} should be lost"
        assert peak > 0.5
    assert nominal[0]


def test_a_bias_moves_where_the_robot_goes() -> None:
    # The controller tracks what it measures: a bias of 0.2 m on x puts the
    # robot 0.2 m off, within its bound.
    ok, peak = outcome(*fault("bias", 0.2))
    assert ok and 0.18 < peak < 0.22


def test_a_fault_before_its_start_changes_nothing() -> None:
    plain = simulate(load_scenario("paper", overrides=[*BASE, "sim.duration=9"]))
    late = simulate(
        load_scenario("paper", overrides=[*BASE, "sim.duration=9", *fault("delay", 30)])
    )
    np.testing.assert_array_equal(plain.data, late.data)


def test_random_faults_follow_the_seed() -> None:
    sets = [*fault("missed", 0.5), *fault("dropout", 0.5)]
    a = simulate(load_scenario("paper", overrides=[*BASE, *sets, "sim.seed=1"]))
    b = simulate(load_scenario("paper", overrides=[*BASE, *sets, "sim.seed=1"]))
    c = simulate(load_scenario("paper", overrides=[*BASE, *sets, "sim.seed=2"]))
    np.testing.assert_array_equal(a.data, b.data)
    assert not np.array_equal(a.data, c.data)


# ----------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["faults.delay_periods=65"], "faults.delay_periods"),
        (["faults.jitter=0.001"], "faults.jitter"),  # a whole period
        (["faults.missed_rate=1.5"], "faults.missed_rate"),
        (["faults.dropout_duration=-1"], "faults.dropout_duration"),
        (['faults.stuck="camera"'], "faults.stuck"),
        (["faults.payload_mass=-9"], "faults.payload_mass"),
        (["faults.torque_limit_scale=0"], "faults.torque_limit_scale"),
        (["faults.pulse=[1,2]"], "faults.pulse"),
    ],
)
def test_bad_faults_name_their_key(overrides: list[str], field: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario("paper", overrides=overrides)
    assert info.value.field == field, info.value


def test_slip_is_refused_on_the_rigid_body_plant() -> None:
    scenario = load_scenario("paper", overrides=[*BASE, "faults.slip_friction=0.1"])
    with pytest.raises(ConfigError) as info:
        simulate(scenario)
    assert info.value.field == "faults.slip_friction"
    assert "MuJoCo" in info.value.message


def test_cli_refuses_an_unknown_fault_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["faults", "paper", "--fault", "earthquake", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--fault" in err and "delay" in err
    assert not out.exists()


def test_parse_fault_and_recovery_time() -> None:
    assert parse_fault("delay") == ("delay", tuple(DEFAULT_SIZES["delay"]))
    assert parse_fault("pulse=5,10") == ("pulse", (5.0, 10.0))
    with pytest.raises(ConfigError):
        parse_fault("pulse=x")
    t = np.linspace(0.0, 10.0, 11)
    env = np.zeros((11, 3))
    assert recovery_time(t, env, start=2.0, band=0.1) == 0.0
    env[5:8, 1] = 1.0  # out of the band from 5 s to 7 s
    assert recovery_time(t, env, start=2.0, band=0.1) == pytest.approx(6.0)
    env[-1, 0] = np.nan  # not finite at the end: not recovered
    assert recovery_time(t, env, start=2.0, band=0.1) == math.inf


# ----------------------------------------------------------------------------
# the study and its command
# ----------------------------------------------------------------------------


def test_fault_study_cells() -> None:
    study = fault_study(
        "paper",
        faults={"pulse": (10.0, 50.0)},
        controllers=["blf-dsc", "computed-torque"],
        samples=2,
        overrides=BASE,
        start=START,
    )
    cells = study.cells().set_index(["fault", "size", "controller"])
    assert len(cells) == 6 and (cells["runs"] == 2).all()
    # The barrier holds a push of 10 m/s² the computed torque does not; 50
    # pushes the paper's controller out of its constraint set for good, while
    # the computed torque comes back.
    assert cells.loc[("pulse", 10.0, "blf-dsc"), "hold_rate"] == 1.0
    assert cells.loc[("pulse", 10.0, "computed-torque"), "hold_rate"] == 0.0
    assert cells.loc[("pulse", 50.0, "blf-dsc"), "recovery_s"] == math.inf
    assert math.isfinite(cells.loc[("pulse", 50.0, "computed-torque"), "recovery_s"])
    assert cells.loc[("pulse", 50.0, "blf-dsc"), "flagged"] == 2
    low, high = cells.loc[("none", 0.0, "blf-dsc"), ["hold_low", "hold_high"]]
    assert 0.0 < low < 1.0 and high == 1.0
    runs = study.runs()
    assert len(runs) == 12 and runs["sim.seed"].nunique() == 2


def test_fault_study_refuses_what_its_plant_does_not_take() -> None:
    with pytest.raises(ConfigError) as info:
        fault_study("paper", faults=["slip"], samples=1, overrides=BASE)
    assert info.value.field == "faults"
    with pytest.raises(ConfigError) as info:
        fault_study("paper", faults=["delay"], samples=1, plant=MujocoPlant(), overrides=BASE)
    assert info.value.field == "faults"
    with pytest.raises(ConfigError) as info:
        fault_study("paper", faults=["delay"], samples=1, start=31.0, overrides=BASE)
    assert info.value.field == "start"


def test_cli_faults_on_a_small_grid_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "study"
    argv = ["faults", "paper", "--set", "sim.duration=12", "--fault", "delay=5"]
    argv += ["--fault", "reference_jump=0.6", "--controllers", "blf-dsc,quadratic"]
    argv += ["--samples", "2", "--start", "4", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    assert "12 runs in 6 cells" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    expected = {"faults.csv", "faults.parquet", "runs.csv", "runs.parquet", "faults.md"}
    assert expected | {"faults.json", "scenario.toml", "heatmaps.png", "report.html"} <= names
    cells = pd.read_csv(out / "faults.csv")
    assert list(cells["fault"]) == ["none", "none", "delay", "delay"] + ["reference_jump"] * 2
    jump = cells[cells["fault"] == "reference_jump"].set_index("controller")
    # A jump beyond the bound: the quadratic ablation comes back, the barrier does not.
    assert jump.loc["quadratic", "recovered"] == 2 and jump.loc["blf-dsc", "recovered"] == 0
    definition = json.loads((out / "faults.json").read_text(encoding="utf-8"))
    assert definition["faults"] == {"delay": [5.0], "reference_jump": [0.6]}
    assert "omnictrl faults scenario.toml" in definition["command"]
    assert "<table>" in (out / "report.html").read_text(encoding="utf-8")


# ----------------------------------------------------------------------------
# MuJoCo: the floor's slip
# ----------------------------------------------------------------------------


def test_mujoco_slip_loosens_the_grip_and_other_faults_are_refused() -> None:
    pytest.importorskip("mujoco")
    from omnictrl.mujoco.run import simulate_mujoco

    def final_error(*overrides: str) -> float:
        scenario = load_scenario("paper", overrides=["sim.duration=2", *overrides])
        data, columns, _ = simulate_mujoco(scenario.to_config())
        col = {n: i for i, n in enumerate(columns)}
        return max(abs(data[-1, col[a]] - data[-1, col[f"{a}_ref"]]) for a in ("x", "y"))

    grip, slip = final_error(), final_error("faults.slip_friction=0.001")
    # On ice the initial correction (about 0.5 m/s² at first) slips: the
    # robot is left further behind.
    assert slip > 2.0 * grip
    scenario = load_scenario("paper", overrides=["sim.duration=1", "faults.delay_periods=3"])
    with pytest.raises(ConfigError) as info:
        simulate_mujoco(scenario.to_config())
    assert info.value.field == "faults.delay_periods"
