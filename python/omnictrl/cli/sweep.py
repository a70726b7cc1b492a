"""``omnictrl sweep``: a scenario at every point of a grid of settings."""

from __future__ import annotations

import argparse
import math

from ..experiments.sweep import parse_grid_axis, sweep
from ..output.study_reports import write_sweep
from .common import (
    EXIT_OK,
    add_output_arguments,
    add_scenario_arguments,
    load_scenario_args,
    progress_bar,
)
from .studies import EXECUTOR_FLAGS, add_executor_arguments, executor_from_args, prepare, write

__all__ = ["add"]

_FLAGS = {"grid": "--grid", **EXECUTOR_FLAGS}


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl sweep``."""
    p = sub.add_parser(
        "sweep",
        help="run a scenario at every point of a grid of settings",
        description=(
            "Parameter sweep: run the scenario at every combination of the --grid "
            "values (each point validated like a scenario; an invalid point, or one "
            "that does not hold its bounds, is a row with its outcome) and write into "
            "DIR: sweep.csv and .parquet (the grid values and metrics per point), "
            "sweep.md, sweep.json, scenario.toml, sweep.png (line plots for one axis, "
            "heat maps for two) and report.html."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        required=True,
        metavar="FIELD=[V1,V2,...]",
        help=(
            "a grid axis: a field and a TOML array of its values, e.g. "
            'controller.k1=[0.25,0.5,1] or \'controller.compensation=["eq7","off"]\'; '
            "repeatable (the sweep runs every combination)"
        ),
    )
    add_output_arguments(p, default="out/<scenario name>-sweep")
    add_executor_arguments(p)
    p.set_defaults(func=_sweep, flags=_FLAGS)


def _sweep(args: argparse.Namespace) -> int:
    grid = [parse_grid_axis(text) for text in args.grid]
    scenario = load_scenario_args(args)
    out, inputs = prepare(args, scenario, "-sweep")
    total = math.prod(len(axis.values) for axis in grid)
    with executor_from_args(args) as executor, progress_bar("points", max(total, 1)) as update:
        result = sweep(scenario, grid=grid, executor=executor, progress=update)
    write(args, out, inputs, lambda folder: write_sweep(result, folder), command="omnictrl sweep")
    counts = ", ".join(f"{k} {v}" for k, v in result.counts().items() if v)
    print(f"{len(result.results)} points of {scenario.name}: {counts}")
    print(f"wrote {out}")
    return EXIT_OK
