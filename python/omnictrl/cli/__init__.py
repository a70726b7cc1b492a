"""The ``omnictrl`` command line: the only place that parses arguments.

Subcommands (one module each)::

    omnictrl run NAME_OR_FILE [--out DIR] [--force] [--log {full,none,K}]
                 [--set section.key=value ...] [--plant {ideal,mujoco}] [--video]
    omnictrl scenarios
    omnictrl show NAME_OR_FILE [--set ...]
    omnictrl validate NAME_OR_FILE [--set ...] [--verbose]
    omnictrl compare NAME_OR_FILE [--controllers a,b,c] [--out DIR] [--set ...]
                     [--timing-runs N] [--plant {ideal,mujoco}] [EXECUTOR]
    omnictrl montecarlo NAME_OR_FILE --vary FIELD=SPREAD ... [--samples N] [--seed S]
                        [--fixed-noise-seed] [--out DIR] [--set ...] [EXECUTOR]
    omnictrl sweep NAME_OR_FILE --grid FIELD=[V1,V2] ... [--out DIR] [--set ...] [EXECUTOR]
    omnictrl faults NAME_OR_FILE [--fault NAME[=S1,S2]] ... [--controllers a,b] [--samples N]
                    [--start S] [--band M] [--plant {ideal,mujoco}] [--out DIR] [EXECUTOR]
    omnictrl tune NAME_OR_FILE --param FIELD=LO:HI ... [--objective METRIC ...]
                  [--robust FIELD=SPREAD ...] [--trials N] [--out DIR] [--resume] [EXECUTOR]
    omnictrl identify --plant mujoco [NAME_OR_FILE] [--duration S] [--set ...]

where EXECUTOR, where a study's runs go, is one of::

    --workers N                    threads of this process (default: every CPU;
                                   compare: 1)
    --scheduler tcp://HOST:PORT    the workers of a running Dask scheduler
    --dask-workers N               N local Dask worker processes, started for the study

with ``--chunk-size N`` (runs per task). The Dask options need the
``studies`` extra; the scheduler is reached before anything runs.

Exit status: 0 on success; 2 for an invalid scenario or command line,
including an unreachable Dask scheduler (the message goes to stderr and
nothing is written); 1 for any other failure (an output folder that may not
be replaced, an operating-system error, a missing optional dependency, and
``run --check`` when a claim fails); 130 when interrupted (Ctrl-C), with
nothing written. Feasibility warnings go to stderr and do not change the
status.

Extending: a subcommand is a module of this package with an ``add(sub)``
function that adds its parser and sets ``func``; list it in
:data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from ..errors import ConfigError
from ..output.files import OutputError
from . import compare, faults, identify, montecarlo, run, scenarios, sweep, tune
from .common import EXIT_CONFIG, EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, error, flag_message

__all__ = ["SUBCOMMANDS", "main"]

#: The subcommands' ``add`` functions, in the order of ``omnictrl --help``.
SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None], ...] = (
    run.add,
    scenarios.add_scenarios,
    scenarios.add_show,
    scenarios.add_validate,
    compare.add,
    montecarlo.add,
    sweep.add,
    faults.add,
    tune.add,
    identify.add,
)


def _version() -> str:
    from .._version import __version__

    return __version__


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="omnictrl",
        description=(
            "Constrained trajectory-tracking control of omnidirectional robots of "
            "3 to 8 wheels (the paper's kiwi, four omni or mecanum wheels, or your "
            "own layout): run, show and validate scenarios, compare controllers, "
            "Monte Carlo studies, sweeps, fault studies and robust tuning."
        ),
    )
    parser.add_argument("--version", action="version", version=f"omnictrl {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 success, 1 failure, 2 invalid scenario or usage,
        130 interrupted.
    """
    try:
        parser = _build_parser()
        try:
            args = parser.parse_args(None if argv is None else list(argv))
        except SystemExit as exc:  # usage errors (2), --help and --version (0)
            code = exc.code
            return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_CONFIG)
        func: Callable[[argparse.Namespace], int] = args.func
        try:
            return func(args)
        except ConfigError as exc:  # the library names its parameters; say the user's flags
            flags = getattr(args, "flags", {})
            if exc.field in flags:
                raise ConfigError(flag_message(exc, flags), exc.field) from None
            raise
    except KeyboardInterrupt:
        print("omnictrl: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ConfigError as exc:
        for line in str(exc).splitlines() or [""]:  # a file with several errors: one line each
            error(line)
        return EXIT_CONFIG
    except OutputError as exc:
        error(f"--out {exc.path}: {exc.reason}")
        return EXIT_FAILURE
    except (OSError, ImportError) as exc:
        error(_one_line(exc))
        return EXIT_FAILURE


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        name = f"{exc.filename}: " if exc.filename else ""
        return f"{name}{exc.strerror}"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
