"""Scenario files from someone else: data only, no file read outside the
scenario's folder, size limits, and every string escaped in the reports."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from omnictrl import ConfigError, load_scenario
from omnictrl.cli import main
from omnictrl.scenario.fields import MAX_WEIGHTS_BYTES
from omnictrl.scenario.io import MAX_SCENARIO_BYTES

W = np.arange(33, dtype=np.float64).reshape(3, 11) / 100.0


def scenario_with_weights(folder: Path, name: str) -> Path:
    """A scenario file in ``folder`` whose ``initial.W`` is the file ``name``."""
    path = folder / "s.toml"
    path.write_text(f'[initial]\nW = "{name}"\n[sim]\nduration = 0.01\n', encoding="utf-8")
    return path


@pytest.mark.parametrize("suffix", [".npy", ".csv"])
def test_weights_in_the_scenarios_folder_load(tmp_path: Path, suffix: str) -> None:
    sub = tmp_path / "weights"
    sub.mkdir()
    file = sub / f"w{suffix}"
    if suffix == ".npy":
        np.save(file, W)
    else:
        np.savetxt(file, W, delimiter=",")
    s = load_scenario(scenario_with_weights(tmp_path, f"weights/w{suffix}"))
    assert s.initial.W is not None
    np.testing.assert_allclose(np.asarray(s.initial.W), W, rtol=1e-15)


@pytest.mark.parametrize("where", ["parent", "absolute", "link"])
def test_weights_outside_the_scenarios_folder_are_refused(
    tmp_path: Path, where: str, capsys: pytest.CaptureFixture[str]
) -> None:
    inside, outside = tmp_path / "scenario", tmp_path / "elsewhere"
    inside.mkdir()
    outside.mkdir()
    np.save(outside / "w.npy", W)
    if where == "parent":
        name = "../elsewhere/w.npy"
    elif where == "absolute":
        name = str(outside / "w.npy")
    else:
        os.symlink(outside / "w.npy", inside / "w.npy")
        name = "w.npy"
    path = scenario_with_weights(inside, name)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "initial.W" and "outside the scenario's folder" in str(info.value)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert "initial.W" in capsys.readouterr().err and not out.exists()


def test_a_huge_weights_file_is_not_read(tmp_path: Path) -> None:
    big = tmp_path / "w.csv"
    with big.open("wb") as f:
        f.truncate(MAX_WEIGHTS_BYTES + 1)
    with pytest.raises(ConfigError) as info:
        load_scenario(scenario_with_weights(tmp_path, "w.csv"))
    assert info.value.field == "initial.W" and "bytes" in str(info.value)


def test_a_huge_or_binary_scenario_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_SCENARIO_BYTES + "\n", encoding="utf-8")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \xff\xfe\n")
    for path, what in ((big, "bytes"), (binary, "UTF-8")):
        with pytest.raises(ConfigError) as info:
            load_scenario(path)
        assert info.value.field == "scenario" and what in str(info.value)
        assert main(["validate", str(path)]) == 2
        assert "scenario" in capsys.readouterr().err


def test_a_scenario_is_data_not_code(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text("[plant]\nm = \"__import__('os').getcwd()\"\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "plant.m" and "expected a number" in str(info.value)


def test_every_string_is_escaped_in_the_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "s.toml"
    name = "<script>alert(1)</script>"
    description = 'a <img src=x onerror="alert(2)"> & more'
    path.write_text(
        f"name = {name!r}\ndescription = {description!r}\n[sim]\nduration = 0.2\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "<script" not in html and "<img src=x" not in html and 'onerror="' not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "&lt;img src=x onerror=&quot;alert(2)&quot;&gt; &amp; more" in html
    # without --out the folder is named after the scenario, stripped of what a path would read
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(path)]) == 0
    made = [p.name for p in (tmp_path / "out").iterdir() if p.name != "report.html"]
    assert "_script_alert_1___script_" in made
