"""`run` and `compare` decide on the same facts: the true errors beside the shifted ones."""

from __future__ import annotations

import pytest
from omnictrl import simulate
from omnictrl.analysis.claims import STATUSES, check_claims, outcome
from omnictrl.experiments.compare import compare

EQ21 = ["sim.duration=8", "controller.compensation=eq21"]


def test_eq21_on_paper_tight_fails_the_true_error_claim_and_compare_agrees() -> None:
    result = simulate("paper-tight", overrides=EQ21)
    metrics = result.metrics()
    claims = {c.name: c for c in check_claims(result, metrics)}
    # the barrier's own, beta-shifted errors stay inside ...
    assert claims["e1_bound"].passed and claims["e2_bound"].passed
    # ... while the robot leaves the bounds: the report must say so
    assert not (claims["q_bound"].passed and claims["v_bound"].passed)
    assert metrics["true_bounds_held"] is False
    assert outcome(metrics) == "bounds exceeded"
    cmp = compare("paper-tight", controllers="eq21", overrides=["sim.duration=8"])
    assert cmp["eq21"].status == outcome(metrics)


@pytest.mark.parametrize("scenario", ["paper", "noisy"])
def test_a_run_that_holds_passes_every_bound_claim(scenario: str) -> None:
    result = simulate(scenario, overrides=["sim.duration=5"])
    metrics = result.metrics()
    claims = {c.name: c for c in check_claims(result, metrics)}
    for name in ("e1_bound", "e2_bound", "q_bound", "v_bound", "torque_limits"):
        assert claims[name].passed, (name, claims[name].detail)
    assert outcome(metrics) == "held" and "held" in STATUSES
