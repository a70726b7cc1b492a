"""The feasibility check along moving bounds (docs/funnels.md): the bound rate
the gains must follow, and the implied state bounds over the largest set."""

from __future__ import annotations

import numpy as np
import pytest
from omnictrl import _native
from omnictrl.scenario import load_scenario
from omnictrl.scenario.feasibility import feasibility, feasibility_report

SHORT = ["sim.duration=5"]


def _rate_warnings(overrides: list[str]) -> list[str]:
    return [
        w
        for w in feasibility(load_scenario("paper", overrides=SHORT + overrides))
        if w.startswith("bound rate")
    ]


def test_constant_and_shrinking_bounds_need_nothing_of_the_gains() -> None:
    assert _rate_warnings([]) == []
    shrinking = ["controller.b1_shape='exponential'", "controller.b1_final=[0.45, 0.45, 0.45]"]
    assert _rate_warnings([*shrinking, "controller.b1_rate=0.1"]) == []


def test_a_bound_that_opens_faster_than_k_over_2_is_named_with_its_time() -> None:
    # b1 from 0.5 to 2 at 0.1 1/s: b'/b = 0.1 * 1.5 / 0.5 = 0.3 1/s at t = 0 (the
    # largest), against k1 = 0.5 < 2 * 0.3.
    opening = [
        "controller.b1_shape='exponential'",
        "controller.b1_final=[2, 2, 2]",
        "controller.b1_rate=0.1",
    ]
    (warning,) = _rate_warnings(opening)
    assert "controller.b1_shape" in warning and "at t = 0 s" in warning
    assert "b1'/b1 = 0.3 1/s" in warning and "k1[0] = 0.5" in warning
    assert _rate_warnings([*opening, "controller.k1=[0.7, 0.7, 0.7]"]) == []


def test_the_implied_state_bounds_take_the_largest_set_along_the_run() -> None:
    paper = feasibility_report(load_scenario("paper", overrides=SHORT))
    wide = [
        "controller.b1_shape='exponential'",
        "controller.b1_final=[1, 1, 1]",
        "controller.b1_rate=1",
    ]
    report = feasibility_report(load_scenario("paper", overrides=SHORT + wide))
    s = load_scenario("paper", overrides=SHORT + wide)
    t = np.linspace(0.0, 5.0, 101)
    b1 = _native.call("nominal_bounds", s.to_config(), t)["b1"]
    assert b1[-1, 0] == pytest.approx(1.0 - 0.5 * np.exp(-5.0))  # (F5)
    grown = np.max(b1, axis=0) - 0.5
    assert np.asarray(report.y1) - np.asarray(paper.y1) == pytest.approx(grown, rel=1e-3)
