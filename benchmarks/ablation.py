"""Regenerate the ablation study: ``docs/ablation.md`` and ``docs/img/ablation_*.png``.

Runs every controller of :data:`omnictrl.experiments.compare.CONTROLLERS` (the paper's
controller, its ablations, the magnitude-limited compensator and three
baselines) on the built-in scenarios ``paper``, ``paper-tight``,
``mismatch`` and ``noisy``, on ``paper`` with wheel torques limited to
±0.08 N·m and (with the ``mujoco`` extra) on ``paper`` run on the MuJoCo
robot, plus two small sweeps: the torque limit for the three
compensators and the regularisation of the paper's cross term. It then
writes the document: one table per case, the failure notes, the figures and
one paragraph per finding.

Each finding is text with the numbers filled in from the runs, and each
states a premise that is checked: when a change of the code makes a premise
false, the script stops with the finding's name instead of writing a
document that no longer matches its tables.

Usage::

    python benchmarks/ablation.py                  # rewrite docs/ablation.md and the figures
    python benchmarks/ablation.py --out /tmp/abl   # write ablation.md and img/ elsewhere
    python benchmarks/ablation.py --timing-runs 1  # faster, noisier compute times

About 70 s on two cores (30 s without MuJoCo).
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MPLBACKEND", "Agg")

import omnictrl
from omnictrl.experiments.compare import ComparisonResult, ControllerRun, compare
from omnictrl.experiments.controllers import CONTROLLERS, PAPER_CROSS_EPS, ControllerSpec
from omnictrl.output.compare_figures import plot_errors, plot_torques
from omnictrl.output.compare_report import comparison_markdown

ROOT = Path(__file__).resolve().parents[1]

#: The built-in scenarios of the study, in table order.
SCENARIOS: tuple[str, ...] = ("paper", "paper-tight", "mismatch", "noisy")
#: The `paper` case on the MuJoCo robot (run when the mujoco extra is installed).
MUJOCO_CASE = "paper on the MuJoCo robot"
#: Wheel torque limit of the harsher case, N·m (paper-tight has ±1).
HARSH_LIMIT = 0.08
#: Torque limits of the compensator sweep, N·m.
SWEEP_LIMITS: tuple[float, ...] = (1.0, 0.5, 0.2, 0.1, 0.09, 0.08, 0.07, 0.06)
#: The compensators of the sweep.
SWEEP_CONTROLLERS: tuple[str, ...] = ("blf-dsc", "limited-aux", "no-aux", "eq21")
#: Regularisations of the paper's cross term in the cross-term sweep.
CROSS_EPS: tuple[float, ...] = (PAPER_CROSS_EPS, 1e-9, 1e-6)
#: Largest size of a written figure, bytes (the PNGs are committed).
MAX_PNG_BYTES = 100_000


def limits(value: float) -> list[str]:
    """``--set`` overrides for symmetric wheel torque limits of ``value`` N·m."""
    return [
        f"controller.tau_min=[-{value}, -{value}, -{value}]",
        f"controller.tau_max=[{value}, {value}, {value}]",
    ]


def harsh_name() -> str:
    """Display name of the harsher case."""
    return f"paper, ±{HARSH_LIMIT:g} N·m"


# --------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Study:
    """Every run of the study.

    Attributes
    ----------
    cases : dict of str to ComparisonResult
        Case name (a scenario, or :func:`harsh_name`) -> every controller.
    sweep : dict of float to ComparisonResult
        Torque limit (N·m) -> :data:`SWEEP_CONTROLLERS` on ``paper``.
    cross : dict of str to ComparisonResult
        Scenario -> the paper's cross term at each of :data:`CROSS_EPS`.
    seconds : float
        Wall time of all runs, s.
    """

    cases: dict[str, ComparisonResult]
    sweep: dict[float, ComparisonResult]
    cross: dict[str, ComparisonResult]
    seconds: float


def cross_specs() -> list[ControllerSpec]:
    """The ``paper-cross`` ablation at each regularisation of :data:`CROSS_EPS`."""
    base = CONTROLLERS["paper-cross"]
    return [
        ControllerSpec(
            name=f"cross_eps = {eps:g}",
            description=base.description,
            settings={**base.settings, "cross_eps": eps},
            kind=base.kind,
        )
        for eps in CROSS_EPS
    ]


def run_study(*, timing_runs: int, log: Callable[[str], None]) -> Study:
    """Run every case and sweep of the study.

    Parameters
    ----------
    timing_runs : int
        Simulate calls per controller in the main cases (the fastest gives
        the compute time); the sweeps run once.
    log : callable
        Receives one progress line per case.

    Returns
    -------
    Study
    """
    start = time.perf_counter()
    cases: dict[str, ComparisonResult] = {}
    for name in SCENARIOS:
        log(f"case {name}")
        cases[name] = compare(name, timing_runs=timing_runs)
    log(f"case {harsh_name()}")
    cases[harsh_name()] = compare(
        "paper", overrides=limits(HARSH_LIMIT), name=harsh_name(), timing_runs=timing_runs
    )
    from omnictrl.mujoco import MujocoPlant, mujoco_available

    if mujoco_available():
        log(f"case {MUJOCO_CASE}")
        cases[MUJOCO_CASE] = compare("paper", name=MUJOCO_CASE, plant=MujocoPlant())
    sweep: dict[float, ComparisonResult] = {}
    for value in SWEEP_LIMITS:
        log(f"sweep tau limit {value:g} N·m")
        sweep[value] = compare("paper", controllers=SWEEP_CONTROLLERS, overrides=limits(value))
    cross: dict[str, ComparisonResult] = {}
    for name in SCENARIOS:
        log(f"cross term on {name}")
        cross[name] = compare(name, controllers=cross_specs())
    return Study(cases=cases, sweep=sweep, cross=cross, seconds=time.perf_counter() - start)


# --------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------


class FindingChangedError(RuntimeError):
    """A premise of a finding no longer holds: the text must be revised."""


def require(condition: bool, finding: str, what: str) -> None:
    """Stop with :class:`FindingChangedError` unless ``condition``."""
    if not condition:
        raise FindingChangedError(f"finding {finding!r}: {what} no longer holds; revise its text")


def g(value: Any, digits: int = 3) -> str:
    """A number in ``digits`` significant figures."""
    return f"{float(value):.{digits}g}"


def metric(run: ControllerRun, key: str) -> Any:
    """One metric of a run (the run must have a trajectory)."""
    assert run.metrics is not None, run.name
    return run.metrics[key]


def triple(values: Sequence[float], digits: int = 3) -> str:
    """``a / b / c``."""
    return " / ".join(g(v, digits) for v in values)


def finding_cross_term(s: Study) -> str:
    name = "cross term"
    paper, tight = s.cases["paper"], s.cases["paper-tight"]
    pc = paper["paper-cross"]
    require(pc.status == "violated", name, "paper-cross fails on paper")
    others = [r for r in paper.runs if r.name != "paper-cross"]
    require(all(r.status == "held" for r in others), name, "the others are ok on paper")
    require(
        all(s.cases[n]["blf-dsc"].status == "held" for n in SCENARIOS),
        name,
        "the non-singular form is ok on every scenario",
    )
    failing = {
        eps: [n for n in SCENARIOS if s.cross[n][f"cross_eps = {eps:g}"].failed]
        for eps in CROSS_EPS
    }
    counts = "; ".join(
        f"`cross_eps = {eps:g}`: {', '.join(f'`{n}`' for n in names) or 'none'}"
        for eps, names in failing.items()
    )
    pt = tight["paper-cross"]
    tight_text = (
        f"and at t = {g(metric(pt, 'first_violation_t'), 4)} s on `paper-tight`"
        if pt.status == "violated"
        else f"and ends `{pt.status}` on `paper-tight`"
    )
    return (
        f"**The paper's literal cross term leaves the constraint set; the non-singular "
        f"form does not.** "
        f"With the literal `(lambda1 / lambda2) S e2` regularised by only "
        f"`cross_eps = {PAPER_CROSS_EPS:g}` (`paper-cross`), the controller leaves "
        f"its constraint set at t = {g(metric(pc, 'first_violation_t'), 4)} s on "
        f"`paper` {tight_text}; on `paper` its position error then reaches "
        f"{triple(metric(pc, 'tracking_error_max_abs'))} (m, m, rad) and its control energy is "
        f"{g(metric(pc, 'control_energy'))} N²m²s against "
        f"{g(metric(paper['blf-dsc'], 'control_energy'))} for the paper's controller. "
        f"Every other controller stays inside the bounds on `paper`, and the non-singular "
        f"form on all four scenarios. Where the literal form fails is chaotic: it fails "
        f"when a sample of some e2_i lands close enough to zero, so the time, and whether a "
        f"given run fails at all, move with the regularisation and with the last bits of the "
        f"arithmetic (reordering the rounding of the integrator once moved the failure on "
        f"`paper` by more than 20 s). Scenarios that fail, by regularisation: {counts}. "
        f"`tests/test_closed_loop.py` therefore asserts it on an ensemble of initial poses."
    )


def finding_auxiliary(s: Study) -> str:
    name = "auxiliary system"
    paper, tight = s.cases["paper"], s.cases["paper-tight"]
    same = all(
        paper[n].result is not None
        and paper["blf-dsc"].result is not None
        and (paper[n].result.data == paper["blf-dsc"].result.data).all()  # type: ignore[union-attr]
        for n in ("no-aux", "eq21", "limited-aux")
    )
    require(same and metric(paper["blf-dsc"], "sat_fraction") == 0.0, name, "idle on paper")
    eq21 = tight["eq21"]
    require(eq21.status == "bounds exceeded", name, "eq21 exceeds the bounds on paper-tight")
    iae = {n: metric(tight[n], "iae_total") for n in ("blf-dsc", "no-aux", "limited-aux")}
    spread = max(iae.values()) / min(iae.values()) - 1.0
    require(spread < 1e-3, name, "eq7, off and limited agree on paper-tight")
    ours = tight["blf-dsc"].result
    assert ours is not None
    saturated = ours.vec("sat").max(axis=1) >= 0.5
    last_sat = float(ours.t[saturated].max())
    return (
        f"**With ±300 N·m nothing saturates and the auxiliary system is idle; with ±1 N·m "
        f"eq. (21) keeps the wheels saturated and the errors cross their bounds.** On "
        f"`paper` no wheel saturates and `no-aux`, `eq21` and "
        f"`limited-aux` give the paper's controller's trajectory bit for bit. On "
        f"`paper-tight` (±1 N·m) the paper's controller saturates "
        f"{g(100 * metric(tight['blf-dsc'], 'sat_fraction'))} % of the time, all before "
        f"t = {g(last_sat)} s, and eq. (7), no compensation and the limited compensator agree "
        f"to {g(100 * spread, 2)} % in IAE ({g(iae['blf-dsc'], 4)}). With eq. (21) the "
        f"wheels saturate {g(100 * metric(eq21, 'sat_fraction'))} % of the time and the "
        f"true errors cross their bounds at t = "
        f"{g(metric(eq21, 'first_true_violation_t'), 4)} s "
        f"({g(metric(eq21, 'true_violation_time_s'), 4)} s outside in all) while the "
        f"controller's own errors e1 = q − q_r − β1 and e2 stay inside."
    )


def finding_compensator(s: Study) -> str:
    name = "limited compensator"
    harsh = s.cases[harsh_name()]
    eq7, lim, off = harsh["blf-dsc"], harsh["limited-aux"], harsh["no-aux"]
    require(eq7.status == "violated" and lim.status == "held", name, "limited beats eq7")
    fails = {
        n: [v for v in SWEEP_LIMITS if s.sweep[v][n].failed] for n in ("blf-dsc", "limited-aux")
    }
    eq7_edge = max(fails["blf-dsc"], default=None)
    lim_edge = max(fails["limited-aux"], default=None)
    require(
        eq7_edge is not None and (lim_edge is None or lim_edge < eq7_edge),
        name,
        "eq7 fails at a larger limit than the limited compensator",
    )
    ok_lim = min(v for v in SWEEP_LIMITS if not s.sweep[v]["limited-aux"].failed)
    beta2 = {}
    for run in (eq7, lim):
        assert run.result is not None
        beta2[run.name] = float(abs(run.result.vec("beta2")).max())
    box = lim.spec.effective_parameters(harsh.base)["beta2_max"]
    require(beta2["limited-aux"] < min(box), name, "the beta2 box does not bind")
    require(beta2["blf-dsc"] > 100 * max(box), name, "beta2 grows under eq. (7)")
    rel = abs(metric(lim, "iae_total") / metric(off, "iae_total") - 1.0)
    others = [
        r.name
        for r in harsh.runs
        if r.name not in ("blf-dsc", "limited-aux", "no-aux") and r.status == "held"
    ]
    return (
        f"**The magnitude-limited compensator survives torque limits where eq. (7) does "
        f"not.** On `paper` with ±{HARSH_LIMIT:g} N·m the paper's controller (eq. 7) "
        f"leaves its constraint set at t = {g(metric(eq7, 'first_violation_t'), 3)} s "
        f"(IAE {g(metric(eq7, 'iae_total'), 4)}, max error "
        f"{triple(metric(eq7, 'tracking_error_max_abs'))}), while `limited-aux` "
        f"(|dtau| ≤ {g(lim.spec.effective_parameters(harsh.base)['dtau_max'][0])} N·m, "
        f"|β2| ≤ {g(lim.spec.effective_parameters(harsh.base)['beta2_max'][0])}) "
        f"stays inside its bounds with IAE {g(metric(lim, 'iae_total'), 4)} and max "
        f"error {triple(metric(lim, 'tracking_error_max_abs'))}. In the sweep below eq. (7) fails "
        f"from ±{g(eq7_edge)} N·m down, the limited compensator holds down to "
        f"±{g(ok_lim)} N·m. The largest |β2| is {g(beta2['blf-dsc'])} with eq. (7) and "
        f"{g(beta2['limited-aux'])} with the limited compensator, whose box "
        f"(±{g(max(box))}) is never reached: the clip of dtau alone keeps β small. "
        f"It gains nothing over switching the compensation off: "
        f"`no-aux` differs from it by {g(100 * rel, 2)} % in IAE here, and on "
        f"`paper-tight` all three agree. Of the other controllers "
        f"{', '.join(f'`{n}`' for n in others) or 'none'} also stay inside at "
        f"±{HARSH_LIMIT:g} N·m."
    )


def finding_surface(s: Study) -> str:
    name = "dynamic surface"
    paper, noisy = s.cases["paper"], s.cases["noisy"]
    tv = {
        n: metric(paper[n], "chattering")
        for n in ("blf-dsc", "first-order-dsc", "exact-derivative")
    }
    tvn = {n: metric(noisy[n], "chattering") for n in tv}
    iae = {n: metric(paper[n], "iae_total") for n in tv}
    require(
        tv["blf-dsc"] > 10 * max(tv["first-order-dsc"], tv["exact-derivative"]), name, "chatter"
    )
    require(max(iae.values()) / min(iae.values()) < 1.01, name, "same tracking")
    tau_f = paper["first-order-dsc"].spec.effective_parameters(paper.base)["tau_f"]
    return (
        f"**The Levant differentiator gives about twenty times the torque variation of "
        f"the other two surfaces at the same tracking error.** On `paper` the total "
        f"variation of the torque is "
        f"{g(tv['blf-dsc'])} N·m/s with the Levant differentiator, "
        f"{g(tv['first-order-dsc'])} with a first-order filter "
        f"(tau_f = {g(tau_f)} s) "
        f"and {g(tv['exact-derivative'])} with the exact alpha'; the IAE is "
        f"{g(iae['blf-dsc'], 4)}, {g(iae['first-order-dsc'], 4)} and "
        f"{g(iae['exact-derivative'], 4)}. With measurement noise (`noisy`) all three "
        f"are larger and closer: {g(tvn['blf-dsc'])}, {g(tvn['first-order-dsc'])} and "
        f"{g(tvn['exact-derivative'])} N·m/s."
    )


def finding_rbf(s: Study) -> str:
    name = "RBF network"
    parts = []
    for scen in SCENARIOS:
        case = s.cases[scen]
        a, b = (
            metric(case["blf-dsc"], "rms_error_last_total"),
            metric(case["no-rbf"], "rms_error_last_total"),
        )
        require(b > a, name, f"no-rbf has the larger settled error on {scen}")
        parts.append(f"`{scen}` {g(a)} against {g(b)}")
    paper = s.cases["paper"]
    ise = (metric(paper["blf-dsc"], "ise_total"), metric(paper["no-rbf"], "ise_total"))
    iae = (metric(paper["blf-dsc"], "iae_total"), metric(paper["no-rbf"], "iae_total"))
    return (
        f"**The RBF network lowers the settled error.** RMS error of the last 10 s "
        f"(root of the sum over the axes) with and without the network: "
        f"{'; '.join(parts)}. Over the whole run the picture is mixed: on `paper` the "
        f"IAE is {g(iae[0], 4)} with and {g(iae[1], 4)} without, the ISE "
        f"{g(ise[0], 4)} with and {g(ise[1], 4)} without."
    )


def finding_quadratic(s: Study) -> str:
    name = "quadratic Lyapunov"
    rows = []
    for scen in SCENARIOS:
        case = s.cases[scen]
        q = case["quadratic"]
        require(q.status == "held", name, f"quadratic stays inside on {scen}")
        rows.append(
            f"`{scen}` {g(max(metric(q, 'tracking_error_max_abs')))} m "
            f"(barrier {g(max(metric(case['blf-dsc'], 'tracking_error_max_abs')))})"
        )
    paper = s.cases["paper"]
    return (
        f"**The quadratic-Lyapunov ablation stays inside the bounds on every scenario "
        f"here.** Its largest position error is {'; '.join(rows)}, against an initial "
        f"error of 0.4 m. It "
        f"uses less control energy on `paper` "
        f"({g(metric(paper['quadratic'], 'control_energy'))} against "
        f"{g(metric(paper['blf-dsc'], 'control_energy'))} N²m²s), and at "
        f"±{HARSH_LIMIT:g} N·m it stays inside where the barrier version with eq. (7) "
        f"does not (status `{s.cases[harsh_name()]['quadratic'].status}`)."
    )


def finding_baselines(s: Study) -> str:
    name = "baselines"
    parts = []
    for scen in SCENARIOS:
        case = s.cases[scen]
        ours = metric(case["blf-dsc"], "rms_error_last_total")
        best = min(
            metric(case[n], "rms_error_last_total")
            for n in ("computed-torque", "sliding-mode", "cascade-pi")
        )
        require(best < ours, name, f"a baseline settles closer on {scen}")
        parts.append(f"`{scen}` {g(ours)} against {g(best)}")
    paper = s.cases["paper"]
    us = {r.name: r.us_per_step for r in paper.runs if r.us_per_step is not None}
    return (
        f"**With the paper's gains (k1 = 0.5, k2 = 0.1) the baselines track more "
        f"closely.** RMS error of the last 10 s, paper's controller against the best "
        f"baseline: {'; '.join(parts)}. The baselines use the model the paper's "
        f"controller is given (computed torque and sliding mode invert it), and none "
        f"enforces the bounds; the paper's controller is not retuned here. Compute "
        f"time per controller period on `paper`, logging included: "
        f"{g(us['blf-dsc'], 2)} µs for the paper's controller, "
        f"{g(us['computed-torque'], 2)} / {g(us['sliding-mode'], 2)} / "
        f"{g(us['cascade-pi'], 2)} µs for the baselines (machine-dependent; the "
        f"fastest of the timed runs)."
    )


def finding_mujoco(s: Study) -> str:
    name = "mujoco"
    if MUJOCO_CASE not in s.cases:
        return (
            "**On the MuJoCo robot**: not run here (install the `mujoco` extra and "
            "run the script again)."
        )
    mj, ideal = s.cases[MUJOCO_CASE], s.cases["paper"]
    steady = [r for r in mj.runs if r.name != "paper-cross"]
    require(
        all(r.status == ideal[r.name].status == "held" for r in steady),
        name,
        "every controller but paper-cross is ok on MuJoCo and on the ideal model",
    )
    change = {
        r.name: metric(r, "rms_error_last_total") / metric(ideal[r.name], "rms_error_last_total")
        - 1.0
        for r in steady
    }
    worst = max(change, key=lambda n: abs(change[n]))
    pc = mj["paper-cross"]
    ideal_t = g(metric(ideal["paper-cross"], "first_violation_t"), 4)
    if pc.status == "violated":
        pc_text = (
            f"`paper-cross` leaves its constraint set at t = "
            f"{g(metric(pc, 'first_violation_t'), 4)} s (on the ideal model at t = {ideal_t} s): "
            "its failure is a property of the control law, not of the model it runs on."
        )
    else:
        pc_text = (
            f"`paper-cross` ends `{pc.status}` on MuJoCo within the 60 s, while on the ideal "
            f"model it leaves its constraint set at t = {ideal_t} s: when, and within a finite "
            "run whether, the literal cross term blows up is chaotic (see its finding above); "
            "it moves with the last bits of the arithmetic, here those of the contact solver."
        )
    return (
        "**On the MuJoCo robot, with rollers and contacts, the controllers end as they do "
        "on the ideal model.** On `paper` all controllers but `paper-cross` stay inside their "
        "bounds on MuJoCo too; the RMS error of the last 10 s (root of the sum over the axes) "
        f"changes by at most {g(100 * abs(change[worst]), 2)} % (`{worst}`), and for the "
        f"paper's controller it is {g(metric(mj['blf-dsc'], 'rms_error_last_total'))} against "
        f"{g(metric(ideal['blf-dsc'], 'rms_error_last_total'))}. {pc_text}"
    )


FINDINGS: tuple[Callable[[Study], str], ...] = (
    finding_cross_term,
    finding_auxiliary,
    finding_compensator,
    finding_surface,
    finding_rbf,
    finding_quadratic,
    finding_baselines,
    finding_mujoco,
)


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------


def subset(result: ComparisonResult, names: Sequence[str]) -> ComparisonResult:
    """The comparison restricted to ``names``, in that order."""
    return dataclasses.replace(result, runs=tuple(result[n] for n in names))


def save_png(fig: Any, path: Path, *, dpi: int = 80) -> int:
    """Save a figure as a palette PNG (small enough to commit); returns its size, bytes."""
    from PIL import Image

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    buffer.seek(0)
    with Image.open(buffer) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE)
        small.save(path, format="PNG", optimize=True)
    size = path.stat().st_size
    if size > MAX_PNG_BYTES:
        print(f"warning: {path.name} is {size} bytes", file=sys.stderr)
    return size


#: (file stem, case, controllers, figure function, caption).
FIGURES: tuple[tuple[str, str, tuple[str, ...], str, str], ...] = (
    (
        "ablation_paper_errors",
        "paper",
        ("blf-dsc", "no-rbf", "quadratic", "paper-cross", "sliding-mode", "cascade-pi"),
        "errors",
        "`paper`: tracking errors of the paper's controller, two ablations, the literal "
        "cross term and two baselines; bounds ±b1, ±b2 dotted.",
    ),
    (
        "ablation_paper-tight_errors",
        "paper-tight",
        ("blf-dsc", "no-aux", "limited-aux", "eq21"),
        "errors",
        "`paper-tight` (±1 N·m): the three compensators that hold and eq. (21).",
    ),
    (
        "ablation_harsh_errors",
        "harsh",
        ("blf-dsc", "limited-aux", "no-aux", "quadratic", "computed-torque", "cascade-pi"),
        "errors",
        f"`paper` at ±{HARSH_LIMIT:g} N·m: eq. (7) leaves its constraint set, the limited "
        "compensator does not.",
    ),
    (
        "ablation_harsh_torque",
        "harsh",
        ("blf-dsc", "limited-aux"),
        "torque",
        f"`paper` at ±{HARSH_LIMIT:g} N·m: applied torque with eq. (7) and with the limited "
        "compensator.",
    ),
    (
        "ablation_paper_torque",
        "paper",
        ("blf-dsc", "first-order-dsc", "exact-derivative"),
        "torque",
        "`paper`: applied torque with the Levant differentiator, a first-order filter and "
        "the exact alpha'.",
    ),
)


def write_figures(study: Study, img_dir: Path) -> list[tuple[str, str]]:
    """Write :data:`FIGURES` into ``img_dir``; returns (file name, caption) pairs."""
    img_dir.mkdir(parents=True, exist_ok=True)
    out = []
    for stem, case, names, kind, caption in FIGURES:
        result = study.cases[harsh_name() if case == "harsh" else case]
        view = subset(result, names)
        fig = plot_errors(view) if kind == "errors" else plot_torques(view)
        save_png(fig, img_dir / f"{stem}.png")
        out.append((f"{stem}.png", caption))
    return out


# --------------------------------------------------------------------------
# Document
# --------------------------------------------------------------------------


def controllers_table(scenario: omnictrl.Scenario) -> list[str]:
    """The registry as Markdown rows (with the gains of ``scenario``)."""
    lines = [
        "| controller | kind | what it is | options set | gains (scenario defaults) |",
        "|---|---|---|---|---|",
    ]
    for spec in CONTROLLERS.values():
        options = ", ".join(f"`{k} = {_plain(v)}`" for k, v in spec.settings.items())
        gains = ", ".join(
            f"`{k} = {_plain(v)}`" for k, v in spec.effective_parameters(scenario).items()
        )
        description = spec.description.replace("|", "\\|")
        lines.append(
            f"| `{spec.name}` | {spec.kind} | {description} | {options} | {gains or '–'} |"
        )
    return lines


def _plain(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_plain(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def sweep_table(study: Study) -> list[str]:
    """Status and IAE of the compensators against the torque limit."""
    lines = [
        "| torque limit (N·m) | " + " | ".join(f"`{n}`" for n in SWEEP_CONTROLLERS) + " |",
        "|---:|" + "---|" * len(SWEEP_CONTROLLERS),
    ]
    for value, result in study.sweep.items():
        cells = []
        for name in SWEEP_CONTROLLERS:
            run = result[name]
            cells.append(f"{run.status}, IAE {g(metric(run, 'iae_total'), 4)}")
        lines.append(f"| ±{value:g} | " + " | ".join(cells) + " |")
    return lines


def cross_table(study: Study) -> list[str]:
    """Status of the paper's cross term against its regularisation."""
    names = [s.name for s in cross_specs()]
    lines = ["| scenario | " + " | ".join(f"`{n}`" for n in names) + " |"]
    lines.append("|---|" + "---|" * len(names))
    for scen, result in study.cross.items():
        cells = []
        for name in names:
            run = result[name]
            first = metric(run, "first_violation_t")
            cells.append(run.status + (f" at {g(first, 4)} s" if first is not None else ""))
        lines.append(f"| `{scen}` | " + " | ".join(cells) + " |")
    return lines


def document(study: Study, figures: Sequence[tuple[str, str]], *, timing_runs: int) -> str:
    """The text of ``docs/ablation.md``."""
    paper = study.cases["paper"]
    lines = [
        "# Ablation study and baselines",
        "",
        "<!-- Generated by benchmarks/ablation.py; edit that script, not this file. -->",
        "",
        "Every controller of `omnictrl compare` on the built-in scenarios `paper`, "
        "`paper-tight` (±1 N·m), `mismatch` (robot 30 % heavier than the model) and "
        f"`noisy` (measurement noise and a larger disturbance), on `paper` with "
        f"±{HARSH_LIMIT:g} N·m, and on `paper` run on the MuJoCo robot of "
        "[mujoco.md](mujoco.md) instead of the ideal model (`omnictrl compare --plant "
        "mujoco`). Regenerate this page and its figures with",
        "",
        "```sh",
        "python benchmarks/ablation.py",
        "```",
        "",
        "and compare any scenario yourself with",
        "",
        "```sh",
        "omnictrl compare paper-tight --controllers blf-dsc,eq21,limited-aux --out cmp/",
        "```",
        "",
        "All errors are the true errors q − q_r and V − V_r, scored against the "
        "scenario's bounds b1 = b2 = 0.5 for every controller, including the baselines, "
        "which do not enforce them. Status: `held`; `violated` (the controller's own "
        "constraint flag dropped: it left its constraint set); `bounds exceeded` (the "
        "true error crossed a bound while the controller's own, β-shifted error stayed "
        "inside). IAE, ISE, ITAE sum the three axes (m and rad mixed); energy is "
        "∫|sat(τ)|² dt; TV is the total variation of sat(τ) per second; µs/step is the "
        f"fastest of {timing_runs} simulate calls (logging included) per controller "
        "period and varies with the machine and its load; on the MuJoCo robot it is one "
        "run and includes the physics.",
        "",
        "## Controllers",
        "",
        *controllers_table(paper.base),
        "",
        "## Findings",
        "",
    ]
    for finding in FINDINGS:
        lines += [finding(study), ""]
    for name, result in study.cases.items():
        lines += [f"## `{name}`" if name in SCENARIOS else f"## {name}", ""]
        lines += [comparison_markdown(result, full=False).rstrip("\n"), ""]
    lines += [
        "## Compensators against the torque limit",
        "",
        "`paper` with symmetric wheel torque limits, 60 s each.",
        "",
        *sweep_table(study),
        "",
        "## The paper's cross term against its regularisation",
        "",
        *cross_table(study),
        "",
        "## Figures",
        "",
    ]
    for file_name, caption in figures:
        lines += [f"![{caption}](img/{file_name})", "", f"*{caption}*", ""]
    lines += [
        "---",
        "",
        f"omnictrl {omnictrl.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}; all runs took {study.seconds:.0f} s.",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study and write the document and figures.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 1 when a finding no longer holds (nothing is written).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "docs",
        help="directory of ablation.md; figures go to its img/ (default docs/)",
    )
    parser.add_argument("--timing-runs", type=int, default=5, metavar="N")
    args = parser.parse_args(argv)

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    study = run_study(timing_runs=args.timing_runs, log=log)
    try:
        for finding in FINDINGS:  # check every premise before writing anything
            finding(study)
    except FindingChangedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    out: Path = args.out
    figures = write_figures(study, out / "img")
    text = document(study, figures, timing_runs=args.timing_runs)
    (out / "ablation.md").write_text(text, encoding="utf-8")
    log(f"wrote {out / 'ablation.md'} and {len(figures)} figures in {study.seconds:.1f} s of runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
