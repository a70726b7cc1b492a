"""What the study commands share: the executor, the run, the writing.

A study command adds the executor options with :func:`add_executor_arguments`,
merges :data:`EXECUTOR_FLAGS` into its flag names, and runs inside
``with executor_from_args(args) as executor:``, opened after the arguments
and the output folder are checked and before anything runs or is written.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..experiments.executors import CHUNKS_PER_THREAD, Executor, open_executor
from ..output.files import check_destination, write_output
from ..scenario import Scenario, feasibility
from .common import default_out, scenario_inputs, warn

__all__ = [
    "EXECUTOR_FLAGS",
    "add_executor_arguments",
    "executor_from_args",
    "prepare",
    "write",
]

#: Library parameters of the executors -> the flags that set them.
EXECUTOR_FLAGS: dict[str, str] = {
    "workers": "--workers",
    "scheduler": "--scheduler",
    "dask_workers": "--dask-workers",
    "chunk_size": "--chunk-size",
}


def add_executor_arguments(
    parser: argparse.ArgumentParser, *, default_workers: int | None = None
) -> None:
    """Add where the runs go: ``--workers``, ``--scheduler``, ``--dask-workers``, ``--chunk-size``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser; ``args.workers``, ``args.scheduler``,
        ``args.dask_workers`` and ``args.chunk_size`` are then set (``None``
        when not given), ready for :func:`executor_from_args`.
    default_workers : int, optional
        Threads when neither ``--workers`` nor a Dask option is given
        (default: every CPU).
    """
    threads = "number of CPUs" if default_workers is None else str(default_workers)
    group = parser.add_argument_group(
        "where the runs go",
        "threads of this process (--workers), or a Dask cluster: a running scheduler "
        "(--scheduler) or worker processes started here (--dask-workers); the results "
        "do not depend on the choice",
    )
    group.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=f"parallel threads of this process (default: {threads})",
    )
    group.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on the workers of a running Dask scheduler (needs omnictrl[studies])",
    )
    group.add_argument(
        "--dask-workers",
        type=int,
        default=None,
        metavar="N",
        help="start N local Dask worker processes of one thread each and run on them",
    )
    group.add_argument(
        "--chunk-size",
        type=int,
        default=None,
        metavar="N",
        help=(
            f"runs per task (Dask default: about {CHUNKS_PER_THREAD} tasks per worker "
            "thread; threads default: 1)"
        ),
    )
    parser.set_defaults(executor_default_workers=default_workers)


@contextmanager
def executor_from_args(args: argparse.Namespace) -> Iterator[Executor]:
    """The executor the options of :func:`add_executor_arguments` ask for, closed after.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``workers``, ``scheduler``, ``dask_workers``
        and ``chunk_size``.

    Yields
    ------
    Executor
        Threads, or a Dask executor whose scheduler has been reached (or
        whose local workers have started).

    Raises
    ------
    ConfigError
        For options that contradict each other, an unreachable or malformed
        scheduler, or a value out of range (the command then exits with
        status 2 before it runs or writes anything).
    """
    workers = getattr(args, "workers", None)
    scheduler = getattr(args, "scheduler", None)
    dask_workers = getattr(args, "dask_workers", None)
    if scheduler is not None and dask_workers is not None:
        raise ConfigError(
            f"--scheduler {scheduler} and --dask-workers {dask_workers}: use a running "
            "scheduler or start local workers, not both",
            "scheduler",
        )
    if workers is not None and (scheduler is not None or dask_workers is not None):
        other = "--scheduler" if scheduler is not None else "--dask-workers"
        raise ConfigError(
            f"--workers {workers} and {other}: the runs go to threads of this process "
            "or to a Dask cluster, not both",
            "workers",
        )
    if workers is None:
        workers = getattr(args, "executor_default_workers", None)
    with open_executor(
        workers=workers,
        scheduler=scheduler,
        dask_workers=dask_workers,
        chunk_size=getattr(args, "chunk_size", None),
    ) as executor:
        yield executor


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
