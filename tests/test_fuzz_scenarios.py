"""The scenario loader's fuzz targets as ordinary tests: every checked-in
corpus input and regression replayed, then seeded structure-aware
mutations of the seed scenarios (a short fuzzing run without atheris).

An input passes when loading it and building and running what it describes
succeeds or raises ``ConfigError`` (``fuzz/scenario_fuzz.py``); any other
exception, or a torque not finite or outside the limits, fails.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest
from omnictrl.cli import main

pytest.importorskip("omnictrl._core")

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "fuzz"
if str(FUZZ) not in sys.path:
    sys.path.insert(0, str(FUZZ))

import scenario_fuzz  # noqa: E402 - after the sys.path entry above

#: Seeded mutations run by :func:`test_seeded_mutations_load_or_are_refused`.
MUTATIONS = 160


def _files(kind: str, target: str) -> list[Path]:
    folder = FUZZ / kind / target
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix != ".md")


def _ids(paths: list[Path]) -> list[str]:
    return [f"{p.parent.parent.name}/{p.name}" for p in paths]


BYTES = _files("corpus", "scenario_bytes") + _files("regressions", "scenario_bytes")
TOML = _files("regressions", "scenario_toml")
CHOICES = _files("corpus", "scenario_toml")


@pytest.mark.parametrize("path", BYTES + TOML, ids=_ids(BYTES + TOML))
def test_a_scenario_file_loads_or_is_refused(path: Path, tmp_path: Path) -> None:
    assert scenario_fuzz.scenario_bytes(path.read_bytes(), tmp_path) in ("accepted", "refused")


# A noise std near the float range overflows numpy's scaling (the run then
# refuses the infinite noise with a ConfigError): see docs/fuzzing.md.
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("path", CHOICES, ids=_ids(CHOICES))
def test_a_mutated_scenario_loads_or_is_refused(path: Path, tmp_path: Path) -> None:
    assert scenario_fuzz.scenario_toml(path.read_bytes(), tmp_path) in ("accepted", "refused")


@pytest.mark.parametrize("path", TOML, ids=_ids(TOML))
def test_the_command_line_validates_or_refuses_a_regression(
    path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file = tmp_path / "scenario.toml"
    file.write_bytes(path.read_bytes())
    status = main(["validate", str(file)])
    err = capsys.readouterr().err
    assert status in (0, 2), err
    assert status == 0 or err.strip()


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("chunk", range(4))
def test_seeded_mutations_load_or_are_refused(chunk: int, tmp_path: Path) -> None:
    rng = random.Random(20_240_601 + chunk)
    outcomes = {"accepted": 0, "refused": 0}
    for _ in range(MUTATIONS // 4):
        data = rng.randbytes(rng.randrange(8, 160))
        outcomes[scenario_fuzz.scenario_toml(data, tmp_path)] += 1
    assert outcomes["refused"] > 0


def test_the_seeds_are_accepted(tmp_path: Path) -> None:
    for seed in scenario_fuzz.seeds():
        text = scenario_fuzz.to_toml(seed)
        assert scenario_fuzz.check_text(text, tmp_path) == "accepted", text


def test_random_bytes_load_or_are_refused(tmp_path: Path) -> None:
    rng = random.Random(7)
    for _ in range(40):
        data = rng.randbytes(rng.randrange(1, 300))
        assert scenario_fuzz.scenario_bytes(data, tmp_path) == "refused"
    assert scenario_fuzz.scenario_bytes(b"", tmp_path) == "accepted"  # the defaults


# -- what fuzzing found ---------------------------------------------------------


@pytest.mark.parametrize("bandwidth", ["1.4496e-319", "1e-300", "5e-324", "1e-6"])
def test_a_noise_bandwidth_too_small_to_filter_is_refused(bandwidth: str, tmp_path: Path) -> None:
    # Found by fuzzing: a subnormal bandwidth passed the checks (> 0), then
    # the noise generator raised OverflowError (10 / (bandwidth dt) = inf);
    # 1e-300 gave a filter of zero gain, hence infinite noise, refused only
    # when the run started. The core now refuses any cut-off below 1e-5
    # cycles per sample, and the checks ask it.
    from omnictrl import ConfigError, load_scenario

    path = tmp_path / "s.toml"
    path.write_text(
        f"[disturbance]\nnoise_std = [0.01, 0.01, 0.01]\nnoise_bandwidth = {bandwidth}\n",
        encoding="utf-8",
    )
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "disturbance.noise_bandwidth"
    assert "allowed range: >= 1e-5 / sim.dt" in str(info.value)


def test_a_custom_robot_without_wheels_is_refused(tmp_path: Path) -> None:
    # Found by fuzzing: position_x = [] made the per-wheel defaults empty,
    # and filling the controller's per-wheel keys raised IndexError.
    from omnictrl import ConfigError, load_scenario

    path = tmp_path / "s.toml"
    path.write_text(
        '[robot]\npreset = "custom"\nposition_x = []\n[controller]\ntau_min = [-5.0, -5.0]\n',
        encoding="utf-8",
    )
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "robot.position_x"
