"""Controller comparison: the registry, its findings, the output files and the CLI."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from omnictrl import _core
from omnictrl.cli import main
from omnictrl.errors import ConfigError
from omnictrl.experiments.compare import (
    ComparisonResult,
    compare,
    run_controller,
)
from omnictrl.experiments.controllers import (
    CONTROLLERS,
    DEFAULT_CONTROLLERS,
    PAPER_OPTIONS,
    ControllerSpec,
    resolve_controllers,
)
from omnictrl.experiments.engine import apply_changes
from omnictrl.output.compare_report import OUTPUT_FILES, write_comparison
from omnictrl.output.files import MARKER
from omnictrl.scenario import Scenario, load_scenario

#: Torque limit (N·m per wheel) of the harsher case: below what eq. (7) survives.
HARSH_LIMIT = 0.08
HARSH = [
    f"controller.tau_min=[-{HARSH_LIMIT}, -{HARSH_LIMIT}, -{HARSH_LIMIT}]",
    f"controller.tau_max=[{HARSH_LIMIT}, {HARSH_LIMIT}, {HARSH_LIMIT}]",
]


@pytest.fixture(scope="module")
def paper() -> ComparisonResult:
    """The default controllers (all but the variants) on the full 60 s of the `paper` scenario."""
    return compare("paper")


# --------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------


def test_every_controller_tracks_paper_within_its_bounds_but_the_literal_cross_term(
    paper: ComparisonResult,
) -> None:
    assert paper.names == list(DEFAULT_CONTROLLERS)
    variants = [name for name, spec in CONTROLLERS.items() if spec.kind == "variant"]
    assert variants and set(CONTROLLERS) - set(DEFAULT_CONTROLLERS) == set(variants)
    for run in paper.runs:
        m = run.metrics
        assert m is not None and m["finite"], run.name
        if run.name == "paper-cross":
            continue
        assert run.status == "held", (run.name, run.note)
        assert m["true_violation_rows"] == 0 and m["own_constraint_held"], run.name
        assert m["sat_fraction"] == 0.0, run.name  # +-300 N m never binds
        # all settle: RMS of the last 10 s below 3 cm / 3 cm / 0.01 rad
        assert np.all(np.array(m["rms_error_last"]) < [0.03, 0.03, 0.01]), (
            run.name,
            m["rms_error_last"],
        )
    # the baselines track better than the paper's controller once settled
    ours = paper["blf-dsc"].metrics
    assert ours is not None
    for name in ("computed-torque", "sliding-mode", "cascade-pi"):
        theirs = paper[name].metrics
        assert (
            theirs is not None
            and theirs["rms_error_last_total"] < 0.2 * ours["rms_error_last_total"]
        )


def test_the_literal_cross_term_leaves_the_constraint_set_on_paper(
    paper: ComparisonResult,
) -> None:
    # When it fails is chaotic (it moves with the last bits of the arithmetic;
    # 19.93 s in this build): the note must give that time and the axis.
    run = paper["paper-cross"]
    assert run.status == "violated"
    m = run.metrics
    assert m is not None
    first = m["first_violation_t"]
    assert 0.0 < first < 60.0
    assert run.note is not None and f"t = {first:.4g} s" in run.note and "|e2_" in run.note
    assert m["tracking_error_max_abs"][0] > 10.0  # it does not come back
    assert m["control_energy"] > 1e5 * paper["blf-dsc"].metrics["control_energy"]  # type: ignore[index]


def test_ablations_that_do_not_change_paper(paper: ComparisonResult) -> None:
    ours = paper["blf-dsc"].result
    assert ours is not None
    # nothing saturates, so the auxiliary system is idle: bit for bit the same
    for name in ("no-aux", "eq21", "limited-aux"):
        other = paper[name].result
        assert other is not None and np.array_equal(other["x"], ours["x"]), name
    # the Levant differentiator chatters: 20x the torque variation of the alternatives
    tv = {r.name: r.metrics["chattering"] for r in paper.runs if r.metrics}
    assert tv["blf-dsc"] > 15.0 * tv["first-order-dsc"]
    assert tv["blf-dsc"] > 15.0 * tv["exact-derivative"]
    # without the RBF network the settled error is larger
    rms = {r.name: r.metrics["rms_error_last_total"] for r in paper.runs if r.metrics}
    assert rms["no-rbf"] > 1.5 * rms["blf-dsc"]


def test_eq21_winds_up_under_paper_tight_limits() -> None:
    # the failures happen in the first 6 s; 8 s is enough to see them
    result = compare(
        "paper-tight",
        controllers="blf-dsc,eq21,limited-aux",
        overrides=["sim.duration=8"],
    )
    assert result["blf-dsc"].status == "held"
    assert result["limited-aux"].status == "held"
    eq21 = result["eq21"]
    assert eq21.status == "bounds exceeded"  # its own (beta-shifted) errors stay inside
    assert eq21.metrics is not None and eq21.metrics["own_constraint_held"]
    assert eq21.metrics["first_true_violation_t"] == pytest.approx(4.217, abs=1e-3)
    assert eq21.note is not None and "|V - V_r|_y" in eq21.note


def test_limited_compensator_beats_eq7_under_harsher_limits() -> None:
    result = compare("paper", controllers="blf-dsc,limited-aux,no-aux", overrides=HARSH)
    eq7, limited, off = (result[n] for n in ("blf-dsc", "limited-aux", "no-aux"))
    assert eq7.status == "violated" and eq7.metrics is not None
    assert eq7.metrics["first_violation_t"] < 1.5
    assert limited.status == "held" and limited.metrics is not None
    assert limited.metrics["true_violation_rows"] == 0
    assert limited.metrics["iae_total"] < 0.1 * eq7.metrics["iae_total"]
    assert off.status == "held"


def test_limited_compensator_equals_eq7_when_saturation_is_brief() -> None:
    result = compare(
        "paper-tight", controllers="blf-dsc,limited-aux", overrides=["sim.duration=10"]
    )
    a, b = (result[n].metrics for n in ("blf-dsc", "limited-aux"))
    assert a is not None and b is not None
    assert b["iae_total"] == pytest.approx(a["iae_total"], rel=1e-3)


# --------------------------------------------------------------------------
# Configurations
# --------------------------------------------------------------------------


def _run(config: dict[str, Any]) -> np.ndarray:
    data, _columns, _info = _core.simulate(config)
    return np.asarray(data)


def _apply(spec: ControllerSpec, scenario: Scenario) -> Scenario:
    return apply_changes(scenario, spec.changes())


def test_restoring_every_ablated_block_is_the_full_controller_bit_for_bit() -> None:
    config = load_scenario("paper-tight", overrides=["sim.duration=3"]).to_config()
    reference = _run(config)
    # the core's own defaults (no option keys at all) ...
    bare = {k: dict(v) if isinstance(v, dict) else v for k, v in config.items()}
    for key in ("law", "surface", "lyapunov", "rbf"):
        del bare["controller"][key]
    assert np.array_equal(_run(bare), reference)
    # ... every block ablated at once, then restored explicitly
    base = load_scenario("paper-tight", overrides=["sim.duration=3"])
    ablated = ControllerSpec(
        "all-ablated",
        "",
        {
            "rbf": False,
            "compensation": "off",
            "surface": "first-order",
            "lyapunov": "quadratic",
            "cross_term": "paper",
        },
    )
    ablated_scenario = _apply(ablated, base)
    assert not np.array_equal(_run(ablated_scenario.to_config()), reference)
    restore = ControllerSpec(
        "restored",
        "",
        {
            "law": "blf-dsc",
            "surface": "levant",
            "lyapunov": "barrier",
            "rbf": True,
            "compensation": "eq7",
            "cross_term": "nonsingular",
        },
    )
    assert np.array_equal(_run(_apply(restore, ablated_scenario).to_config()), reference)
    assert np.array_equal(
        _run(_apply(CONTROLLERS["blf-dsc"], ablated_scenario).to_config()), reference
    )


def test_registry_is_independent_of_the_scenario_s_own_law() -> None:
    base = load_scenario("paper", overrides=["sim.duration=1"])
    other = base.with_overrides(["controller.law=sliding-mode", "controller.rbf=false"])
    a = run_controller(base, CONTROLLERS["blf-dsc"])
    b = run_controller(other, CONTROLLERS["blf-dsc"])
    assert a.result is not None and b.result is not None
    assert np.array_equal(a.result.data, b.result.data)
    # and a scenario choosing a baseline runs what the registry's baseline runs
    from omnictrl.run.simulate import simulate

    chosen = simulate(base.with_overrides(["controller.law=sliding-mode"]))
    c = run_controller(base, CONTROLLERS["sliding-mode"])
    assert c.result is not None and np.array_equal(chosen.data, c.result.data)


def test_baseline_gains_come_from_the_scenario() -> None:
    slow = compare(
        "paper",
        controllers="computed-torque",
        overrides=["sim.duration=5", "controller.ct_kp=[1, 1, 1]", "controller.ct_kd=[2, 2, 2]"],
    )
    fast = compare("paper", controllers="computed-torque", overrides=["sim.duration=5"])
    s, f = slow["computed-torque"], fast["computed-torque"]
    assert s.metrics is not None and f.metrics is not None
    assert s.metrics["iae_total"] > f.metrics["iae_total"]
    assert s.spec.effective_parameters(slow.base)["ct_kp"] == [1.0, 1.0, 1.0]


def test_a_refused_configuration_is_a_note_not_a_crash(tmp_path: Path) -> None:
    bad = ControllerSpec("bad-tau-f", "", {"surface": "first-order", "tau_f": -1.0})
    result = compare("paper", controllers=["blf-dsc", bad], overrides=["sim.duration=0.5"])
    run = result["bad-tau-f"]
    assert run.status == "invalid" and run.result is None and run.metrics is None
    assert "controller.tau_f" in run.note
    out = tmp_path / "out"
    out.mkdir()
    write_comparison(result, out)
    md = (out / "comparison.md").read_text(encoding="utf-8")
    assert "bad-tau-f — invalid: controller.tau_f" in md


def test_unknown_controllers_are_named_with_the_nearest() -> None:
    with pytest.raises(ConfigError, match=r"'slidng-mode' \(did you mean 'sliding-mode'\?\)"):
        resolve_controllers("blf-dsc,slidng-mode")
    with pytest.raises(ConfigError, match="no controller selected"):
        resolve_controllers(" , ")
    assert [s.name for s in resolve_controllers("eq21, eq21,no-rbf")] == ["eq21", "no-rbf"]
    for spec in CONTROLLERS.values():
        if spec.kind != "baseline":
            assert spec.settings["law"] == "blf-dsc"
            changed = {k for k, v in PAPER_OPTIONS.items() if spec.settings[k] != v}
            assert len(changed) <= 1, spec.name  # one block per ablation


# --------------------------------------------------------------------------
# Files and command line
# --------------------------------------------------------------------------


def test_cli_compare_writes_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    status = main(
        [
            "compare",
            "paper-tight",
            "--controllers",
            "blf-dsc,eq21,cascade-pi",
            "--set",
            "sim.duration=6",
            "--out",
            str(out),
            "--timing-runs",
            "1",
        ]
    )
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUT_FILES, MARKER])
    with (out / "comparison.csv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["controller"] for r in rows] == ["blf-dsc", "eq21", "cascade-pi"]
    assert rows[1]["status"] == "bounds exceeded" and "t = 4.217 s" in rows[1]["note"]
    for key in (
        "iae_total",
        "ise_total",
        "itae_total",
        "rms_error_last_x",
        "tracking_error_max_abs_theta",
    ):
        assert float(rows[0][key]) > 0.0
    assert float(rows[0]["us_per_step"]) > 0.0
    md = (out / "comparison.md").read_text(encoding="utf-8")
    assert "| blf-dsc | held |" in md and "eq21 — bounds exceeded" in md
    page = (out / "report.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == 3 and "<script" not in page
    assert "cascade_kp_pose = [0.5, 0.5, 0.5]" in page
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--controllers", "blf-dsc,slidng-mode"], "did you mean 'sliding-mode'"),
        (["--set", "controller.law=pid"], "controller.law"),
        (["--timing-runs", "0"], "--timing-runs"),
    ],
)
def test_cli_compare_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "nested" / "cmp"
    status = main(["compare", "paper", "--out", str(out), *args])
    assert status == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_cli_compare_refuses_a_non_empty_directory(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("x", encoding="utf-8")
    args = ["compare", "paper", "-c", "blf-dsc", "--set", "sim.duration=0.2", "--out"]
    assert main([*args, str(tmp_path)]) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    # not even with --force: the folder holds a file omnictrl did not write
    assert main([*args, str(tmp_path), "--force", "--timing-runs", "1"]) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_non_finite_and_own_violation_notes_give_time_and_cause() -> None:
    from omnictrl.analysis.metrics import compute
    from omnictrl.experiments.engine import classify
    from omnictrl.run.simulate import SimResult

    run = run_controller(
        load_scenario("paper", overrides=["sim.duration=0.1"]), CONTROLLERS["blf-dsc"]
    )
    assert run.result is not None and run.status == "held"
    data = np.array(run.result.data)
    data[50:, run.result.columns.index("vy")] = np.nan
    broken = SimResult(
        data=data, columns=run.result.columns, params=run.result.params, name="x", info={}
    )
    status, note = classify(broken, compute(broken))
    assert status == "non-finite"
    assert note is not None and "t = 0.05 s" in note and "vy" in note
    data = np.array(run.result.data)
    data[30:, run.result.columns.index("constraint_ok")] = 0.0
    data[30:, run.result.columns.index("margin2_x")] = -0.1
    left = SimResult(
        data=data, columns=run.result.columns, params=run.result.params, name="x", info={}
    )
    status, note = classify(left, compute(left))
    assert status == "violated"
    assert note is not None and "t = 0.03 s" in note and "e2_x" in note
