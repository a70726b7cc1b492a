"""Compatibility: files written by omnictrl 0.1.0, the built-in files, the core's configuration.

``tests/data/v0_1_0`` holds the six built-in scenarios as 0.1.0 shipped them
(every field written out) and ``to_config.json``, the configuration of the
native core each resolved to then (arrays by shape and SHA-256 of their
float64 bytes). Since then the core generates the noise itself: a noisy
scenario's configuration carries the noise's parameters where 0.1.0 gave
the core tables drawn by numpy and filtered by scipy, which are not
compared (their bits were never numpy's or scipy's promise).
"""

from __future__ import annotations

import hashlib
import json
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from omnictrl.scenario import Scenario, list_scenarios, load_scenario
from omnictrl.scenario.toml import BUILTIN_HEADER

DATA = Path(__file__).resolve().parent / "data" / "v0_1_0"
BUILTINS = tuple(list_scenarios())
#: The built-in scenarios 0.1.0 shipped.
OLD_BUILTINS = tuple(sorted(p.stem for p in DATA.glob("*.toml")))
#: Keys of the core's configuration added since 0.1.0, with the values that
#: keep 0.1.0's behaviour (the paper's robot and its clip allocation).
NEW_CONTROLLER_KEYS = {
    "allocation": "clip",
    "allocation_regularisation": 1e-9,
    "allocation_max_iterations": 32,
    "frontend_gate": False,
    "frontend_gate_bound": [0.05, 0.05, 0.05],
    "frontend_gate_periods": 1000,
    "frontend_observer": False,
    "frontend_observer_bandwidth": 50.0,
    **{
        f"b{g}_{key}": value
        for g in (1, 2)
        for key, value in (
            ("shape", "constant"),
            ("final", [0.5, 0.5, 0.5]),
            ("rate", 1.0),
            ("time", 1.0),
            ("table", [[0.0, 1.0], [1.0, 1.0]]),
            ("lower_ratio", [1.0, 1.0, 1.0]),
        )
    },
    "recovery": False,
    "recovery_trigger": 0.99,
    "recovery_margin": 0.1,
    "recovery_rate": 1.0,
    "recovery_dwell": 0.1,
    "recovery_settle": 0.001,
}


def _digest(value: Any) -> Any:
    """``value`` with every array replaced by its shape and SHA-256, as in to_config.json."""
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value, dtype=np.float64)
        return {"__array__": list(a.shape), "sha256": hashlib.sha256(a.tobytes()).hexdigest()}
    if isinstance(value, dict):
        return {k: _digest(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_digest(v) for v in value]
    return value


def test_the_fixtures_are_builtins() -> None:
    assert set(OLD_BUILTINS) <= set(BUILTINS) and len(OLD_BUILTINS) == 6


@pytest.mark.parametrize("name", OLD_BUILTINS)
def test_a_file_written_by_0_1_0_loads_as_the_builtin(name: str) -> None:
    old = load_scenario(DATA / f"{name}.toml")
    assert old == load_scenario(name)
    assert _digest(old.to_config()) == _digest(load_scenario(name).to_config())


@pytest.mark.parametrize("name", OLD_BUILTINS)
def test_to_config_is_what_0_1_0_gave_the_core(name: str) -> None:
    expected = json.loads((DATA / "to_config.json").read_text(encoding="utf-8"))[name]
    config = load_scenario(name).to_config()
    assert "robot" not in config and "faults" not in config
    for key, value in NEW_CONTROLLER_KEYS.items():
        assert config["controller"].pop(key) == value
    scenario = load_scenario(name)
    noise = config["disturbance"].pop("noise", None), config.pop("measurement_noise", None)
    old_noise = expected["disturbance"].pop("noise", None), expected.pop("measurement_noise", None)
    assert [n is None for n in noise] == [n is None for n in old_noise]
    if noise[0] is not None:
        d = scenario.disturbance
        assert noise[0] == {"std": list(d.noise_std), "bandwidth": d.noise_bandwidth, "seed": 1}
    if noise[1] is not None:
        m = scenario.noise
        assert noise[1] == {"q_std": list(m.q_std), "V_std": list(m.V_std), "seed": 1}
    assert _digest(config) == expected


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_files_hold_only_what_differs_from_the_defaults(name: str) -> None:
    text = (files("omnictrl") / "scenarios" / f"{name}.toml").read_text(encoding="utf-8")
    scenario = load_scenario(name)
    assert text == scenario.to_toml(minimal=True, header=BUILTIN_HEADER)
    assert len(text.splitlines()) < 30
    # the full text (`omnictrl show`) loads to the same scenario
    assert Scenario.from_toml(scenario.to_toml(), name=name) == scenario


def test_minimal_text_keeps_a_model_equal_to_the_plant() -> None:
    s = load_scenario("paper", overrides=["model.m=9.0"])
    assert s.model is not None and s.model == s.plant
    text = s.to_toml(minimal=True)
    assert "[model]" in text
    assert Scenario.from_toml(text, name="paper") == s


def test_docs_scenarios_md_is_generated_from_the_schema() -> None:
    from omnictrl.scenario import docs

    committed = (Path(__file__).resolve().parents[1] / docs.DOCS_PATH).read_text(encoding="utf-8")
    assert committed == docs.render(), "run: python -m omnictrl.cli.docs"
