"""``omnictrl run``: simulate one scenario and write its files."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError
from ..output.files import write_output
from ..scenario import Scenario, feasibility
from .common import (
    EXIT_FAILURE,
    EXIT_OK,
    PLANTS,
    add_output_arguments,
    add_scenario_arguments,
    default_out,
    load_scenario_args,
    parse_log,
    scenario_inputs,
    warn,
)

if TYPE_CHECKING:
    from ..run.simulate import SimResult

__all__ = ["add", "run_header"]


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl run``."""
    p = sub.add_parser(
        "run",
        help="simulate a scenario and write its trajectory, metrics, figures and report",
        description=(
            "Validate and simulate a scenario, then write into DIR: trajectory.csv, "
            "trajectory.parquet, metrics.json, claims.json, the six figures, "
            "report.html and scenario.toml (the resolved scenario, with its seed and "
            "the package version: running it again reproduces trajectory.csv bit for "
            "bit). Feasibility warnings go to stderr. The files are written to a "
            "temporary folder and moved into place at the end, so a failure or an "
            "interrupt leaves no partial output."
        ),
    )
    add_scenario_arguments(p)
    add_output_arguments(p, default="out/<scenario name>", log=True)
    p.add_argument("--check", action="store_true", help="exit with status 1 if any claim fails")
    p.add_argument(
        "--plant",
        choices=PLANTS,
        default="ideal",
        help=(
            "plant to close the loop on: 'ideal' (the model, native core, default) or "
            "'mujoco' (a roller-level MuJoCo robot, needs omnictrl[mujoco]; also writes "
            "model.xml, ideal_trajectory.csv, comparison.json/.md, mujoco_vs_ideal.png "
            "and frames.png, and compares the two plants in the report)"
        ),
    )
    p.add_argument(
        "--video",
        action="store_true",
        help="with --plant mujoco: also write robot.gif, an animation of the run",
    )
    p.set_defaults(func=_run)


def run_header(*, command: str = "omnictrl run") -> list[str]:
    """Comment lines written at the top of a run's ``scenario.toml``.

    Parameters
    ----------
    command : str
        The command that wrote the file.

    Returns
    -------
    list of str
        The package version (and the native core's), and how to reproduce
        the run.
    """
    from .._version import __version__
    from ..scenario import _load_core

    core = _load_core()
    core_version = getattr(core, "__version__", "unknown") if core is not None else "not built"
    return [
        f"Written by {command}: omnictrl {__version__}, native core {core_version}.",
        "`omnictrl run scenario.toml --out DIR` reproduces this run: the same",
        "trajectory.csv, bit for bit (the noise signals are generated from sim.seed).",
        "",
    ]


def _simulate(scenario: Scenario, *, plant: str, video: bool) -> SimResult:
    """The run on the chosen plant (the one place that chooses it)."""
    if plant != "mujoco":
        if video:
            raise ConfigError("--video: needs --plant mujoco", "plant")
        from ..run.simulate import simulate

        return simulate(scenario)
    from ..mujoco.run import run_mujoco
    from .common import progress_bar

    with progress_bar("MuJoCo steps", scenario.n_steps + 1) as update:
        return run_mujoco(scenario, video=video, frames=True, progress=update)


def _run(args: argparse.Namespace) -> int:
    stride = parse_log(args.log)
    scenario = load_scenario_args(args)
    out: Path = args.out if args.out is not None else default_out(scenario)
    from ..output.files import check_destination

    inputs = scenario_inputs(args)
    check_destination(out, force=args.force, inputs=inputs)  # before the run, not after
    warn(feasibility(scenario))
    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..analysis.claims import check_claims
    from ..output import report

    result = _simulate(scenario, plant=args.plant, video=bool(args.video))
    metrics = result.metrics()
    claims = check_claims(result, metrics)

    def write(tmp: Path) -> None:
        report.write_run(
            tmp,
            scenario=scenario,
            result=result,
            metrics=metrics,
            claims=claims,
            header=run_header(),
            log_stride=stride,
        )

    write_output(out, write, force=args.force, inputs=inputs, command="omnictrl run")
    _print_summary(scenario, out, metrics, claims)
    for line in getattr(result, "summary_lines", list)():
        print(line)
    if args.check and not all(c.passed for c in claims):
        return EXIT_FAILURE
    return EXIT_OK


def _print_summary(
    scenario: Scenario, out: Path, metrics: Mapping[str, Any], claims: Sequence[Any]
) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from ..format import format_value

    console = Console(file=sys.stdout, highlight=False)
    table = Table(title=f"scenario {escape(scenario.name)}: metrics", title_justify="left")
    table.add_column("metric")
    table.add_column("value", overflow="fold")
    for key, value in metrics.items():
        table.add_row(escape(str(key)), escape(format_value(value)))
    console.print(table)

    verdicts = Table(title="claims", title_justify="left")
    verdicts.add_column("claim")
    verdicts.add_column("result")
    verdicts.add_column("detail", overflow="fold")
    for claim in claims:
        verdict = "[green]pass[/green]" if claim.passed else "[red]FAIL[/red]"
        verdicts.add_row(escape(str(claim.name)), verdict, escape(str(claim.detail)))
    console.print(verdicts)
    n_pass = sum(bool(c.passed) for c in claims)
    console.print(f"{n_pass}/{len(claims)} claims passed; wrote {escape(str(out))}")
