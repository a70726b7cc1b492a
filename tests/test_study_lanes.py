"""A study's runs as one config and per-run values (``experiments.lanes``).

The samples of a Monte Carlo study go to the core as the base's
configuration and the drawn values of the varied fields
(``_core.simulate_batch_overrides``), without a scenario each; these tests
check that this gives the tables, envelopes, statuses and notes of the
per-scenario path, that the array check of a field flags what the schema
refuses, and the binding's entry point on its own.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from omnictrl import ConfigError
from omnictrl.analysis.stats import wilson_interval
from omnictrl.experiments import engine, lanes
from omnictrl.experiments.engine import ThreadExecutor, Variant, apply_changes, run_variants
from omnictrl.experiments.montecarlo import (
    StudyResult,
    monte_carlo,
    parse_variation,
    pin_model,
    sample_variant,
    sample_variants,
)
from omnictrl.scenario import load_scenario

core = pytest.importorskip("omnictrl._core")


def _same_study(a: StudyResult, b: StudyResult) -> None:
    sa, sb = a.samples(), b.samples()
    assert list(sa.columns) == list(sb.columns)
    pd.testing.assert_frame_equal(sa, sb, check_exact=True)
    pd.testing.assert_frame_equal(a.summary(), b.summary(), check_exact=True)
    np.testing.assert_array_equal(a.envelope(), b.envelope())
    for x, y in zip(a.results.outcomes, b.results.outcomes, strict=True):
        assert (x.status, x.note, x.metrics, x.n_steps) == (y.status, y.note, y.metrics, y.n_steps)
        assert dict(x.variant.changes) == dict(y.variant.changes)


@pytest.mark.parametrize(
    ("name", "variations", "overrides"),
    [
        # a mass below zero (the schema), initial errors outside the bounds (the core),
        # runs that leave their constraint set, a nominal model off the plant
        (
            "paper",
            ["plant.m=150%", "initial.q=[0.3,0.3,0.3]", "model.Iw=normal:40%"],
            ["sim.duration=2"],
        ),
        ("paper-tight", ["plant.m=40%", "initial.V=normal:0.2"], ["sim.duration=3"]),
        ("noisy", ["plant.Iv=20%"], ["sim.duration=1"]),  # the noise seed per run
    ],
)
def test_per_run_values_give_the_per_scenario_outcomes(
    monkeypatch: pytest.MonkeyPatch, name: str, variations: list[str], overrides: list[str]
) -> None:
    kw = {"samples": 24, "seed": 4, "overrides": overrides, "executor": ThreadExecutor(2)}
    fast = monte_carlo(name, variations, **kw)
    monkeypatch.setattr(engine, "plan_lanes", lambda base, fields: None)
    slow = monte_carlo(name, variations, **kw)
    _same_study(fast, slow)
    assert fast.n == 24


def test_a_study_of_invalid_samples_records_them_with_the_schemas_words() -> None:
    study = monte_carlo(
        "paper", ["plant.m=300%", "initial.q=[0.4,0.4,0.4]"], samples=16, seed=2,
        overrides=["sim.duration=0.5"],
    )  # fmt: skip
    notes = [o.note for o in study.results.outcomes if o.status == "invalid"]
    assert any(n.startswith("plant.m: plant.m = -") for n in notes)
    assert any(n.startswith("initial.q: initial.q[") for n in notes)
    for o in study.results.outcomes:
        if o.status == "invalid":
            with pytest.raises(ConfigError) as caught:
                apply_changes(pin_model(study.base), o.variant.changes)
            exc = caught.value
            assert o.note == f"{exc.field}: {exc.message}"


def test_identical_samples_are_run_once_but_recorded_each(monkeypatch) -> None:
    calls: list[int] = []
    real = core.simulate_batch_overrides

    def counting(config, runs, overrides, **kw):
        calls.append(runs)
        return real(config, runs, overrides, **kw)

    monkeypatch.setattr(core, "simulate_batch_overrides", counting)
    study = monte_carlo(
        "paper", samples=10, seed=1, overrides=["sim.duration=0.5"], executor=ThreadExecutor(1)
    )
    assert sum(calls) == len(calls)  # one run per call: every sample is the same
    first = study.results.outcomes[0]
    for o in study.results.outcomes[1:]:
        assert o.metrics == first.metrics and o.metrics is not first.metrics
        np.testing.assert_array_equal(o.envelope, first.envelope)


def test_samples_drawn_together_are_those_drawn_one_by_one() -> None:
    base = pin_model(load_scenario("paper"))
    vs = [parse_variation(v) for v in ("plant.m=normal:30%", "initial.q=[0.01,0,0.02]")]
    together = sample_variants(base, vs, seed=9, indices=[3, 0, 7])
    alone = [sample_variant(base, vs, seed=9, index=i) for i in (3, 0, 7)]
    assert together == alone
    rng = np.random.default_rng([9, 3])  # the documented draw of sample 3
    m = base.plant.m + 0.3 * base.plant.m * rng.standard_normal(1)[0]
    assert together[0].changes["plant.m"] == m
    assert isinstance(together[0].changes["sim.seed"], int)


def test_the_plan_takes_fields_set_alone_in_the_config() -> None:
    base = load_scenario("paper")  # no [model]: the plant's values are the model's too
    plan = lanes.plan_lanes(
        base, ["plant.m", "initial.q", "sim.seed", "controller.k1", "reference.omega"]
    )
    assert plan is not None
    assert plan.fields["plant.m"].paths == (("plant", "m"), ("model", "m"))
    assert plan.fields["initial.q"].paths == (("initial", "q"),)
    assert plan.fields["sim.seed"].paths == ()  # no noise: the seed changes nothing
    assert "controller.k1" not in plan.fields and "reference.omega" not in plan.fields
    noisy = lanes.plan_lanes(load_scenario("noisy"), ["sim.seed"])
    assert noisy is not None and len(noisy.fields["sim.seed"].paths) >= 1
    quadratic = base.with_values({"controller.lyapunov": "quadratic"})
    assert "initial.q" not in lanes.plan_lanes(quadratic, ["initial.q"]).fields
    assert plan.takes({"plant.m": 9.0, "initial.q": (0.0, 0.0, 0.1)})
    assert not plan.takes({"plant.m": 9})  # an integer: the schema decides
    assert not plan.takes({"controller.k1": (1.0, 1.0, 1.0)})


@pytest.mark.parametrize("value", [-1.0, 0.0, 5e-324, math.nan, math.inf, -math.inf, 9.5])
def test_the_array_check_flags_what_the_schema_refuses(value: float) -> None:
    base = pin_model(load_scenario("paper"))
    plan = lanes.plan_lanes(base, ["plant.m"])
    assert plan is not None
    field = plan.fields["plant.m"]
    allowed = bool(field.allowed(field.array([value]))[0])
    try:
        apply_changes(base, {"plant.m": value})
    except ConfigError as exc:
        assert not allowed, exc
    else:
        assert allowed


def test_variants_of_other_fields_keep_the_per_scenario_path() -> None:
    base = apply_changes(load_scenario("paper"), {"sim.duration": 0.5})
    variants = [
        Variant("a", {"plant.m": 9.0}),
        Variant("b", {"controller.k1": (0.0, 1.0, 1.0)}),  # invalid: k1 > 0
        Variant("c", {"plant.m": -9.0}),
        Variant("d", {}),
    ]
    out = run_variants(base, variants, executor=ThreadExecutor(1))
    assert [o.status for o in out.outcomes] == ["held", "invalid", "invalid", "held"]
    assert out.outcomes[2].note.startswith("plant.m: plant.m = -9")


def test_the_binding_builds_and_checks_each_run() -> None:
    base = pin_model(load_scenario("paper").with_values({"sim.duration": 0.2}))
    config = base.to_config()
    masses = np.array([9.0, -1.0, 11.0])
    grid = np.linspace(0.0, 0.2, 5)
    metrics, envelope, width, refused = core.simulate_batch_overrides(
        config, 3, [(["plant", "m"], masses)], t_grid=grid
    )
    assert width >= 1 and refused[0] is None and refused[2] is None
    assert isinstance(refused[1], core.ConfigError) and refused[1].args[1] == "plant.m"
    assert metrics[1] is None and np.isnan(envelope[1]).all()
    alone, env, _ = core.simulate_batch(
        [base.with_values({"plant.m": m}).to_config() for m in (9.0, 11.0)], t_grid=grid
    )
    assert [metrics[0], metrics[2]] == alone
    np.testing.assert_array_equal(envelope[[0, 2]], env)
    rows = np.array([[0.01, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.0, 0.0]])
    metrics, _, _, refused = core.simulate_batch_overrides(config, 3, [(["initial", "q"], rows)])
    assert refused == [None, None, None] and metrics[0] != metrics[1]
    with pytest.raises(ValueError, match="3 rows"):
        core.simulate_batch_overrides(config, 3, [(["plant", "m"], masses[:2])])
    with pytest.raises(ValueError, match='no "nothing" in the config'):
        core.simulate_batch_overrides(config, 3, [(["nothing", "m"], masses)])


@pytest.mark.parametrize(("k", "n"), [(0, 1), (1, 1), (7, 20), (999, 1000), (1000, 1000)])
def test_the_wilson_interval_is_scipys(k: int, n: int) -> None:
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.9, method="wilson")
    low, high = wilson_interval(k, n, level=0.9)
    assert low == pytest.approx(ci.low, rel=1e-12, abs=1e-15)
    assert high == pytest.approx(ci.high, rel=1e-12, abs=1e-15)
    with pytest.raises(ValueError):
        wilson_interval(n + 1, n)
