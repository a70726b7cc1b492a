"""The measurement front end seen from Python: its keys, refusals and counts."""

from __future__ import annotations

import pytest
from omnictrl import _core, load_scenario

SHORT = ["sim.duration=2", "faults.outlier_size=1.0", "faults.outlier_rate=0.05"]


def _info(overrides: list[str]) -> dict[str, float]:
    config = load_scenario("paper", overrides=SHORT + overrides).to_config()
    _, _, info = _core.simulate(config)
    return dict(info)


def test_off_by_default_counts_nothing() -> None:
    info = _info([])
    assert info["frontend_gated"] == 0
    assert info["frontend_longest_run"] == 0


def test_the_gate_replaces_the_spikes_and_counts_them() -> None:
    info = _info(["controller.frontend_gate=true"])
    assert info["frontend_gated"] > 0
    assert info["frontend_accepted_after_k"] == 0
    assert info["frontend_longest_run"] >= 1


def test_a_bad_bound_names_the_field() -> None:
    config = load_scenario("paper", overrides=["sim.duration=1"]).to_config()
    config["controller"]["frontend_gate"] = True
    config["controller"]["frontend_gate_periods"] = 0
    with pytest.raises(_core.ConfigError) as err:
        _core.validate(config)
    assert err.value.args[1] == "controller.frontend_gate_periods"


def test_f32_with_the_front_end_is_refused() -> None:
    config = load_scenario("paper", overrides=["sim.duration=1"]).to_config()
    config["controller"]["frontend_observer"] = True
    config["controller"]["precision"] = "f32"
    with pytest.raises(_core.ConfigError) as err:
        _core.validate(config)
    assert err.value.args[1] == "controller.precision"
