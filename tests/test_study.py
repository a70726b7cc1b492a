"""Monte Carlo studies: variation syntax, sampling, determinism, outputs and the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omnictrl import load_scenario
from omnictrl.analysis.stats import wilson_interval
from omnictrl.cli import main
from omnictrl.errors import ConfigError
from omnictrl.experiments.engine import ThreadExecutor
from omnictrl.experiments.montecarlo import (
    ENVELOPE_POINTS,
    Variation,
    monte_carlo,
    parse_variation,
    sample_scenario,
)
from omnictrl.output.files import MARKER

SHORT = ["sim.duration=1"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("plant.m=30%", Variation("plant.m", "uniform", (0.3,), True)),
        ("plant.Iv=normal:10%", Variation("plant.Iv", "normal", (0.1,), True)),
        ("initial.q=0.05", Variation("initial.q", "uniform", (0.05,), False)),
        (
            "initial.q=[0.01, 0.02, 0.03]",
            Variation("initial.q", "uniform", (0.01, 0.02, 0.03), False),
        ),
        (
            "controller.k1=uniform:[5%,5%,10%]",
            Variation("controller.k1", "uniform", (0.05, 0.05, 0.1), True),
        ),
    ],
)
def test_parse_variation(text: str, expected: Variation) -> None:
    got = parse_variation(text)
    assert got == expected
    assert parse_variation(got.describe()) == got


@pytest.mark.parametrize(
    "text",
    [
        "plant.m",
        "m=30%",
        "plant.m=abc",
        "plant.m=-1",
        "plant.m=[1,2]",
        "plant.m=[1%,2,3]",
        "plant.m=nan",
    ],
)
def test_malformed_variations_name_the_option(text: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_variation(text)
    assert err.value.field == "variation"
    assert text in str(err.value)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("plant.mass=10%", "no key 'mass' in [plant]"),
        ("gains.k1=10%", "no section [gains]"),
        ("controller.compensation=10%", "not a number or a 3-vector"),
        ("plant.m=[1,2,3]", "a scalar field takes one spread"),
    ],
)
def test_variations_must_name_a_numeric_field(text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        monte_carlo("paper", samples=1, variations=[parse_variation(text)], overrides=SHORT)


def test_uniform_relative_draws_stay_within_their_band() -> None:
    base = load_scenario("paper")
    v = parse_variation("plant.m=30%")
    rng = np.random.default_rng(0)
    draws = np.array([v.perturb(9.0, rng) for _ in range(2000)])
    assert draws.min() >= 9.0 * 0.7 and draws.max() <= 9.0 * 1.3
    assert draws.min() < 9.0 * 0.72 and draws.max() > 9.0 * 1.28  # the band is used
    assert base.plant.m == 9.0


def test_normal_draws_have_the_given_spread() -> None:
    v = parse_variation("initial.q=normal:[0.01,0.02,0.04]")
    rng = np.random.default_rng(1)
    draws = np.array([v.perturb([0.4, -0.4, 0.3], rng) for _ in range(4000)])
    np.testing.assert_allclose(draws.mean(axis=0), [0.4, -0.4, 0.3], atol=3e-3)
    np.testing.assert_allclose(draws.std(axis=0), [0.01, 0.02, 0.04], rtol=0.05)


def test_perturbing_the_plant_keeps_the_nominal_model() -> None:
    base = load_scenario("paper")
    assert base.model is None
    scenario, drawn = sample_scenario(
        base, [parse_variation("plant.m=30%")], seed=4, index=2, vary_noise_seed=False
    )
    assert scenario.model == base.plant
    assert scenario.plant.m == drawn["plant.m"] != base.plant.m
    assert "sim.seed" not in drawn and scenario.sim.seed == base.sim.seed


def test_a_sample_depends_only_on_the_seed_and_its_index() -> None:
    base = load_scenario("noisy")
    vs = [parse_variation("plant.Iv=20%"), parse_variation("initial.V=0.05")]
    a, da = sample_scenario(base, vs, seed=7, index=5)
    b, db = sample_scenario(base, vs, seed=7, index=5)
    c, dc = sample_scenario(base, vs, seed=7, index=6)
    assert a == b and da == db
    assert dc != da and a.sim.seed != c.sim.seed


def test_study_is_reproducible_and_independent_of_the_worker_count() -> None:
    vs = [parse_variation("plant.m=30%"), parse_variation("initial.q=0.05")]
    one = monte_carlo(
        "paper", samples=4, variations=vs, seed=11, executor=ThreadExecutor(1), overrides=SHORT
    )
    two = monte_carlo(
        "paper", samples=4, variations=vs, seed=11, executor=ThreadExecutor(2), overrides=SHORT
    )
    pd.testing.assert_frame_equal(one.samples(), two.samples())
    np.testing.assert_array_equal(one.envelope(), two.envelope())
    first3 = monte_carlo(
        "paper", samples=3, variations=vs, seed=11, executor=ThreadExecutor(2), overrides=SHORT
    )
    pd.testing.assert_frame_equal(first3.samples(), one.samples().iloc[:3])


def test_samples_and_summary_agree_with_direct_runs() -> None:
    from omnictrl import simulate

    vs = [parse_variation("plant.m=30%")]
    study = monte_carlo("paper", samples=3, variations=vs, seed=2, overrides=SHORT)
    frame = study.samples()
    base = load_scenario("paper", overrides=SHORT)
    for i in range(3):
        scenario, _ = sample_scenario(base, vs, seed=2, index=i)
        metrics = simulate(scenario).metrics()
        assert frame.loc[i, "rms_error_last_y"] == metrics["rms_error_last"][1]
        assert frame.loc[i, "margin_min"] == metrics["margin_min"]
    summary = study.summary()
    values = frame["control_energy"].to_numpy()
    assert summary.loc["control_energy", "mean"] == pytest.approx(values.mean())
    assert summary.loc["control_energy", "p50"] == pytest.approx(np.median(values))
    assert summary.loc["control_energy", "std"] == pytest.approx(values.std(ddof=1))
    assert study.envelope().shape == (3, ENVELOPE_POINTS, 3)
    assert study.counts()["held"] == 3


def test_invalid_and_violating_samples_are_outcomes_not_errors() -> None:
    # +-0.2 m on an initial error of 0.4 m with bound 0.5 m: some samples start
    # outside the barrier bounds (invalid); a +-90 % mass makes some leave them.
    study = monte_carlo(
        "paper",
        samples=12,
        variations=[parse_variation("initial.q=[0.2,0.2,0.0]")],
        seed=5,
        overrides=SHORT,
    )
    counts = study.counts()
    assert counts["invalid"] > 0 and counts["held"] > 0
    frame = study.samples()
    bad = frame[frame["status"] == "invalid"]
    assert bad["note"].str.startswith("initial.q").all()
    assert bad["rms_error_last_x"].isna().all()
    frac, low, high = study.held_fraction()
    assert low <= frac <= high and frac == counts["held"] / 12


def test_wilson_interval_against_the_formula() -> None:
    k, n, z = 7, 20, 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low, high = wilson_interval(k, n)
    assert low == pytest.approx(centre - half, rel=1e-9)
    assert high == pytest.approx(centre + half, rel=1e-9)


def test_cli_writes_every_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mc"
    code = main(
        [
            "montecarlo", "paper", "--samples", "3", "--seed", "1",
            "--vary", "plant.m=30%", "--vary", "plant.Iv=normal:10%",
            "--set", "sim.duration=1", "--out", str(out),
        ]
    )  # fmt: skip
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "envelope.png", "histograms.png", "report.html", "samples.csv", "scatter.png",
            "scenario.toml", "study.json", "summary.csv", "summary.md", "samples.parquet",
            MARKER,
        ]
    )  # fmt: skip
    frame = pd.read_csv(out / "samples.csv")
    assert list(frame["sample"]) == [0, 1, 2] and {"plant.m", "plant.Iv"} <= set(frame)
    study = json.loads((out / "study.json").read_text())
    assert study["variations"] == ["plant.m=uniform:30%", "plant.Iv=normal:10%"]
    assert "held 3" in capsys.readouterr().out
    # The written scenario and command reproduce the samples.
    again = tmp_path / "again"
    rerun = (
        study["command"]
        .replace("omnictrl ", "", 1)
        .replace("scenario.toml", str(out / "scenario.toml"))
    )
    assert main([*rerun.replace("DIR", str(again)).split()]) == 0
    pd.testing.assert_frame_equal(pd.read_csv(again / "samples.csv"), frame)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--vary", "plant.m=lots"], "--vary 'plant.m=lots'"),
        (["--vary", "plant.mass=1%"], "no key 'mass'"),
        (["--samples", "0"], "--samples 0: allowed range: 1..100000"),
        (["--set", "plant.m=-1"], "plant.m = -1"),
    ],
)
def test_cli_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str
) -> None:
    out = tmp_path / "mc"
    code = main(["montecarlo", "paper", "--set", "sim.duration=1", "--out", str(out), *args])
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_absolute_spread_as_large_as_the_nominal_value_is_warned_of(tmp_path, capsys) -> None:
    from omnictrl.experiments.montecarlo import spread_warnings

    base = load_scenario("paper")
    (message,) = spread_warnings(base, [parse_variation("plant.m=30")])
    assert "plant.m" in message and "absolute" in message and "plant.m=30%" in message
    assert "= 9" in message
    for fine in ("plant.m=30%", "plant.m=2", "initial.q=0.05", "plant.Iv=normal:10%"):
        assert spread_warnings(base, [parse_variation(fine)]) == [], fine
    (vector,) = spread_warnings(base, [parse_variation("initial.q=[0.01,0.01,0.5]")])
    assert "initial.q[2] = 0.3" in vector
    out = tmp_path / "mc"
    code = main(
        [
            "montecarlo",
            "paper",
            "--samples",
            "1",
            "--vary",
            "plant.m=30",
            "--set",
            "sim.duration=0.2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    err = capsys.readouterr().err
    assert "warning: --vary plant.m=uniform:30: the spread 30 is absolute" in err
