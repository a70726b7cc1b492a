"""Regenerate the tuning study: ``docs/tuning.md`` and ``docs/img/tuning_*.png``.

Tunes the paper's controller on the built-in scenarios ``paper-tight`` and
``mismatch`` on 64 robust samples (the true robot's mass and yaw inertia
±30 %, the initial pose ±0.05), every run required to hold its bounds, in
two steps: a screen for the RMS tracking error of the last 10 s alone on the
first 8 samples, then the study proper for two objectives (that RMS error
and the torque variation) on all 64, started from the screen's best
trials. It compares the tuned gains with the paper's and with the three
baselines on the same samples and writes the document: the setup, one table
and one front per scenario, the time it took, whether the aim (the tuned
RMS within twice the best baseline's) was reached, and what limits the
tuning (read from the trials that were refused).

Usage::

    python benchmarks/tuning.py                    # rewrite docs/tuning.md and its figures
    python benchmarks/tuning.py --trials 10 --screen-trials 20 --samples 8 --out /tmp/tun
    python benchmarks/tuning.py --dask-workers 2   # the runs on a local Dask cluster
    python benchmarks/tuning.py --reuse            # the document again from out/tuning

Each study's full output folder (trials, front, report) is written to
``out/tuning/<scenario>-screen`` and ``out/tuning/<scenario>-study``. About
15 minutes on two cores with the defaults.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import math

import omnictrl
from omnictrl.experiments.engine import Executor, ThreadExecutor
from omnictrl.experiments.tuning import TuneResult, load_tune, tune
from omnictrl.format import format_number
from omnictrl.output.files import write_output
from omnictrl.output.tune_figures import plot_front
from omnictrl.output.tune_report import write_tune

ROOT = Path(__file__).resolve().parents[1]

#: The scenarios tuned, in document order.
SCENARIOS: tuple[str, ...] = ("paper-tight", "mismatch")
#: What is searched: the two gains per axis, the differentiator's gains, the
#: RBF learning rate and the auxiliary system's gains.
PARAMS: tuple[str, ...] = (
    "controller.k1[*]=0.05:5",
    "controller.k2[*]=1:3000",
    "controller.r1=0.02:5",
    "controller.r2=0.3:10",
    "controller.rho=0.001:20",
    "controller.L1=1:200",
    "controller.L2=1:500",
)
#: The objectives: last-window RMS error and torque variation.
OBJECTIVES: tuple[str, ...] = ("rms_error_last_total", "chattering")
#: The robust samples' perturbations.
ROBUST: tuple[str, ...] = ("plant.m=30%", "plant.Iv=30%", "initial.q=0.05")
#: Best feasible screening trials that start the study proper.
START_POINTS = 8
#: The aim: the tuned RMS within this factor of the best baseline's.
AIM = 2.0
#: Columns of the comparison table: (column, header, how it is shown).
COLUMNS: tuple[tuple[str, str], ...] = (
    ("mean_rms_error_last_total", "RMS error, last 10 s"),
    ("mean_control_energy", "energy (N²m²s)"),
    ("mean_chattering", "torque variation (N·m/s)"),
    ("mean_sat_fraction", "time saturated"),
    ("max_tau_peak", "peak torque (N·m)"),
)


@dataclass(frozen=True)
class Study:
    """One scenario's two tuning studies and where its figure went."""

    scenario: str
    screen: TuneResult
    result: TuneResult
    front_png: str


def _progress(done: int, total: int, best: str) -> None:
    if done % 10 == 0 or done == total:
        print(f"  {done}/{total}: {best}", file=sys.stderr, flush=True)


def run_studies(
    *,
    trials: int,
    screen_trials: int,
    samples: int,
    screen_samples: int,
    seed: int,
    executor: Executor,
    out: Path,
) -> list[Study]:
    """Screen and tune every scenario; write its output folders and front figure.

    The screen searches for the RMS error alone on the first
    ``screen_samples`` robust samples (the same seed draws the same
    samples, so they are the first of the study's); its best feasible
    trials start the study proper, which has both objectives and every
    sample.
    """
    studies = []
    work = ROOT / "out" / "tuning" / ".journals"
    work.mkdir(parents=True, exist_ok=True)
    for name in SCENARIOS:
        common = {"params": PARAMS, "robust": ROBUST, "seed": seed, "executor": executor}
        print(
            f"screening {name}: {screen_trials} trials on {screen_samples} samples", file=sys.stderr
        )
        journals = {stem: work / f"{name}-{stem}.journal" for stem in ("screen", "study")}
        for journal in journals.values():
            journal.unlink(missing_ok=True)
        screen = tune(
            name,
            objectives=OBJECTIVES[:1],
            robust_samples=screen_samples,
            trials=screen_trials,
            sampler="tpe",
            references=False,
            journal=journals["screen"],
            progress=_progress,
            **common,
        )
        ranked = screen.to_pandas()
        ranked = ranked[ranked["feasible"]].sort_values(OBJECTIVES[0]).head(START_POINTS)
        start = [
            {p.name: row[p.name] for p in screen.definition.params} for _, row in ranked.iterrows()
        ]
        print(f"tuning {name}: {trials} trials on {samples} samples", file=sys.stderr)
        result = tune(
            name,
            objectives=OBJECTIVES,
            robust_samples=samples,
            trials=trials,
            sampler="tpe",
            start=start,
            journal=journals["study"],
            progress=_progress,
            **common,
        )
        for stem, study in (("screen", screen), ("study", result)):

            def write(
                folder: Path, study: TuneResult = study, journal: Path = journals[stem]
            ) -> None:
                shutil.copy2(journal, folder / "study.journal")
                write_tune(study, folder)

            write_output(
                ROOT / "out" / "tuning" / f"{name}-{stem}",
                write,
                force=True,
                command="benchmarks/tuning.py",
            )
        studies.append(_figure(name, screen, result, out))
    return studies


def _figure(name: str, screen: TuneResult, result: TuneResult, out: Path) -> Study:
    (out / "img").mkdir(parents=True, exist_ok=True)
    png = f"img/tuning_{name}_front.png"
    plot_front(result).savefig(out / png, dpi=110)
    return Study(name, screen, result, png)


def reuse_studies(out: Path) -> list[Study]:
    """The studies of an earlier run, from their output folders (nothing is run again)."""
    return [
        _figure(
            name,
            load_tune(ROOT / "out" / "tuning" / f"{name}-screen"),
            load_tune(ROOT / "out" / "tuning" / f"{name}-study"),
            out,
        )
        for name in SCENARIOS
    ]


def _cell(value: float, column: str) -> str:
    if column == "mean_sat_fraction":
        return f"{100.0 * value:.1f} %"
    return format_number(value)


def _table(study: Study) -> list[str]:
    frame = study.result.comparison()
    lines = [
        "| | " + " | ".join(h for _, h in COLUMNS) + " | held |",
        "|---|" + "---:|" * (len(COLUMNS) + 1),
    ]
    for _, row in frame.iterrows():
        label = str(row["label"]).replace("as given", "paper's gains (as given)")
        cells = [_cell(float(row[c]), c) for c, _ in COLUMNS]
        held = f"{int(row['held'])}/{int(row['n'])}"
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {held} |")
    return lines


def _front_table(study: Study, *, rows: int = 8) -> list[str]:
    front = study.result.front()
    params = [p.name for p in study.result.definition.params]
    lines = [
        "| trial | " + " | ".join(f"`{p}`" for p in params) + " | RMS | TV |",
        "|---:|" + "---:|" * (len(params) + 2),
    ]
    step = max(1, math.ceil(len(front) / rows))
    for _, r in front.iloc[::step].iterrows():
        cells = [format_number(float(r[p])) for p in params]
        lines.append(
            f"| {int(r['trial'])} | "
            + " | ".join(cells)
            + f" | {format_number(float(r['rms_error_last_total']))}"
            + f" | {format_number(float(r['chattering']))} |"
        )
    return lines


def _refusals(result: TuneResult) -> Counter[str]:
    """Why the infeasible trials were refused: their first failing run's status."""
    frame = result.to_pandas()
    causes: Counter[str] = Counter()
    for note in frame.loc[~frame["feasible"], "note"]:
        status = str(note).split("(", 1)[1].split(")", 1)[0] if "(" in str(note) else "?"
        text = str(note)
        if status == "invalid" and "barrier" in text:
            causes["initial state outside the barrier set"] += 1
        elif status == "violated":
            causes["left its constraint set"] += 1
        elif status == "bounds exceeded":
            causes["true error beyond a bound"] += 1
        else:
            causes[status] += 1
    return causes


def _at_edge(result: TuneResult) -> list[str]:
    """Parameters whose best-RMS value lies in the outer 5 % of its (scaled) range."""
    best = result.best(OBJECTIVES[0])
    edges = []
    for p in result.definition.params:
        v = float(best[p.name])
        lo, hi = (math.log(p.low), math.log(p.high)) if p.log else (p.low, p.high)
        x = ((math.log(v) if p.log else v) - lo) / (hi - lo)
        if x > 0.95:
            edges.append(f"`{p.name}` = {format_number(v)} (top of {format_number(p.high)})")
        elif x < 0.05:
            edges.append(f"`{p.name}` = {format_number(v)} (bottom of {format_number(p.low)})")
    return edges


def _verdict(study: Study) -> tuple[str, float]:
    result = study.result
    refs = [r for r in result.references if r["kind"] == "baseline"]
    best_ref = min(refs, key=lambda r: r["mean_rms_error_last_total"])
    given = next(r for r in result.references if r["kind"] == "base")
    if not result.n_feasible():
        return "no trial was feasible, so there is no tuned controller to compare.", math.inf
    tuned = result.best(OBJECTIVES[0])
    ratio = tuned["mean_rms_error_last_total"] / best_ref["mean_rms_error_last_total"]
    gain = given["mean_rms_error_last_total"] / tuned["mean_rms_error_last_total"]
    reached = "reached" if ratio <= AIM else "not reached"
    return (
        f"The tuned controller (trial {int(tuned['trial'])}) tracks {gain:.3g} times more "
        f"tightly than the paper's gains on the same {int(tuned['n'])} samples, and its RMS "
        f"error is "
        f"{ratio:.3g} times that of the best baseline ({best_ref['label']}): the aim "
        f"(within {AIM:g} times) is **{reached}**. It held its bounds on "
        f"{int(tuned['held'])} of {int(tuned['n'])} samples. Its price: a torque variation "
        f"{tuned['mean_chattering'] / best_ref['mean_chattering']:.3g} times, a control energy "
        f"{tuned['mean_control_energy'] / best_ref['mean_control_energy']:.3g} times and a peak "
        f"torque of {tuned['max_tau_peak']:.3g} N·m against {best_ref['max_tau_peak']:.3g} N·m "
        f"for {best_ref['label']} (the wheels' limit in this scenario: "
        f"{max(result.base.controller.tau_max):.3g} N·m).",
        ratio,
    )


def document(
    studies: Sequence[Study],
    *,
    trials: int,
    screen_trials: int,
    samples: int,
    screen_samples: int,
    seed: int,
) -> str:
    """The text of docs/tuning.md."""
    first = studies[0].result
    lines = [
        "# Tuning the paper's controller",
        "",
        "<!-- generated by benchmarks/tuning.py; edit that script, not this file -->",
        "",
        "With the paper's gains (k1 = 0.5, k2 = 0.1) the paper's controller tracks 50 to 100 "
        "times less tightly than the baselines (see [the ablation study](ablation.md)). This "
        "study asks how close it gets when its gains are tuned, with every constraint held, "
        "robustly to the model's errors.",
        "",
        "## Setup",
        "",
        f"- **Searched** ({len(first.definition.params)} parameters, log scale where the range "
        "spans more than a decade): " + ", ".join(f"`{p}`" for p in PARAMS) + ".",
        f"- **Objectives**, both minimised, as the mean over the robust samples: "
        f"`{OBJECTIVES[0]}` (RMS tracking error of the last 10 s, the norm over x, y, θ) and "
        f"`{OBJECTIVES[1]}` (the applied torque's total variation per second).",
        f"- **Robust samples**: {samples}, the same for every trial and every controller: "
        + ", ".join(f"`{v}`" for v in ROBUST)
        + " (uniform), each with its own noise seed; the controller keeps the nominal model.",
        "- **Feasible**: on the nominal run and on every sample, the initial state lies inside "
        "the barrier set and every bound holds, the true errors |q − q_r| < b1, |V − V_r| < b2 "
        "and the controller's own (status `held`).",
        f"- **Search**, in two steps. A screen: Optuna's TPE on the RMS error alone, "
        f"{screen_trials} trials on the first {screen_samples} robust samples. Then the "
        f"study: multi-objective TPE, {trials} trials on all {samples} samples, the first "
        f"{START_POINTS} of them the screen's best feasible trials (`--start`). Seed {seed}.",
        f"- **Machine**: {os.cpu_count()} CPUs, {platform.python_implementation()} "
        f"{platform.python_version()}, omnictrl {omnictrl.__version__}.",
        "",
        "The study's command, with the screen's best trials in `start.csv`: `omnictrl tune "
        "SCENARIO "
        + " ".join(f"--param '{p}'" for p in PARAMS)
        + " "
        + " ".join(f"--objective {o}" for o in OBJECTIVES)
        + " "
        + " ".join(f"--robust {v}" for v in ROBUST)
        + f" --robust-samples {samples} --sampler tpe --trials {trials} --seed {seed}"
        " --start start.csv`.",
        "",
    ]
    for study in studies:
        result = study.result
        verdict, _ = _verdict(study)
        causes = _refusals(result)
        frame = result.to_pandas()
        lines += [
            f"## `{study.scenario}`",
            "",
            f"Screen: {len(study.screen.to_pandas())} trials, {study.screen.n_feasible()} "
            f"feasible, {study.screen.elapsed_s / 60:.1f} min. Study: {len(frame)} trials, "
            f"{result.n_feasible()} feasible, {len(result.front())} on the Pareto front; "
            f"{result.elapsed_s / 60:.1f} min on {result.executor} "
            f"({(len(frame) + 4) * (1 + samples)} runs of 60 s, the references included).",
            "",
            verdict,
            "",
            "Every row on the same samples; means over the samples, peak torque the largest:",
            "",
            *_table(study),
            "",
            "The front (every few points):",
            "",
            *_front_table(study),
            "",
            f"![`{study.scenario}`: every trial, the front, the paper's gains and the baselines]"
            f"({study.front_png})",
            "",
            "*Every trial in the plane of the two objectives; feasible trials are blue dots, "
            "refused ones grey crosses, the front red; the paper's gains (star) and the "
            "baselines are marked, hollow when they did not hold on every sample.*",
            "",
            "**What limits it.** The refused trials, by the first run that did not hold: "
            + (
                "; ".join(f"{cause}: {n}" for cause, n in causes.most_common())
                if causes
                else "none"
            )
            + ".",
        ]
        edges = _at_edge(result) if result.n_feasible() else []
        if edges:
            lines += [
                "",
                "At the best RMS these parameters sit at an end of their range: "
                + "; ".join(edges)
                + ".",
            ]
        lines.append("")
    lines += [
        "## Reading the results",
        "",
        "- **The initial-state condition.** Larger k1 makes the virtual control's initial "
        "value alpha(0) larger, so the initial velocity error V(0) − alpha(0) leaves the "
        "barrier set |e2| < b2: such gains are refused before they run (status `invalid`), "
        "whatever they would have done afterwards.",
        "- **Saturation.** Larger k2 tracks more tightly but demands more torque in the "
        "transient; where the demand exceeds the limits, the auxiliary system shifts the "
        "errors, and a shifted error that reaches its bound ends the trial (`violated`).",
        "- **The differentiator.** The Levant differentiator's gains set how fast the "
        "dynamic surface follows alpha and how much it chatters: the torque variation "
        "column is its price.",
        "",
        "Each study's full output (every trial, the front as runnable scenarios, the "
        "report) is in `out/tuning/<scenario>-screen` and `-study` after "
        "`python benchmarks/tuning.py`.",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the studies and write the document and its figures.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs", help="where tuning.md goes")
    parser.add_argument("--trials", type=int, default=60, metavar="N")
    parser.add_argument("--samples", type=int, default=64, metavar="N")
    parser.add_argument("--screen-trials", type=int, default=100, metavar="N")
    parser.add_argument("--screen-samples", type=int, default=8, metavar="N")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--dask-workers", type=int, default=None, metavar="N", help="run on a local Dask cluster"
    )
    parser.add_argument(
        "--reuse",
        action="store_true",
        help="rewrite the document from the studies in out/tuning (nothing is run again)",
    )
    args = parser.parse_args(argv)
    if args.reuse:
        studies = reuse_studies(args.out)
        text = document(
            studies,
            trials=len(studies[0].result.to_pandas()),
            screen_trials=len(studies[0].screen.to_pandas()),
            samples=studies[0].result.definition.robust_samples,
            screen_samples=studies[0].screen.definition.robust_samples,
            seed=studies[0].result.definition.seed,
        )
        (args.out / "tuning.md").write_text(text, encoding="utf-8")
        print(f"wrote {args.out / 'tuning.md'}", file=sys.stderr)
        return 0
    executor: Executor
    if args.dask_workers:
        from omnictrl.experiments.executors import DaskExecutor

        executor = DaskExecutor.local(args.dask_workers)
    else:
        executor = ThreadExecutor()
    studies = run_studies(
        trials=args.trials,
        screen_trials=args.screen_trials,
        samples=args.samples,
        screen_samples=args.screen_samples,
        seed=args.seed,
        executor=executor,
        out=args.out,
    )
    close = getattr(executor, "close", None)
    if callable(close):
        close()
    text = document(
        studies,
        trials=args.trials,
        screen_trials=args.screen_trials,
        samples=args.samples,
        screen_samples=args.screen_samples,
        seed=args.seed,
    )
    (args.out / "tuning.md").write_text(text, encoding="utf-8")
    print(f"wrote {args.out / 'tuning.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
