"""What the study commands (compare, montecarlo, sweep) share: the run and the writing."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..experiments.engine import Executor, ThreadExecutor
from ..output.files import check_destination, write_output
from ..scenario import Scenario, feasibility
from .common import default_out, scenario_inputs, warn

__all__ = [
    "EXECUTOR_FLAGS",
    "add_executor_arguments",
    "add_workers_argument",
    "executor_from_args",
    "prepare",
    "write",
]


def add_workers_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--workers N`` (threads; default the number of CPUs)."""
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel runs (default: number of CPUs)"
    )


def prepare(args: argparse.Namespace, scenario: Scenario, suffix: str) -> tuple[Path, list[Path]]:
    """The output folder and the inputs of a study, checked before anything runs.

    Parameters
    ----------
    args : argparse.Namespace
        With ``out``, ``force`` and ``scenario``.
    scenario : Scenario
        The study's base scenario (names the default folder).
    suffix : str
        Of the default folder, e.g. ``"-sweep"``.

    Returns
    -------
    (Path, list of Path)
        The folder, and the files the study reads.
    """
    out = args.out if args.out is not None else default_out(scenario, suffix)
    inputs = scenario_inputs(args)
    check_destination(out, force=args.force, inputs=inputs)
    warn(feasibility(scenario))
    os.environ.setdefault("MPLBACKEND", "Agg")
    return out, inputs


def write(
    args: argparse.Namespace,
    out: Path,
    inputs: list[Path],
    writer: Callable[[Path], Any],
    *,
    command: str,
) -> None:
    """Write a study's folder whole (see :func:`omnictrl.output.files.write_output`)."""
    print(f"writing {out} …", file=sys.stderr)
    write_output(out, writer, force=args.force, inputs=inputs, command=command)


#: Executor parameters of the library -> the flags that set them.
EXECUTOR_FLAGS = {"workers": "--workers"}


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that say where a study's runs go."""
    add_workers_argument(parser)


@contextmanager
def executor_from_args(args: argparse.Namespace) -> Iterator[Executor]:
    """The executor the options ask for (threads of this process)."""
    yield ThreadExecutor(args.workers)
