"""The metrics streamed in the core equal those computed from the full log.

``omnictrl._core.simulate_metrics`` runs a configuration without a log and
returns the dictionary of :func:`omnictrl.analysis.metrics.compute`; every key
of it is compared with ``compute`` of the logged run of the same scenario:
floats to 1e-12 relative (absolute near zero), booleans, ints and ``None``
exactly. The studies (Monte Carlo, sweep, the controllers of a comparison)
give the same tables on the streamed path as on the logged one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import pytest
from omnictrl.analysis.metrics import compute
from omnictrl.errors import ConfigError
from omnictrl.experiments import engine
from omnictrl.experiments.controllers import CONTROLLERS
from omnictrl.experiments.engine import ThreadExecutor, Variant, apply_changes, evaluate
from omnictrl.experiments.montecarlo import monte_carlo
from omnictrl.experiments.sweep import parse_grid_axis, sweep
from omnictrl.experiments.variations import parse_variation
from omnictrl.run.simulate import metrics_in_core, run_in_core
from omnictrl.scenario import Scenario, load_scenario

#: Relative tolerance of every float metric.
RTOL = 1e-12
#: Absolute tolerance for values near zero.
ATOL = 1e-15


def _assert_same(
    reference: Mapping[str, Any], streamed: Mapping[str, Any], rtol: float = RTOL
) -> float:
    """Assert that two metrics dicts agree key by key (to ``rtol`` relative); return the worst
    relative difference."""
    assert list(streamed) == list(reference)
    worst = 0.0
    for key, expected in reference.items():
        got = streamed[key]
        pairs: Sequence[tuple[Any, Any]]
        if isinstance(expected, list):
            assert isinstance(got, list) and len(got) == len(expected), key
            pairs = list(zip(expected, got, strict=True))
        else:
            pairs = [(expected, got)]
        for a, b in pairs:
            assert type(a) is type(b), (key, a, b)
            if isinstance(a, float):
                diff = abs(a - b)
                assert diff <= max(rtol * abs(a), ATOL), (key, a, b)
                if diff:
                    worst = max(worst, diff / abs(a))
            else:
                assert a == b, (key, a, b)
    return worst


def _both(scenario: Scenario, **kwargs: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    result, _ = run_in_core(scenario)
    streamed, envelope, _ = metrics_in_core(scenario, **kwargs)
    assert envelope is None
    with np.errstate(over="ignore", invalid="ignore"):  # the diverging run squares 1e308
        reference = compute(result, **kwargs)
    return reference, streamed


@pytest.mark.parametrize("name", ["paper", "paper-tight", "mismatch", "noisy"])
def test_the_scenarios_stream_the_metrics_of_their_log(name: str) -> None:
    scenario = load_scenario(name)
    assert scenario.sim.duration == 60.0
    reference, streamed = _both(scenario)
    assert _assert_same(reference, streamed) < RTOL
    assert reference["constraint_held"] and reference["rms_window_s"] == pytest.approx(10.0)


@pytest.mark.parametrize(
    ("name", "overrides", "status"),
    [
        ("paper-tight", ["controller.compensation=eq21"], "bounds exceeded"),
        ("paper", ["controller.precision=f32"], "held"),
        ("paper", ["disturbance.bias=[1e308, 1e308, 1e308]", "sim.duration=1"], "non-finite"),
    ],
)
def test_runs_that_fail_stream_the_same_metrics(
    name: str, overrides: list[str], status: str
) -> None:
    from omnictrl.analysis.claims import outcome

    reference, streamed = _both(load_scenario(name, overrides=overrides))
    _assert_same(reference, streamed)
    assert outcome(reference) == outcome(streamed) == status


def test_the_non_finite_run_reports_none_as_compute_does() -> None:
    overrides = ["disturbance.bias=[1e308, 1e308, 1e308]", "sim.duration=1"]
    reference, streamed = _both(load_scenario("paper", overrides=overrides))
    _assert_same(reference, streamed)
    assert streamed["first_invalid_t"] == pytest.approx(1e-3)
    assert streamed["finite"] is False and streamed["iae_total"] is None


def test_the_papers_literal_cross_term_is_violated_and_streams_the_same() -> None:
    from omnictrl.analysis.claims import outcome

    base = load_scenario("paper")
    scenario = apply_changes(base, CONTROLLERS["paper-cross"].changes())
    reference, streamed = _both(scenario)
    _assert_same(reference, streamed)
    assert outcome(streamed) == "violated"
    assert streamed["own_violation_rows"] > 0


@pytest.mark.parametrize("window", [0.25, 1.0, 2.5, 1e-4, 3.0, math.inf])
def test_every_window_matches_rms_tail(window: float) -> None:
    # The window's edge on a row (1.0, 2.5), between rows (0.25 of a 2 s run
    # at dt = 1 ms sits on one; 1e-4 holds a single row) and longer than the run.
    scenario = load_scenario("paper", overrides=["sim.duration=2"])
    reference, streamed = _both(scenario, rms_window=window)
    _assert_same(reference, streamed)


def test_a_window_that_is_not_positive_is_refused() -> None:
    scenario = load_scenario("paper", overrides=["sim.duration=0.1"])
    with pytest.raises(ValueError, match="rms_window"):
        metrics_in_core(scenario, rms_window=0.0)


def test_a_refused_config_is_the_same_config_error() -> None:
    scenario = load_scenario("paper", overrides=["sim.duration=0.1"])
    config = scenario.to_config()
    config["controller"]["k1"] = [0.0, 1.0, 1.0]
    from omnictrl._native import load_core

    core = load_core()
    with pytest.raises(core.ConfigError) as logged:
        core.simulate(config)
    with pytest.raises(core.ConfigError) as streamed:
        core.simulate_metrics(config)
    assert streamed.value.args == logged.value.args


def test_the_envelope_is_numpy_interp_of_the_log() -> None:
    scenario = load_scenario("noisy", overrides=["sim.duration=3"])
    result, _ = run_in_core(scenario)
    err = np.abs(result.vec("q") - result.vec("q_ref"))
    grids = [
        np.linspace(0.0, 3.0, 200),
        np.array([-1.0, 0.0, 0.0, 1e-4, 0.0015, 2.9995, 3.0, 5.0]),
        np.array([]),
    ]
    for grid in grids:
        expected = np.stack([np.interp(grid, result.t, err[:, i]) for i in range(3)], axis=1)
        metrics, envelope, _ = metrics_in_core(scenario, t_grid=grid)
        assert envelope is not None and envelope.shape == (grid.size, 3)
        np.testing.assert_array_equal(envelope, expected)
        _assert_same(compute(result), metrics)
    with pytest.raises(ValueError, match="t_grid"):
        metrics_in_core(scenario, t_grid=np.array([1.0, 0.5]))


# ----------------------------------------------------------------------------
# the studies: the same tables as on the logged path
# ----------------------------------------------------------------------------


def _assert_tables_equal(streamed: pd.DataFrame, logged: pd.DataFrame) -> None:
    assert list(streamed.columns) == list(logged.columns)
    for column in logged.columns:
        a, b = logged[column], streamed[column]
        if pd.api.types.is_float_dtype(a):
            np.testing.assert_allclose(b, a, rtol=RTOL, atol=ATOL, err_msg=column)
        else:
            assert list(b) == list(a), column


def test_monte_carlo_tables_and_envelopes_are_unchanged(monkeypatch: pytest.MonkeyPatch) -> None:
    # Each run streamed alone (the lanes are tested in test_lanes.py).
    monkeypatch.setattr(engine, "_lanes_apply", lambda options: False)
    kwargs: dict[str, Any] = {
        "samples": 6,
        "variations": [parse_variation(v) for v in ("plant.m=30%", "initial.q=0.05")],
        "seed": 3,
        "overrides": ["sim.duration=3"],
        "executor": ThreadExecutor(2),
    }
    streamed = monte_carlo("paper-tight", **kwargs)
    monkeypatch.setattr(engine, "_streamable", lambda t_grid: False)
    logged = monte_carlo("paper-tight", **kwargs)
    _assert_tables_equal(streamed.results.table(timing=False), logged.results.table(timing=False))
    np.testing.assert_array_equal(streamed.envelope(), logged.envelope())
    assert streamed.counts() == logged.counts()


def test_sweep_tables_are_unchanged_with_invalid_and_failing_points(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(engine, "_lanes_apply", lambda options: False)
    grid = [
        parse_grid_axis('controller.compensation=["eq7", "eq21"]'),
        parse_grid_axis("controller.k1=[1.0, 0.0]"),
    ]
    streamed = sweep("paper-tight", grid=grid, executor=ThreadExecutor(2))
    monkeypatch.setattr(engine, "_streamable", lambda t_grid: False)
    logged = sweep("paper-tight", grid=grid, executor=ThreadExecutor(2))
    table = streamed.table()
    assert list(table["status"]) == ["held", "invalid", "bounds exceeded", "invalid"]
    assert "beyond the bounds" in table["note"][2]
    _assert_tables_equal(streamed.results.table(timing=False), logged.results.table(timing=False))


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_each_controller_of_a_comparison_streams_its_outcome(name: str) -> None:
    # A comparison keeps its trajectories (logged path); the same variant
    # without them streams the same status, note and metrics.
    base = load_scenario("paper", overrides=["sim.duration=60"])
    variant = Variant(name, CONTROLLERS[name].changes())
    scenario = apply_changes(base, variant.changes) if variant.changes else base
    kept = evaluate(scenario, variant=variant, keep_result=True)
    streamed = evaluate(scenario, variant=variant)
    assert kept.result is not None and streamed.result is None
    assert (streamed.status, streamed.note, streamed.n_steps) == (
        kept.status,
        kept.note,
        kept.n_steps,
    )
    if kept.metrics is None:
        assert streamed.metrics is None
    else:
        assert streamed.metrics is not None
        _assert_same(kept.metrics, streamed.metrics)
    if name == "paper-cross":
        assert streamed.status == "violated" and "left its constraint set" in streamed.note


def test_a_bad_window_is_the_same_error_outcome() -> None:
    scenario = load_scenario("paper", overrides=["sim.duration=0.1"])
    notes = []
    for keep in (True, False):
        out = evaluate(scenario, variant=Variant("x"), keep_result=keep, rms_window=-1.0)
        notes.append(f"{out.status}: {out.note}")
    assert notes[0] == notes[1] == "error: ValueError: rms_window must be > 0 s, got -1.0"


def test_a_variant_the_core_refuses_is_the_same_invalid_outcome(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Scenario validation passes; the core refuses the initial state.
    scenario = load_scenario("paper", overrides=["sim.duration=0.1"])
    config = scenario.to_config()
    config["initial"]["V"] = [5.0, 0.0, 0.0]
    monkeypatch.setattr(Scenario, "to_config", lambda self: config)
    streamed = evaluate(scenario)
    logged = evaluate(scenario, stream=False)
    assert (streamed.status, streamed.note) == (logged.status, logged.note)
    assert streamed.status == "invalid" and "initial.V" in streamed.note
    with pytest.raises(ConfigError):
        metrics_in_core(scenario)
