"""Many runs in lockstep on the core's SIMD lanes give each run's own figures.

``omnictrl._core.simulate_batch`` runs the paper's law for many
configurations at once (one per lane); every run's metrics and error
envelope must agree with what the run streams alone, and with what
:func:`omnictrl.analysis.metrics.compute` gives of its log, to 1e-12
relative on these 3 s runs (the lanes' sin, cos and exp differ from the
scalar path's by under one ulp). The studies use it through the executors'
batches; their tables agree with the runs made one by one to 1e-9.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from omnictrl._native import load_core
from omnictrl.analysis.metrics import compute
from omnictrl.experiments import engine
from omnictrl.experiments.engine import ThreadExecutor, Variant, apply_changes, run_variants
from omnictrl.experiments.faults import fault_study
from omnictrl.experiments.montecarlo import monte_carlo
from omnictrl.experiments.sweep import parse_grid_axis, sweep
from omnictrl.experiments.variations import parse_variation
from omnictrl.run.simulate import metrics_in_core, metrics_in_lanes, run_in_core
from omnictrl.scenario import load_scenario
from omnictrl.scenario.faults import FAULT_KINDS
from test_streamed_metrics import _assert_same


def _variants(name: str, n: int) -> list:
    base = load_scenario(name)
    base = apply_changes(base, {"sim.duration": 3.0})
    changes = [
        {
            "plant.m": 9.0 * (0.8 + 0.05 * i),
            "plant.Iv": 11.0 * (1.2 - 0.04 * i),
            "initial.q": [0.4 - 0.02 * i, -0.4, 0.3],
        }
        for i in range(n)
    ]
    return [apply_changes(base, c) for c in changes]


ROBOTS = ["omni4", "mecanum4", "omni4-wheel-fault"]
#: How far a lane may drift from its run alone: the vector kernels' ulp of
#: difference reaches the metrics through the optimal allocation's active
#: set (a wheel held one period apart) more than through the paper's clip.
ROBOT_RTOL = 1e-9


@pytest.mark.parametrize("name", ["paper", "mismatch", "noisy", "paper-tight", *ROBOTS])
@pytest.mark.parametrize("isa", ["auto", "avx2", "scalar"])
def test_every_lane_has_the_figures_of_its_run_alone(name: str, isa: str) -> None:
    scenarios = _variants(name, 5)
    grid = np.linspace(0.0, 3.0, 31)
    try:
        metrics, envelope, _, width = metrics_in_lanes(scenarios, t_grid=grid, isa=isa)
    except ValueError as exc:  # a CPU without AVX2
        pytest.skip(str(exc))
    assert width >= 1 and envelope is not None and envelope.shape == (5, 31, 3)
    rtol = ROBOT_RTOL if name in ROBOTS and isa != "scalar" else 1e-12
    for i, scenario in enumerate(scenarios):
        alone, env_alone, _ = metrics_in_core(scenario, t_grid=grid)
        _assert_same(alone, metrics[i], rtol)
        np.testing.assert_allclose(envelope[i], env_alone, rtol=rtol, atol=1e-15)
        _assert_same(compute(run_in_core(scenario)[0]), metrics[i], rtol)


@pytest.mark.parametrize("name", ROBOTS)
def test_four_wheels_the_optimal_allocation_and_a_failing_wheel_share_lanes(name: str) -> None:
    scenarios = _variants(name, 4)
    try:
        _, _, _, width = metrics_in_lanes(scenarios, isa="avx2")
    except ValueError as exc:  # a CPU without AVX2
        pytest.skip(str(exc))
    assert width == 4


def test_robots_of_other_wheel_counts_run_in_batches_of_their_own() -> None:
    mixed = [*_variants("paper", 2), *_variants("omni4", 2)]
    metrics, _, _, _ = metrics_in_lanes(mixed)
    for scenario, m in zip(mixed, metrics, strict=True):
        _assert_same(metrics_in_core(scenario)[0], m, ROBOT_RTOL)


def test_runs_that_cannot_share_lanes_run_alone() -> None:
    scenarios = _variants("paper", 3)
    other = apply_changes(
        scenarios[0], {"controller.surface": "first-order", "controller.tau_f": 0.05}
    )
    base = apply_changes(scenarios[0], {"controller.law": "computed-torque"})
    mixed = [scenarios[0], other, base, scenarios[1]]
    metrics, _, _, width = metrics_in_lanes(mixed)
    for scenario, m in zip(mixed, metrics, strict=True):
        _assert_same(metrics_in_core(scenario)[0], m)
    assert width >= 1


def test_a_bad_instruction_set_is_refused_by_name() -> None:
    core = load_core()
    assert core is not None
    with pytest.raises(ValueError, match="isa"):
        metrics_in_lanes(_variants("paper", 1), isa="sse9")


class _OneByOne:
    """An executor that ignores batches: each run alone, in order."""

    def map(self, fn, items, *, progress=None, batch=None):
        return [fn(item) for item in items]


def test_a_monte_carlo_gives_the_same_table_in_batches_and_alone() -> None:
    base = apply_changes(load_scenario("paper"), {"sim.duration": 2.0})
    spread = [parse_variation("plant.m=20%"), parse_variation("plant.Iv=20%")]
    batched = monte_carlo(
        base, samples=12, variations=spread, seed=3, executor=ThreadExecutor(workers=2)
    )
    alone = monte_carlo(base, samples=12, variations=spread, seed=3, executor=_OneByOne())
    a = batched.samples().drop(columns=["wall_s"], errors="ignore")
    b = alone.samples().drop(columns=["wall_s"], errors="ignore")
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            np.testing.assert_allclose(a[col], b[col], rtol=1e-9, atol=1e-15, err_msg=col)
        else:
            assert a[col].equals(b[col]), col
    np.testing.assert_allclose(batched.envelope(), alone.envelope(), rtol=1e-9, atol=1e-15)
    variants = [Variant("v", {"plant.m": m}) for m in (8.0, 9.5)]
    out = run_variants(base, variants, executor=ThreadExecutor(workers=1))
    assert [o.status for o in out.outcomes] == ["held", "held"]


def test_a_sweep_on_lanes_keeps_its_statuses_notes_and_figures(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Invalid points, a point that leaves the bounds, runs on lanes and alone.
    grid = [
        parse_grid_axis('controller.compensation=["eq7", "eq21"]'),
        parse_grid_axis("controller.k1=[1.0, 0.0]"),
    ]
    on_lanes = sweep("paper-tight", grid=grid, executor=ThreadExecutor(2))
    monkeypatch.setattr(engine, "_streamable", lambda t_grid: False)
    logged = sweep("paper-tight", grid=grid, executor=ThreadExecutor(2))
    a = on_lanes.results.table(timing=False)
    b = logged.results.table(timing=False)
    assert list(a["status"]) == ["held", "invalid", "bounds exceeded", "invalid"]
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            np.testing.assert_allclose(a[col], b[col], rtol=1e-9, atol=1e-15, err_msg=col)
        else:
            assert list(a[col]) == list(b[col]), col


@pytest.mark.parametrize("name", ["paper", "mismatch", "noisy", "paper-tight"])
def test_sixty_seconds_of_every_lane_agree_with_the_scalar_simulator(name: str) -> None:
    """Pose and torque of every row, K = 5 runs of the scenario (its own and
    four spread ones), within 1e-9 of each run's logged scalar simulation."""
    base = load_scenario(name)
    scenarios = [base] + [
        apply_changes(base, {"plant.m": base.plant.m * (0.9 + 0.05 * i)}) for i in range(4)
    ]
    core = load_core()
    assert core is not None
    configs = [s.to_config() for s in scenarios]
    trace, width = core.simulate_batch_trace(configs)
    assert trace.shape == (5, base.n_steps + 1, 6) and width >= 1
    for i, scenario in enumerate(scenarios):
        result, _ = run_in_core(scenario)
        tau = result.vec("tau")
        np.testing.assert_allclose(trace[i, :, :3], result.vec("q"), rtol=0, atol=1e-9)
        np.testing.assert_allclose(trace[i, :, 3:], tau, rtol=0, atol=1e-9)


def test_the_trace_refuses_what_cannot_run_on_lanes() -> None:
    core = load_core()
    assert core is not None
    base = apply_changes(load_scenario("paper"), {"sim.duration": 0.1})
    other = apply_changes(base, {"controller.law": "computed-torque"})
    with pytest.raises(ValueError, match=r"configs\[1\]"):
        core.simulate_batch_trace([base.to_config(), other.to_config()])
    longer = apply_changes(base, {"sim.duration": 0.2})
    with pytest.raises(ValueError, match=r"configs\[1\]\.sim"):
        core.simulate_batch_trace([base.to_config(), longer.to_config()])


#: One size of every fault the lanes take, large enough to act in a short run.
LANE_FAULTS = {
    "delay": (30,),
    "missed": (0.9,),
    "jitter": (9e-4,),
    "encoders": (1024,),
    "dropout": (0.99,),
    "outliers": (0.45,),
    "bias": (0.2,),
    "stuck": (1.0,),
    "torque_limit": (3e-4,),
    "payload": (27.0,),
    "pulse": (30.0,),
    "reference_jump": (0.45,),
    "wheel": (0.2,),
}


def test_a_fault_study_gives_the_same_cells_on_lanes_and_alone() -> None:
    """Each cell's runs (the same fault, different seeds) share lanes; the
    study's table is the one of its runs made one by one."""
    args = {"controllers": ["blf-dsc"], "samples": 5, "overrides": ["sim.duration=3"], "start": 1.0}
    batched = fault_study("paper", LANE_FAULTS, executor=ThreadExecutor(workers=2), **args)
    alone = fault_study("paper", LANE_FAULTS, executor=_OneByOne(), **args)
    a, b = batched.runs(), alone.runs()
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            np.testing.assert_allclose(a[col], b[col], rtol=1e-9, atol=1e-12, err_msg=col)
        else:
            assert a[col].equals(b[col]), col


@pytest.mark.parametrize("kind", list(LANE_FAULTS))
def test_the_runs_of_a_fault_cell_share_lanes(kind: str) -> None:
    base = load_scenario("paper", overrides=["sim.duration=2"])
    changes = FAULT_KINDS[kind].changes(LANE_FAULTS[kind][0], start=0.5, duration=math.inf)
    scenarios = [apply_changes(base, {**changes, "sim.seed": 11 + i}) for i in range(5)]
    _, _, _, plain = metrics_in_lanes(_variants("paper", 5))
    metrics, _, _, width = metrics_in_lanes(scenarios)
    assert width == plain
    for scenario, m in zip(scenarios, metrics, strict=True):
        _assert_same(metrics_in_core(scenario)[0], m)
