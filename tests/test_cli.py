"""The omnictrl command line, run in-process through ``main``."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import CORE_COLUMNS, make_synthetic_result
from omnictrl import Scenario, list_scenarios, load_scenario
from omnictrl.cli import main
from omnictrl.output.files import MARKER


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def entries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


# --------------------------------------------------------------------------
# Invalid input: exit 2, the field on stderr, nothing written
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["plant.m=-1"], "plant.m"),
        (["controller.b1=[0,0.5,0.5]"], "controller.b1"),
        (["controller.k3=[1,1,1]"], "controller.k3"),
        (["contoller.k1=[1,1,1]"], "contoller"),
        (["sim.dt=1"], "sim.dt"),
        (["controller.compensation=eq8"], "controller.compensation"),
        (["plant.m"], "plant.m"),
    ],
)
def test_run_refuses_invalid_input(
    overrides: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results" / "run"
    argv = ["run", "paper", "--out", str(out)]
    for o in overrides:
        argv += ["--set", o]
    code, stdout, stderr = run_cli(capsys, *argv)
    assert code == 2
    assert field in stderr
    assert stdout == ""
    assert not out.exists() and not out.parent.exists()
    assert entries(tmp_path) == []


def test_run_suggests_the_nearest_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, stderr = run_cli(
        capsys, "run", "paper", "--out", str(tmp_path / "o"), "--set", "controller.k3=1"
    )
    assert code == 2
    assert "unknown key controller.k3; did you mean controller.k1?" in stderr


def test_run_refuses_an_invalid_file(
    tmp_path: Path, write_scenario: Callable[..., Path], capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_scenario("[plant]\nm = 0\n")
    out = tmp_path / "out"
    code, _, stderr = run_cli(capsys, "run", str(path), "--out", str(out))
    assert code == 2 and "plant.m = 0" in stderr
    assert not out.exists()


def test_run_refuses_what_the_core_refuses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("omnictrl._core")
    out = tmp_path / "out"
    code, _, stderr = run_cli(
        capsys, "run", "paper", "--out", str(out), "--set", "initial.q=[0.6,0,0]"
    )
    assert code == 2 and "initial.q" in stderr
    assert not out.exists()


def test_unknown_scenario_and_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, stderr = run_cli(capsys, "show", "papr")
    assert code == 2 and "did you mean paper" in stderr
    code, _, _ = run_cli(capsys)  # no subcommand
    assert code == 2
    code, _, _ = run_cli(capsys, "run", "paper", "--no-such-option")
    assert code == 2
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0 and out.startswith("omnictrl ")


# --------------------------------------------------------------------------
# scenarios, show, validate
# --------------------------------------------------------------------------


def test_scenarios_lists_the_builtins(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, "scenarios")
    assert code == 0 and err == ""
    lines = out.splitlines()
    names = [line.split()[0] for line in lines]
    assert names == [
        "circle",
        "lemniscate",
        "mecanum4",
        "mismatch",
        "noisy",
        "omni4",
        "omni4-wheel-fault",
        "paper",
        "paper-tight",
    ]
    assert all(len(line.split(maxsplit=1)) == 2 for line in lines)  # every one described


@pytest.mark.parametrize("name", list_scenarios())
def test_show_prints_the_resolved_scenario(
    name: str, capsys: pytest.CaptureFixture[str], write_scenario: Callable[..., Path]
) -> None:
    code, out, _ = run_cli(capsys, "show", name)
    assert code == 0
    assert out == load_scenario(name).to_toml()
    assert load_scenario(write_scenario(out)) == load_scenario(name)


CUSTOM_WHEEL_KEYS = ("position_x", "position_y", "drive_angle_deg", "radius", "roller_angle_deg")


@pytest.mark.parametrize("preset", ["kiwi", "omni4", "mecanum4", "custom"])
def test_show_prints_the_custom_wheels_only_for_a_custom_robot(
    preset: str, capsys: pytest.CaptureFixture[str], write_scenario: Callable[..., Path]
) -> None:
    # A preset's wheels are its own: the custom lists (the kiwi's by default) are not printed.
    code, out, _ = run_cli(capsys, "show", "paper", "--set", f'robot.preset="{preset}"')
    assert code == 0
    robot = out.split("[robot]\n", 1)[1].split("\n[", 1)[0]
    printed = [k for k in CUSTOM_WHEEL_KEYS if f"\n{k} = " in f"\n{robot}"]
    assert printed == (list(CUSTOM_WHEEL_KEYS) if preset == "custom" else [])
    assert load_scenario(write_scenario(out)).robot.preset == preset
    # a list set on a preset (ignored, but part of the scenario) is still written
    code, out, _ = run_cli(capsys, "show", "mecanum4", "--set", "robot.radius=[0.1, 0.1, 0.1]")
    assert code == 0 and "\nradius = [0.1, 0.1, 0.1]" in out and "\nposition_x = " not in out


def test_show_applies_overrides(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(capsys, "show", "paper", "--set", "plant.m=9.5", "--set", "sim.seed=7")
    assert code == 0
    s = Scenario.from_toml(out)
    assert s.plant.m == 9.5 and s.sim.seed == 7


def test_validate(capsys: pytest.CaptureFixture[str], write_scenario: Callable[..., Path]) -> None:
    good = write_scenario(load_scenario("paper").to_toml())
    code, out, err = run_cli(capsys, "validate", str(good))
    assert (code, out, err) == (0, "ok\n", "")
    bad = write_scenario("[controller]\nk3 = [1, 1, 1]\n")
    code, out, err = run_cli(capsys, "validate", str(bad))
    assert code == 2 and out == ""
    assert "controller.k3" in err and "did you mean controller.k1?" in err
    code, out, err = run_cli(capsys, "validate", str(good), "--set", "controller.rbf_nodes=65")
    assert code == 2 and "controller.rbf_nodes" in err
    broken = write_scenario("[plant\n")
    code, _, err = run_cli(capsys, "validate", str(broken))
    assert code == 2 and "not valid TOML" in err


# --------------------------------------------------------------------------
# run: output, atomicity
# --------------------------------------------------------------------------

RUN_FILES = {
    "trajectory.csv",
    "trajectory.parquet",
    "metrics.json",
    "claims.json",
    "report.html",
    "scenario.toml",
    "fig2_path.png",
    "fig3_pose.png",
    "fig4_velocity.png",
    "fig5_errors.png",
    "fig6_surface.png",
    "fig7_torque.png",
    MARKER,
}


def _need_analysis() -> None:
    for module in (
        "omnictrl.analysis.metrics",
        "omnictrl.output.figures",
        "omnictrl.output.report",
    ):
        pytest.importorskip(module)


def test_run_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    core = pytest.importorskip("omnictrl._core")
    _need_analysis()
    import pandas as pd

    out = tmp_path / "nested" / "paper"
    code, stdout, stderr = run_cli(
        capsys, "run", "paper", "--out", str(out), "--set", "sim.duration=2"
    )
    assert code == 0, stderr
    assert set(entries(out)) == RUN_FILES
    assert entries(out.parent) == ["paper"]  # no temporary directory left behind
    # the exact parser: the default one of pandas < 3 may be an ulp off
    csv = pd.read_csv(out / "trajectory.csv", float_precision="round_trip")
    assert list(csv.columns) == core.columns()
    assert len(csv) == 2001
    parquet = pd.read_parquet(out / "trajectory.parquet")
    assert list(parquet.columns) == core.columns()
    np.testing.assert_allclose(csv.to_numpy(), parquet.to_numpy(), rtol=1e-15, atol=0)
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["constraint_held"] is True
    claims = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert {c["name"] for c in claims} >= {"e1_bound", "e2_bound", "torque_limits"}
    resolved = load_scenario(out / "scenario.toml")
    assert resolved == load_scenario("paper", overrides=["sim.duration=2"])
    assert (out / "report.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert "claims" in stdout and "e1_max_abs" in stdout


def _fake_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Replace the native simulation by a synthetic result (no core needed)."""
    result = make_synthetic_result()

    def fake_simulate(scenario: Any, *, overrides: Any = ()) -> Any:
        return result

    monkeypatch.setattr(sys.modules["omnictrl.run.simulate"], "simulate", fake_simulate)


def test_run_writes_everything_or_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _need_analysis()
    from omnictrl.output import figures as plots

    _fake_run(monkeypatch)

    def broken_save_all(result: Any, out_dir: Path, **kwargs: Any) -> dict[str, Path]:
        (Path(out_dir) / "fig2_path.png").write_bytes(b"half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(plots, "save_all", broken_save_all)
    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError, match="disk full"):
        main(["run", "paper", "--out", str(out)])
    assert entries(tmp_path) == []  # neither out, nor its new parents, nor a temporary dir


def test_run_with_synthetic_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _need_analysis()
    _fake_run(monkeypatch)
    out = tmp_path / "out"
    code, stdout, _ = run_cli(capsys, "run", "paper", "--out", str(out))
    assert code == 0
    assert set(entries(out)) == RUN_FILES
    header = (out / "trajectory.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.split(",") == list(CORE_COLUMNS)
    assert "claims passed" in stdout


def test_run_does_not_clobber_without_force(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _need_analysis()
    _fake_run(monkeypatch)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine", encoding="utf-8")
    code, _, stderr = run_cli(capsys, "run", "paper", "--out", str(out))
    assert code == 1 and "--force" in stderr
    assert entries(out) == ["keep.txt"]
    code, _, stderr = run_cli(capsys, "run", "paper", "--out", str(out), "--force")
    assert code == 1 and "never replaced" in stderr  # --force never replaces the user's files
    assert entries(out) == ["keep.txt"]
    (out / "keep.txt").unlink()
    code, _, _ = run_cli(capsys, "run", "paper", "--out", str(out))
    assert code == 0 and set(entries(out)) == RUN_FILES
    code, _, _ = run_cli(capsys, "run", "paper", "--out", str(out), "--force")
    assert code == 0 and set(entries(out)) == RUN_FILES  # a folder omnictrl wrote
    assert entries(tmp_path) == ["out"]
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, _ = run_cli(capsys, "run", "paper", "--out", str(empty))
    assert code == 0 and set(entries(empty)) == RUN_FILES


def test_run_check_fails_on_a_failed_claim(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _need_analysis()
    from omnictrl.output import report

    _fake_run(monkeypatch)
    real = report.check_claims

    def failing(result: Any, metrics: Any, **kwargs: Any) -> Any:
        claims = real(result, metrics, **kwargs)
        return [type(c)(name=c.name, passed=False, detail=c.detail) for c in claims]

    monkeypatch.setattr(report, "check_claims", failing)
    code, stdout, _ = run_cli(capsys, "run", "paper", "--out", str(tmp_path / "o"), "--check")
    assert code == 1 and "FAIL" in stdout
    code, _, _ = run_cli(capsys, "run", "paper", "--out", str(tmp_path / "p"))
    assert code == 0
