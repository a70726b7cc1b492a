"""``omnictrl compare``: several controllers on one scenario."""

from __future__ import annotations

import argparse
import sys

from ..errors import ConfigError
from ..experiments.compare import compare
from ..experiments.controllers import CONTROLLERS, resolve_controllers
from ..output.compare_report import comparison_markdown, write_comparison
from .common import (
    EXIT_OK,
    PLANTS,
    add_output_arguments,
    add_scenario_arguments,
    load_scenario_args,
    plant_named,
    progress_bar,
)
from .studies import EXECUTOR_FLAGS, add_executor_arguments, executor_from_args, prepare, write

__all__ = ["add"]

_FLAGS = {
    "timing_runs": "--timing-runs",
    "controllers": "--controllers",
    "plant": "--plant",
    **EXECUTOR_FLAGS,
}


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl compare``."""
    p = sub.add_parser(
        "compare",
        help="run several controllers (the paper's, its ablations, baselines) on one scenario",
        description=(
            "Run the selected controllers on one scenario and write into DIR: "
            "comparison.csv and .parquet (every metric per controller), comparison.md, "
            "three overlay figures and report.html. A controller that does not hold "
            "the bounds gets a note with the time and the cause; an unknown controller "
            "name exits with status 2 and writes nothing."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--controllers",
        "-c",
        default=None,
        metavar="A,B,C",
        help=(
            f"comma-separated controllers (default: all but the variants): {', '.join(CONTROLLERS)}"
        ),
    )
    add_output_arguments(p, default="out/<scenario name>-compare")
    p.add_argument(
        "--timing-runs",
        type=int,
        default=3,
        metavar="N",
        help="simulate each controller N times and report the fastest (default 3)",
    )
    p.add_argument(
        "--plant",
        choices=PLANTS,
        default="ideal",
        help="run every controller on the ideal model (default) or on the MuJoCo robot",
    )
    # one thread by default, so that the controllers' timings do not disturb each other
    add_executor_arguments(p, default_workers=1)
    p.set_defaults(func=_compare, flags=_FLAGS)


def _compare(args: argparse.Namespace) -> int:
    specs = resolve_controllers(args.controllers)
    scenario = load_scenario_args(args)
    if args.timing_runs < 1:
        raise ConfigError(f"timing_runs {args.timing_runs}: allowed range: >= 1", "timing_runs")
    out, inputs = prepare(args, scenario, "-compare")
    with executor_from_args(args) as executor, progress_bar("controllers", len(specs)) as update:
        result = compare(
            scenario,
            controllers=specs,
            timing_runs=args.timing_runs,
            plant=plant_named(args.plant),
            executor=executor,
            progress=update,
        )
    write(
        args,
        out,
        inputs,
        lambda folder: write_comparison(result, folder),
        command="omnictrl compare",
    )
    held = len(result.runs) - len(result.failed)
    sys.stdout.write(
        f"{comparison_markdown(result, full=False)}\n"
        f"{held}/{len(result.runs)} controllers held the bounds; wrote {out}\n"
    )
    return EXIT_OK
