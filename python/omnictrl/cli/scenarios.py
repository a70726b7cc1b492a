"""``omnictrl scenarios``, ``show`` and ``validate``: reading scenarios without running them."""

from __future__ import annotations

import argparse
import sys

from ..scenario import builtin_scenarios, feasibility_report
from .common import EXIT_OK, add_scenario_arguments, load_scenario_args, warn

__all__ = ["add_scenarios", "add_show", "add_validate"]


def add_scenarios(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl scenarios`` (the built-in scenarios, one per line)."""
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=_scenarios)


def add_show(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl show`` (a scenario as TOML, every default filled in)."""
    p = sub.add_parser("show", help="print a scenario as TOML with every default filled in")
    add_scenario_arguments(p)
    p.set_defaults(func=_show)


def add_validate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl validate`` (check a scenario completely without running it)."""
    p = sub.add_parser(
        "validate",
        help='check a scenario; prints "ok" (and any feasibility warnings) or the error',
        description=(
            'Check a scenario completely without running it. Prints "ok" on stdout, '
            "then any feasibility warnings on stderr; an invalid scenario prints the "
            "error on stderr and exits with status 2."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--verbose",
        "-v",
        action="store_true",
        help="also print the feasibility estimates (implied state bounds, reference torque, rates)",
    )
    p.set_defaults(func=_validate)


def _scenarios(args: argparse.Namespace) -> int:
    items = builtin_scenarios()
    width = max((len(n) for n in items), default=0)
    for name, description in items.items():
        print(f"{name.ljust(width)}  {description}")
    return EXIT_OK


def _show(args: argparse.Namespace) -> int:
    sys.stdout.write(load_scenario_args(args).to_toml())
    return EXIT_OK


def _validate(args: argparse.Namespace) -> int:
    report = feasibility_report(load_scenario_args(args))
    print("ok")
    if args.verbose:
        for line in report.summary():
            print(line)
    sys.stdout.flush()
    warn(report.warnings)
    return EXIT_OK
