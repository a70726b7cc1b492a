"""Robust tuning: parameter syntax, scoring, the search, the front, resume, outputs and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from omnictrl import load_scenario
from omnictrl.analysis.stats import wilson_interval
from omnictrl.cli import main
from omnictrl.errors import ConfigError
from omnictrl.experiments.engine import ThreadExecutor, evaluate
from omnictrl.experiments.results import Outcome, Variant, flat_metrics
from omnictrl.experiments.tuning import (
    Objective,
    TuneParam,
    parse_objective,
    parse_param,
    plan_tune,
    tune,
)
from omnictrl.experiments.tuning.result import pareto_mask
from omnictrl.experiments.tuning.scoring import score_trial
from omnictrl.experiments.tuning.spec import CMAES_PENALTY, trial_changes
from omnictrl.output.files import MARKER
from omnictrl.output.tune_report import write_tune

pytest.importorskip("optuna")

#: Long enough for the last-10 s RMS to see the gains, short enough for a test.
SHORT = ["sim.duration=12"]
GAINS = ["controller.k1=0.2:4", "controller.k2=0.05:40"]
ROBUST = ["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"]


@pytest.fixture(scope="module")
def small_study():
    """A seeded study of paper-tight: 14 trials on 3 robust samples."""
    return tune(
        "paper-tight",
        params=GAINS,
        robust=ROBUST,
        robust_samples=3,
        trials=14,
        seed=5,
        overrides=SHORT,
    )


# ----------------------------------------------------------------------------
# syntax
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("controller.k1=0.1:10", [TuneParam("controller.k1", 0.1, 10.0, True)]),
        ("controller.k1=1:5", [TuneParam("controller.k1", 1.0, 5.0, False)]),
        ("controller.k1=0.1:10:linear", [TuneParam("controller.k1", 0.1, 10.0, False)]),
        ("controller.k1=1:5:log", [TuneParam("controller.k1", 1.0, 5.0, True)]),
        ("controller.b1[theta]=0.2:0.6", [TuneParam("controller.b1", 0.2, 0.6, False, 2)]),
        ("controller.b1[1]=0.2:0.6", [TuneParam("controller.b1", 0.2, 0.6, False, 1)]),
        (
            "controller.k2[*]=1:50",
            [TuneParam("controller.k2", 1.0, 50.0, True, i) for i in range(3)],
        ),
    ],
)
def test_parse_param(text: str, expected: list[TuneParam]) -> None:
    got = parse_param(text)
    assert got == expected
    for p in got:  # what describe writes reads back
        assert parse_param(p.describe()) == [p]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("controller.k1=5:1", "LO < HI"),
        ("controller.k1=1:1", "LO < HI"),
        ("controller.k1=a:b", "not two numbers"),
        ("controller.k1=1:inf", "finite"),
        ("controller.k1=0:1:log", "LO > 0"),
        ("controller.k1=1:2:cubic", "log, linear"),
        ("controller.k1[3]=1:2", "component"),
        ("controller.k1", "expected FIELD=LO:HI"),
        ("k1=1:2", "expected FIELD=LO:HI"),
        ("controller.k1=1", "LO:HI"),
    ],
)
def test_parse_param_errors(text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match="param") as info:
        parse_param(text)
    assert info.value.field == "param"
    assert needle in str(info.value)


def test_parse_objective() -> None:
    assert parse_objective("rms_error_last_total") == Objective("rms_error_last_total")
    assert parse_objective("margin_min:max") == Objective("margin_min", "maximize")
    assert parse_objective("chattering:min").direction == "minimize"
    for bad in ("", "rms:up", "a b", "x:max:min"):
        with pytest.raises(ConfigError) as info:
            parse_objective(bad)
        assert info.value.field == "objective"


def test_trial_changes_broadcast_and_components() -> None:
    base = load_scenario("paper")
    params = [*parse_param("controller.k1=0.1:10"), *parse_param("controller.b1[2]=0.2:0.6")]
    changes = trial_changes(params, {"controller.k1": 2.0, "controller.b1[2]": 0.3}, base)
    assert changes == {"controller.k1": (2.0, 2.0, 2.0), "controller.b1": (0.5, 0.5, 0.3)}


# ----------------------------------------------------------------------------
# scoring
# ----------------------------------------------------------------------------


def _outcome(status: str, rms: float) -> Outcome:
    metrics = {"rms_error_last_total": rms, "tau_peak": 1.0, "margin_min": 0.1}
    return Outcome(Variant(f"run {rms}"), status, metrics=metrics if status != "invalid" else None)


def test_score_every_run_must_hold() -> None:
    obj = [Objective("rms_error_last_total")]
    held = [_outcome("held", v) for v in (1.0, 2.0, 3.0)]
    score = score_trial(_outcome("held", 9.0), held, objectives=obj, aggregate="mean")
    assert score.feasible and score.violation == 0.0
    assert score.objectives == (2.0,)  # the mean over the robust samples, not the nominal
    worst = score_trial(_outcome("held", 9.0), held, objectives=obj, aggregate="max")
    assert worst.objectives == (3.0,)
    one_bad = [*held[:2], _outcome("violated", 0.5)]
    score = score_trial(_outcome("held", 9.0), one_bad, objectives=obj, aggregate="mean")
    assert not score.feasible and score.violation == 1.0
    nominal_bad = score_trial(_outcome("invalid", 0.0), held, objectives=obj, aggregate="mean")
    assert not nominal_bad.feasible  # the nominal run counts too
    nothing = score_trial(
        _outcome("invalid", 0.0), [_outcome("invalid", 0.0)], objectives=obj, aggregate="mean"
    )
    assert nothing.objectives == (math.inf,) and not nothing.feasible


def test_score_hold_rate_uses_the_wilson_lower_bound() -> None:
    obj = [Objective("rms_error_last_total")]
    runs = [_outcome("held", 1.0)] * 18 + [_outcome("bounds exceeded", 1.0)] * 2
    low = wilson_interval(18, 20)[0]
    ok = score_trial(runs[0], runs, objectives=obj, aggregate="mean", hold_rate=low - 1e-9)
    no = score_trial(runs[0], runs, objectives=obj, aggregate="mean", hold_rate=low + 1e-9)
    assert ok.feasible and not no.feasible
    assert no.hold_low == pytest.approx(low)
    assert no.violation == pytest.approx(1e-9)


def test_pareto_mask() -> None:
    values = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [1.0, 5.0]])
    assert pareto_mask(values, ["minimize", "minimize"]).tolist() == [
        True,
        True,
        False,
        True,
        True,
    ]
    assert pareto_mask(values, ["maximize", "maximize"]).tolist() == [
        True,
        False,
        True,
        True,
        True,
    ]
    assert pareto_mask(values, ["minimize", "maximize"]).tolist() == [
        True,
        False,
        False,
        False,
        True,
    ]


# ----------------------------------------------------------------------------
# checks before anything runs
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field", "needle"),
    [
        ({"objectives": ["rms_error_last"]}, "objective", "did you mean"),
        ({"objectives": ["nope"]}, "objective", "not a metric"),
        ({"params": ["controller.compensation=0:1"]}, "param", "not a number or a 3-vector"),
        ({"params": ["controller.k9=0:1"]}, "controller.k9", "k9"),
        ({"params": ["plant.m[0]=1:2"]}, "param", "not a 3-vector"),
        ({"params": ["controller.k1=-1:2"]}, "param", "low end is not allowed"),
        ({"params": []}, "param", "at least one"),
        ({"params": [*GAINS, "controller.k1[0]=1:2"]}, "param", "whole and per component"),
        ({"robust": ["controller.k1=10%"]}, "robust", "also tuned"),
        ({"robust": ["plant.m=abc"]}, "robust", "not a number"),
        ({"trials": 0}, "trials", "1..100000"),
        ({"robust_samples": -1}, "robust_samples", "0.."),
        ({"hold_rate": 0.9}, "hold_rate", "needs robust samples"),
        ({"hold_rate": 1.5, "robust": ROBUST}, "hold_rate", "(0, 1]"),
        ({"sampler": "grid"}, "sampler", "allowed values"),
        ({"sampler": "cmaes", "objectives": ["iae_total", "chattering"]}, "sampler", "one"),
        ({"aggregate": "median"}, "aggregate", "allowed values"),
    ],
)
def test_plan_refuses_bad_input(kwargs: dict, field: str, needle: str) -> None:
    options = {"params": GAINS, "overrides": SHORT} | kwargs
    with pytest.raises(ConfigError) as info:
        plan_tune("paper-tight", **options)
    assert info.value.field == field
    assert needle in str(info.value)


def test_a_range_reaching_outside_the_barrier_set_is_not_an_error() -> None:
    # high k1 puts the initial velocity error outside the barrier set: a trial outcome
    plan = plan_tune("paper-tight", params=["controller.k1=0.1:20"], overrides=SHORT)
    assert plan.trials == 50


# ----------------------------------------------------------------------------
# the search
# ----------------------------------------------------------------------------


def test_tuning_beats_the_paper_gains_with_the_bounds_held(small_study) -> None:
    frame = small_study.to_pandas()
    assert len(frame) == 14
    given = next(r for r in small_study.references if r["kind"] == "base")
    assert given["feasible"]
    best = small_study.best()
    assert best["feasible"] and best["held"] == best["n"] == 3
    assert best["rms_error_last_total"] < 0.5 * given["rms_error_last_total"]
    # the paper's gains (the scenario as given) and the baselines ran on the same samples
    labels = [r["label"] for r in small_study.references]
    assert labels == ["as given", "computed-torque", "sliding-mode", "cascade-pi"]


def test_infeasible_trials_never_reach_the_front(small_study) -> None:
    study = tune(
        "paper-tight",
        params=["controller.k1=0.2:12", "controller.k2=0.05:40"],
        trials=16,
        seed=2,
        sampler="random",
        references=False,
        overrides=SHORT,
    )
    frame = study.to_pandas()
    assert (~frame["feasible"]).any(), "the range reaches infeasible gains"
    assert frame["feasible"].any()
    front = study.front()
    assert front["feasible"].all()
    assert set(front["trial"]) <= set(frame.loc[frame["feasible"], "trial"])
    infeasible = frame[~frame["feasible"]]
    assert infeasible["note"].str.contains("barrier|held|violated|exceeded").all()


def test_same_seed_same_study_on_any_number_of_threads() -> None:
    def run(workers: int) -> pd.DataFrame:
        return tune(
            "paper-tight",
            params=GAINS,
            robust=ROBUST,
            robust_samples=2,
            trials=5,
            seed=9,
            references=False,
            executor=ThreadExecutor(workers),
            overrides=["sim.duration=3"],
        ).to_pandas()

    pd.testing.assert_frame_equal(run(1), run(2))


def test_every_trial_sees_the_same_samples() -> None:
    plan = plan_tune(
        "paper-tight", params=GAINS, robust=ROBUST, robust_samples=4, seed=3, overrides=SHORT
    )
    again = plan_tune(
        "paper-tight", params=GAINS, robust=ROBUST, robust_samples=4, seed=3, overrides=SHORT
    )
    assert plan.samples == again.samples
    assert len({json.dumps(dict(s.changes), default=str) for s in plan.samples}) == 4


def test_cmaes_tells_infeasible_trials_a_value_behind_every_feasible_one() -> None:
    study = tune(
        "paper-tight",
        params=["controller.k1=0.2:12", "controller.k2=0.05:40"],
        trials=10,
        seed=4,
        sampler="cmaes",
        references=False,
        overrides=["sim.duration=3"],
    )
    for t in study.study.trials:
        feasible = t.user_attrs["feasible"]
        assert (t.values[0] >= CMAES_PENALTY) == (not feasible)


def test_a_pareto_scenario_reproduces_its_trial_bit_for_bit(small_study, tmp_path) -> None:
    write_tune(small_study, tmp_path)
    pareto = pd.read_csv(tmp_path / "pareto.csv")
    assert len(pareto) >= 1 and pareto["feasible"].all()
    for k, row in pareto.iterrows():
        trial = small_study.study.trials[int(row["trial"])]
        nominal = trial.user_attrs["nominal"]
        scenario = load_scenario(tmp_path / row["file"])
        got = flat_metrics(evaluate(scenario, stream=False).metrics)
        for key, value in nominal.items():
            assert got[key] == value or (math.isnan(got[key]) and math.isnan(value)), key
        # and `omnictrl run` on the file, as a user would
        out = tmp_path / f"run{k}"
        assert main(["run", str(tmp_path / row["file"]), "--log", "none", "--out", str(out)]) == 0
        written = flat_metrics(json.loads((out / "metrics.json").read_text()))
        for key, value in nominal.items():
            same = written[key] == value or (math.isnan(written[key]) and math.isnan(value))
            assert same, (key, written[key], value)


def test_resume_adds_trials_without_repeating_any(tmp_path) -> None:
    journal = tmp_path / "study.journal"
    options = {
        "params": GAINS,
        "trials": 4,
        "seed": 1,
        "references": False,
        "overrides": ["sim.duration=2"],
    }
    first = tune("paper-tight", journal=journal, **options).to_pandas()
    more = tune("paper-tight", journal=journal, resume=True, **(options | {"trials": 7}))
    frame = more.to_pandas()
    assert list(frame["trial"]) == list(range(7))
    pd.testing.assert_frame_equal(
        frame.iloc[:4].drop(columns="pareto"), first.drop(columns="pareto")
    )
    points = {
        tuple(round(v, 12) for v in r) for r in frame[[p.split("=")[0] for p in GAINS]].to_numpy()
    }
    assert len(points) == 7
    with pytest.raises(ConfigError) as info:
        tune("paper-tight", journal=journal, resume=True, **(options | {"seed": 2}))
    assert info.value.field == "resume" and "seed" in str(info.value)


# ----------------------------------------------------------------------------
# outputs and the command line
# ----------------------------------------------------------------------------


def test_write_gives_every_file(small_study, tmp_path) -> None:
    names = write_tune(small_study, tmp_path)
    for name in (
        "trials.csv",
        "trials.parquet",
        "pareto.csv",
        "pareto",
        "references.csv",
        "comparison.csv",
        "summary.md",
        "tune.json",
        "scenario.toml",
        "front.png",
        "convergence.png",
        "importance.png",
        "report.html",
    ):
        assert name in names
    trials = pd.read_csv(tmp_path / "trials.csv")
    for column in ("trial", "controller.k1", "controller.k2", "rms_error_last_total"):
        assert column in trials
    for column in ("feasible", "hold_rate", "hold_rate_low", "pareto", "note"):
        assert column in trials
    html = (tmp_path / "report.html").read_text()
    assert "Pareto front" in html and "sliding-mode" in html
    assert "'" not in html.split("<body", 1)[1].split("<footer", 1)[0].replace("&#x27;", "")
    definition = json.loads((tmp_path / "tune.json").read_text())
    assert definition["trials"] == 14 and definition["seed"] == 5


def test_cli_tune_writes_and_resumes(tmp_path, capsys) -> None:
    out = tmp_path / "t"
    args = [
        "tune",
        "paper-tight",
        "--set",
        "sim.duration=2",
        "--param",
        "controller.k1=0.2:4",
        "--param",
        "controller.k2=0.05:40",
        "--objective",
        "rms_error_last_total",
        "--objective",
        "chattering",
        "--no-references",
        "--seed",
        "3",
        "--out",
        str(out),
    ]
    assert main([*args, "--trials", "4"]) == 0
    assert (out / "study.journal").is_file() and (out / "report.html").is_file()
    marker = json.loads((out / MARKER).read_text())
    assert "study.journal" in marker["files"] and "pareto.csv" in marker["files"]
    assert main([*args, "--trials", "6", "--resume"]) == 0
    assert len(pd.read_csv(out / "trials.csv")) == 6
    assert "6 trials of paper-tight" in capsys.readouterr().out
    # without --resume an existing study is not replaced
    assert main([*args, "--trials", "6"]) == 1
    assert "not empty" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "flag"),
    [
        (["--param", "controller.k1=4:1"], "--param"),
        (["--param", "controller.k1=1:4", "--objective", "rms_bogus"], "--objective"),
        (["--param", "controller.compensation=0:1"], "--param"),
        (["--param", "controller.k1=1:4", "--trials", "0"], "--trials"),
        (["--param", "controller.k1=1:4", "--robust", "plant.m=x"], "--robust"),
        (["--param", "controller.k1=1:4", "--resume"], "--resume"),
    ],
)
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, extra, flag) -> None:
    out = tmp_path / "t"
    code = main(["tune", "paper-tight", "--set", "sim.duration=2", *extra, "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert flag in err, err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_the_api_is_omnictrl_tune_and_importing_omnictrl_does_not_import_optuna() -> None:
    import subprocess
    import sys

    import omnictrl

    assert omnictrl.tune is tune
    code = (
        "import sys, omnictrl; assert 'optuna' not in sys.modules; "
        "omnictrl.tune; assert 'optuna' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_start_points_are_tried_first_and_checked(tmp_path, capsys) -> None:
    points = [
        {"controller.k1": 1.5, "controller.k2": 20.0},
        {"controller.k1": 0.3, "controller.k2": 0.1},
    ]
    study = tune(
        "paper-tight",
        params=GAINS,
        trials=4,
        seed=1,
        start=points,
        references=False,
        overrides=["sim.duration=2"],
    )
    frame = study.to_pandas()
    assert frame.loc[0, "controller.k1"] == 1.5 and frame.loc[0, "controller.k2"] == 20.0
    assert frame.loc[1, "controller.k1"] == 0.3
    for bad, needle in (
        ([{"controller.k1": 1.0}], "no value of controller.k2"),
        ([{"controller.k1": 9.0, "controller.k2": 1.0}], "allowed range: 0.2..4"),
        ([{"controller.k1": "x", "controller.k2": 1.0}], "not a number"),
    ):
        with pytest.raises(ConfigError, match=needle) as info:
            plan_tune("paper-tight", params=GAINS, start=bad, overrides=SHORT)
        assert info.value.field == "start"
    # from the command line: a CSV file, e.g. an earlier study's table
    csv = tmp_path / "start.csv"
    frame.iloc[:2].to_csv(csv, index=False)
    out = tmp_path / "t"
    code = main(
        [
            "tune",
            "paper-tight",
            "--set",
            "sim.duration=2",
            *(arg for g in GAINS for arg in ("--param", g)),
            "--start",
            str(csv),
            "--trials",
            "3",
            "--no-references",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    again = pd.read_csv(out / "trials.csv")
    assert again.loc[0, "controller.k1"] == 1.5
    code = main(
        [
            "tune",
            "paper-tight",
            "--param",
            GAINS[0],
            "--start",
            str(tmp_path / "nope.csv"),
            "--out",
            str(tmp_path / "u"),
        ]
    )
    assert code == 2 and "--start" in capsys.readouterr().err


def test_a_finished_study_reopens_from_its_folder(tmp_path) -> None:
    from omnictrl.experiments.tuning import load_tune

    out = tmp_path / "t"
    args = ["tune", "paper-tight", "--set", "sim.duration=2", "--param", GAINS[0]]
    assert main([*args, "--param", GAINS[1], "--trials", "4", "--out", str(out)]) == 0
    again = load_tune(out)
    written = pd.read_csv(out / "trials.csv")
    pd.testing.assert_frame_equal(
        again.to_pandas().drop(columns="note"), written.drop(columns="note"), check_dtype=False
    )
    assert again.to_pandas()["note"].tolist() == ["" if pd.isna(n) else n for n in written["note"]]
    labels = pd.read_csv(out / "references.csv")["label"].tolist()
    assert [r["label"] for r in again.references] == labels
    assert again.best()["trial"] == pd.read_csv(out / "pareto.csv")["trial"].iloc[0]
    with pytest.raises(ConfigError) as info:
        load_tune(tmp_path / "nothing")
    assert info.value.field == "folder"
    assert not (tmp_path / "nothing").exists()


def test_ctrl_c_keeps_the_trials_so_far_and_resume_goes_on(tmp_path, capsys, monkeypatch) -> None:
    import contextlib

    import omnictrl.cli.tune as tune_cli

    @contextlib.contextmanager
    def interrupting_bar(description: str, total: int):
        def update(done: int, of: int, note: str = "") -> None:
            if done >= 2:
                raise KeyboardInterrupt

        yield update

    out = tmp_path / "t"
    args = ["tune", "paper-tight", "--set", "sim.duration=1", "--param", GAINS[0]]
    args += ["--batch", "1", "--no-references", "--out", str(out)]
    monkeypatch.setattr(tune_cli, "progress_bar", interrupting_bar)
    assert main([*args, "--trials", "5"]) == 130
    err = capsys.readouterr().err
    assert "interrupted; the trials so far are kept in" in err and "--resume" in err
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "study.journal"]
    monkeypatch.undo()
    assert main([*args, "--trials", "5", "--resume"]) == 0
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials["trial"]) == [0, 1, 2, 3, 4]
    assert trials["controller.k1"].nunique() == 5


def test_hold_rate_feasibility_end_to_end() -> None:
    study = tune(
        "paper-tight",
        params=["controller.k1=0.2:12", "controller.k2=0.05:40"],
        robust=ROBUST,
        robust_samples=4,
        hold_rate=0.3,
        trials=8,
        seed=6,
        sampler="random",
        references=False,
        overrides=["sim.duration=2"],
    )
    frame = study.to_pandas()
    assert (frame["feasible"] == (frame["hold_rate_low"] >= 0.3)).all()
    for _, row in frame.iterrows():
        assert row["hold_rate_low"] == pytest.approx(wilson_interval(int(row["held"]), 4)[0])
    assert study.definition.hold_rate == 0.3
    assert "--hold-rate 0.3" in study.definition.command(8)


def test_without_optuna_the_command_says_what_to_install_and_writes_nothing(
    tmp_path, capsys, monkeypatch
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "optuna", None)  # an import of it now fails
    out = tmp_path / "t"
    code = main(["tune", "paper-tight", "--param", GAINS[0], "--out", str(out)])
    assert code == 1
    assert "tuning needs Optuna: pip install 'omnictrl[studies]'" in capsys.readouterr().err
    assert not out.exists()
