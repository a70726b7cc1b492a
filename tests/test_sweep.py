"""Parameter sweeps: grid syntax, the cartesian product, outcomes, outputs and the CLI."""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import pandas as pd
import pytest
from omnictrl import load_scenario, simulate
from omnictrl.cli import main
from omnictrl.errors import ConfigError
from omnictrl.experiments.sweep import GridAxis, parse_grid_axis, sweep
from omnictrl.output.files import MARKER

SHORT = ["sim.duration=1"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("controller.k1=[0.25, 0.5, 1]", GridAxis("controller.k1", (0.25, 0.5, 1))),
        (
            'controller.compensation=["eq7", "off"]',
            GridAxis("controller.compensation", ("eq7", "off")),
        ),
        (
            "controller.b1=[[0.5, 0.5, 0.5], [0.3, 0.3, 0.5]]",
            GridAxis("controller.b1", ([0.5, 0.5, 0.5], [0.3, 0.3, 0.5])),
        ),
    ],
)
def test_parse_grid_axis(text: str, expected: GridAxis) -> None:
    assert parse_grid_axis(text) == expected


@pytest.mark.parametrize(
    "text", ["controller.k1", "k1=[1]", "controller.k1=1", "controller.k1=[", "controller.k1=[]"]
)
def test_malformed_grid_axes_name_the_option(text: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_grid_axis(text)
    assert err.value.field == "grid" and text in str(err.value)


def test_a_number_for_a_vector_field_sets_every_component() -> None:
    base = load_scenario("paper")
    axis = parse_grid_axis("controller.k1=[0.25]")
    assert axis.value_for(0.25, base) == (0.25, 0.25, 0.25)
    assert parse_grid_axis("plant.m=[9]").value_for(9, base) == 9


def test_every_combination_runs_in_order_and_matches_a_direct_run() -> None:
    result = sweep(
        "paper",
        grid=[parse_grid_axis("controller.k1=[0.25, 1.0]"), parse_grid_axis("plant.m=[8, 9, 10]")],
        overrides=SHORT,
    )
    table = result.table()
    assert list(zip(table["controller.k1"], table["plant.m"], strict=True)) == [
        (0.25, 8), (0.25, 9), (0.25, 10), (1.0, 8), (1.0, 9), (1.0, 10),
    ]  # fmt: skip
    assert result.counts()["held"] == 6
    direct = simulate("paper", overrides=[*SHORT, "controller.k1=[1,1,1]", "plant.m=9"]).metrics()
    row = table.iloc[4]
    assert row["rms_error_last_y"] == direct["rms_error_last"][1]
    assert row["margin_min"] == direct["margin_min"]


def test_invalid_points_are_outcomes() -> None:
    result = sweep("paper", grid=[parse_grid_axis("controller.k1=[0.5, 0, -1]")], overrides=SHORT)
    table = result.table()
    assert list(table["status"]) == ["held", "invalid", "invalid"]
    assert table["note"][1].startswith("controller.k1")
    assert math.isnan(table["rms_error_last_x"][2])


def test_an_unknown_field_is_an_error_with_the_nearest_name() -> None:
    with pytest.raises(ConfigError, match=r"did you mean controller\.k1"):
        sweep("paper", grid=[parse_grid_axis("controller.kk1=[1, 2]")], overrides=SHORT)
    with pytest.raises(ConfigError, match="given twice"):
        sweep("paper", grid=[parse_grid_axis("plant.m=[8]"), parse_grid_axis("plant.m=[9]")])


def test_cli_writes_every_output_and_its_command_reruns_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sw"
    args = ["sweep", "paper", "--grid", 'controller.compensation=["eq7", "off"]']
    assert main([*args, "--set", "sim.duration=1", "--out", str(out)]) == 0
    assert "2 points of paper: held 2" in capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir() if p.name != MARKER)
    assert names == [
        "report.html",
        "scenario.toml",
        "sweep.csv",
        "sweep.json",
        "sweep.md",
        "sweep.parquet",
        "sweep.png",
    ]
    command = json.loads((out / "sweep.json").read_text())["command"]
    again = tmp_path / "again"
    argv = shlex.split(
        command.replace("scenario.toml", str(out / "scenario.toml")).replace("DIR", str(again))
    )
    assert argv[0] == "omnictrl" and main(argv[1:]) == 0
    pd.testing.assert_frame_equal(pd.read_csv(again / "sweep.csv"), pd.read_csv(out / "sweep.csv"))


@pytest.mark.parametrize(
    ("grid", "needle"),
    [
        ("controller.k1=1", "--grid 'controller.k1=1'"),
        ("controller.kk=[1]", "unknown key controller.kk"),
    ],
)
def test_cli_bad_grid_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], grid: str, needle: str
) -> None:
    out = tmp_path / "sw"
    assert main(["sweep", "paper", "--grid", grid, "--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
