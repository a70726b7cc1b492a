"""``omnictrl tune``: the settings that track best while the constraints hold on every sample."""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from ..errors import ConfigError
from ..experiments.montecarlo import spread_warnings
from ..experiments.tuning import parse_objective, parse_param, plan_tune
from ..experiments.tuning.spec import AGGREGATES, SAMPLERS
from ..experiments.variations import parse_variation
from ..output.files import MARKER, check_destination, write_output
from ..output.tune_report import write_tune
from ..scenario import feasibility
from .common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    add_output_arguments,
    add_scenario_arguments,
    default_out,
    load_scenario_args,
    progress_bar,
    scenario_inputs,
    warn,
)
from .studies import EXECUTOR_FLAGS, add_executor_arguments, executor_from_args

__all__ = ["JOURNAL", "add"]

#: The Optuna journal of a study, in its output folder.
JOURNAL = "study.journal"

_FLAGS = {
    "param": "--param",
    "objective": "--objective",
    "robust": "--robust",
    "robust_samples": "--robust-samples",
    "trials": "--trials",
    "seed": "--seed",
    "hold_rate": "--hold-rate",
    "sampler": "--sampler",
    "aggregate": "--aggregate",
    "batch": "--batch",
    "start": "--start",
    "resume": "--resume",
    **EXECUTOR_FLAGS,
}


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl tune``."""
    p = sub.add_parser(
        "tune",
        help="search the settings that track best with the bounds held on robust samples",
        description=(
            "Robust tuning with Optuna: search the --param ranges for the values that "
            "minimise the --objective metrics (mean over the robust samples), keeping only "
            "trials whose every run (nominal and every robust sample) starts inside the "
            "barrier set and holds its bounds (or, with --hold-rate P, whose hold rate has a "
            "95 %% Wilson lower bound of at least P). Every trial sees the same robust "
            "samples. DIR keeps the study's journal while it runs (--resume goes on from "
            "it) and gets, when it ends: trials.csv, pareto.csv, pareto/NNN.toml (a runnable "
            "scenario per Pareto point), references.csv (the scenario as given and the "
            "baselines on the same samples), figures and report.html."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="FIELD[i]=LO:HI[:log]",
        help=(
            "a setting to search (repeatable): controller.k1=0.1:10 (one value on every "
            "axis; log scale when HI/LO > 10), controller.k2[*]=0.1:50 (each axis), "
            "controller.b1[theta]=0.2:0.6 (one axis); :log or :linear sets the scale"
        ),
    )
    p.add_argument(
        "--objective",
        action="append",
        default=[],
        metavar="METRIC[:max]",
        help=(
            "a metric to minimise (repeatable; default rms_error_last_total): any scalar "
            "column of the metrics, e.g. control_energy, chattering, rms_error_last_x; "
            "METRIC:max maximises"
        ),
    )
    p.add_argument(
        "--robust",
        action="append",
        default=[],
        metavar="FIELD=[DIST:]SPREAD",
        help="a perturbation of the robust samples, as montecarlo --vary (repeatable)",
    )
    p.add_argument(
        "--robust-samples",
        type=int,
        default=None,
        metavar="N",
        help="robust samples per trial (default 16 with --robust, else 0: the nominal run)",
    )
    p.add_argument("--trials", type=int, default=50, metavar="N", help="trials (50)")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples and the search (0)")
    p.add_argument(
        "--hold-rate",
        type=float,
        default=None,
        metavar="P",
        help="feasible when the 95 %% Wilson lower bound of the hold rate is >= P "
        "(default: every run must hold)",
    )
    p.add_argument(
        "--sampler",
        default="auto",
        choices=SAMPLERS,
        help="search algorithm (auto: nsga2 for several objectives, tpe for one)",
    )
    p.add_argument(
        "--aggregate",
        default="mean",
        choices=AGGREGATES,
        help="reduce each objective over the robust samples by their mean (default) or worst",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=None,
        metavar="N",
        help="trials run at once (default: about 16 runs per batch)",
    )
    p.add_argument(
        "--start",
        type=Path,
        default=None,
        metavar="CSV",
        help=(
            "try these points first: every row of a CSV file with one column per "
            "parameter (e.g. an earlier study's pareto.csv)"
        ),
    )
    p.add_argument(
        "--no-references",
        action="store_true",
        help="do not run the scenario as given and the baselines on the samples",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="go on with the study in DIR (the same command; --trials is the new total)",
    )
    add_executor_arguments(p)
    add_output_arguments(p, default="out/<scenario name>-tune")
    p.set_defaults(func=_tune, flags=_FLAGS)


def _read_start(path: Path | None) -> list[dict[str, object]]:
    """The rows of a ``--start`` CSV file, as dicts (none without the option)."""
    if path is None:
        return []
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ConfigError(f"start {path}: cannot be read as CSV ({reason})", "start") from None
    return frame.to_dict(orient="records")


def _check_resume(out: Path) -> None:
    """Raise ConfigError unless ``out`` holds a study this command wrote."""
    journal = out / JOURNAL
    if not journal.is_file() or not (out / MARKER).is_file():
        raise ConfigError(
            f"resume: {out} holds no tuning study (no {JOURNAL}); run without --resume first",
            "resume",
        )


def _start(out: Path, *, force: bool, inputs: list[Path]) -> None:
    """Create ``out`` holding an empty journal (replacing an old study only with --force)."""
    write_output(
        out,
        lambda folder: (folder / JOURNAL).touch(),
        force=force,
        inputs=inputs,
        command="omnictrl tune",
    )


def _tune(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    params = [p for text in args.param for p in parse_param(text)]
    objectives = [parse_objective(t) for t in args.objective or ["rms_error_last_total"]]
    try:
        robust = [parse_variation(text) for text in args.robust]
    except ConfigError as exc:
        raise ConfigError("robust" + str(exc).removeprefix("variation"), "robust") from None
    plan = plan_tune(
        scenario,
        params=params,
        objectives=objectives,
        robust=robust,
        robust_samples=args.robust_samples,
        trials=args.trials,
        seed=args.seed,
        hold_rate=args.hold_rate,
        sampler=args.sampler,
        aggregate=args.aggregate,
        batch=args.batch,
        start=_read_start(args.start),
        references=not args.no_references,
    )
    out = args.out if args.out is not None else default_out(scenario, "-tune")
    inputs = scenario_inputs(args)
    if args.resume:
        _check_resume(out)
    else:
        check_destination(out, force=args.force, inputs=inputs)
    warn(feasibility(scenario))
    warn([m.replace("variation ", "--robust ", 1) for m in spread_warnings(scenario, robust)])
    with executor_from_args(args) as executor:
        if not args.resume:
            _start(out, force=args.force, inputs=inputs)
        try:
            with progress_bar("trials", plan.trials) as update:
                result = plan.run(
                    executor=executor, journal=out / JOURNAL, resume=args.resume, progress=update
                )
        except KeyboardInterrupt:
            print(
                f"omnictrl: interrupted; the trials so far are kept in {out / JOURNAL} "
                "(the same command with --resume goes on)",
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED

    def write(folder: Path) -> None:
        shutil.copy2(out / JOURNAL, folder / JOURNAL)
        write_tune(result, folder)

    print(f"writing {out} …", file=sys.stderr)
    write_output(out, write, force=True, inputs=inputs, command="omnictrl tune")
    frame = result.to_pandas()
    first = result.objectives[0].metric
    best = ""
    if result.n_feasible():
        row = result.best(first)
        best = f"; best {first} {row[first]:.4g} (trial {int(row['trial'])})"
    print(
        f"{len(frame)} trials of {scenario.name}: {result.n_feasible()} feasible, "
        f"{len(result.front())} on the front{best}"
    )
    print(f"wrote {out}")
    return EXIT_OK
