"""The ``omnictrl`` command line.

Subcommands::

    omnictrl run NAME_OR_FILE --out DIR [--set section.key=value ...]
                 [--plant {ideal,mujoco}] [--video]
    omnictrl scenarios
    omnictrl show NAME_OR_FILE [--set ...]
    omnictrl validate NAME_OR_FILE [--set ...] [--verbose]
    omnictrl compare NAME_OR_FILE [--controllers a,b,c] --out DIR [--set ...]
    omnictrl identify --plant mujoco [NAME_OR_FILE] [--duration S] [--set ...]

Exit status: 0 on success, 2 for an invalid scenario or command line (the
message goes to stderr and nothing is written), 1 for any other failure
(and for ``run --check`` when a claim fails). Feasibility warnings
(``omnictrl.scenario.feasibility``) go to stderr and do not change the
status.

Extending: every subcommand is a function in :data:`SUBCOMMANDS` that adds
its parser (use :func:`add_scenario_arguments` for ``NAME_OR_FILE`` and
``--set``) and sets ``func``; ``run`` simulates through
:func:`_run_simulation`, the one place that chooses the plant.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError
from ..output.files import add_output_arguments, check_out_dir, write_atomically
from ..scenario import (
    Scenario,
    builtin_scenarios,
    feasibility,
    feasibility_report,
    load_scenario,
)

if TYPE_CHECKING:
    from ..run.simulate import SimResult

__all__ = ["main"]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_CONFIG = 2

#: Files ``run`` writes (besides the figures), in the order written.
RUN_FILES = (
    "scenario.toml",
    "trajectory.csv",
    "trajectory.parquet",
    "metrics.json",
    "claims.json",
    "report.html",
)


_SCENARIO_HELP = "built-in scenario name or TOML file"


def _version() -> str:
    from .. import __version__

    return __version__


#: Adds one subcommand (its parser, arguments and ``func``) to the subcommands.
SubcommandAdder = Callable[["argparse._SubParsersAction[argparse.ArgumentParser]"], None]


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ``NAME_OR_FILE`` argument and ``--set`` overrides to a subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser; ``args.scenario`` and ``args.overrides``
        (a list of str) are then set, ready for :func:`load_scenario_args`.
    """
    p.add_argument("scenario", metavar="NAME_OR_FILE", help=_SCENARIO_HELP)
    add_overrides_argument(p)


def add_overrides_argument(
    p: argparse.ArgumentParser,
    *,
    example: str = (
        "--set plant.m=9.5 --set controller.k1=[1,1,1] --set controller.compensation=eq21"
    ),
) -> None:
    """Add the repeatable ``--set SECTION.KEY=VALUE`` option (``args.overrides``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    example : str
        The example shown in the option's help.
    """
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help=f"override one scenario value, TOML syntax (repeatable), e.g. {example}",
    )


def load_scenario_args(args: argparse.Namespace) -> Scenario:
    """The validated scenario named by ``args.scenario`` with ``args.overrides``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a subcommand set up by :func:`add_scenario_arguments`.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        If it is invalid (the command then exits with status 2).
    """
    return load_scenario(args.scenario, overrides=args.overrides)


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    run = sub.add_parser(
        "run",
        help="simulate a scenario and write its trajectory, metrics, figures and report",
        description=(
            "Validate and simulate a scenario, then write into DIR: trajectory.csv, "
            "trajectory.parquet, metrics.json, claims.json, the six figures, "
            "report.html and scenario.toml (the resolved scenario, with its seed and "
            "the package version: running it again reproduces trajectory.csv bit for "
            "bit). Feasibility warnings go to stderr. The files are written to a "
            "temporary directory and moved into place at the end, so a failure leaves "
            "no partial output."
        ),
    )
    add_scenario_arguments(run)
    add_output_arguments(run)
    run.add_argument("--check", action="store_true", help="exit with status 1 if any claim fails")
    from .mujoco import add_plant_arguments

    add_plant_arguments(run)
    run.set_defaults(func=_cmd_run)


def _add_scenarios(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    scenarios = sub.add_parser("scenarios", help="list the built-in scenarios")
    scenarios.set_defaults(func=_cmd_scenarios)


def _add_show(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    show = sub.add_parser("show", help="print a scenario as TOML with every default filled in")
    add_scenario_arguments(show)
    show.set_defaults(func=_cmd_show)


def _add_validate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    validate = sub.add_parser(
        "validate",
        help='check a scenario; prints "ok" (and any feasibility warnings) or the error',
        description=(
            'Check a scenario completely without running it. Prints "ok" on stdout, '
            "then any feasibility warnings on stderr; an invalid scenario prints the "
            "error on stderr and exits with status 2."
        ),
    )
    add_scenario_arguments(validate)
    validate.add_argument(
        "--verbose",
        "-v",
        action="store_true",
        help="also print the feasibility estimates (implied state bounds, reference torque, rates)",
    )
    validate.set_defaults(func=_cmd_validate)


def _add_compare(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..experiments.compare import add_compare_arguments

    compare = sub.add_parser(
        "compare",
        help="run several controllers (the paper's, its ablations, baselines) on one scenario",
        description=(
            "Run the selected controllers on one scenario and write into DIR: "
            "comparison.csv, comparison.md (IAE, ISE, ITAE, RMS of the last 10 s, "
            "max |q - q_r|, constraint violations, time saturated, control energy, "
            "chattering, compute time per step), three overlay figures and "
            "report.html. A controller that fails gets a note with the time and the "
            "cause; an unknown controller name exits with status 2 and writes nothing."
        ),
    )
    add_compare_arguments(compare)


def _add_montecarlo(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..experiments.montecarlo import add_montecarlo_arguments, main_montecarlo

    study = sub.add_parser(
        "montecarlo",
        help="run a scenario many times with randomly perturbed parameters",
        description=(
            "Monte Carlo robustness study: draw --samples variants of the scenario with "
            "the --vary fields perturbed at random (the controller keeps the nominal "
            "model), run them in parallel and write into DIR: samples.csv (drawn values "
            "and metrics per sample), summary.csv and summary.md (distribution of each "
            "metric, share of runs that held the bounds with its 95 %% interval), "
            "study.json, scenario.toml, three figures and report.html."
        ),
    )
    add_scenario_arguments(study)
    add_montecarlo_arguments(study)
    study.set_defaults(func=main_montecarlo)


def _add_identify(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from .mujoco import add_identify

    add_identify(sub)


def _add_sweep(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..experiments.sweep import add_sweep_arguments, main_sweep

    sweep = sub.add_parser(
        "sweep",
        help="run a scenario at every point of a grid of settings",
        description=(
            "Parameter sweep: run the scenario at every combination of the --grid "
            "values (each point validated like a scenario; an invalid point, or one "
            "that leaves its constraint set, is a row with its outcome) and write into "
            "DIR: sweep.csv (the grid values and metrics per point), sweep.md, "
            "sweep.json, scenario.toml, sweep.png (line plots for one axis, heat maps "
            "for two) and report.html."
        ),
    )
    add_scenario_arguments(sweep)
    add_sweep_arguments(sweep)
    sweep.set_defaults(func=main_sweep)


#: The subcommands, in the order of ``omnictrl --help``. Another subcommand
#: is one more function here: it adds a parser to ``sub`` and sets ``func``.
SUBCOMMANDS: list[SubcommandAdder] = [
    _add_run,
    _add_scenarios,
    _add_show,
    _add_validate,
    _add_compare,
    _add_montecarlo,
    _add_sweep,
    _add_identify,
]


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="omnictrl",
        description=(
            "Constrained trajectory-tracking control of a three-wheeled "
            "omnidirectional robot: run, show and validate scenarios, compare controllers."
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
        Exit status: 0 success, 1 failure, 2 invalid scenario or usage.
    """
    parser = _build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # usage errors (2), --help and --version (0)
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_CONFIG)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except ConfigError as exc:
        _error(str(exc))
        return EXIT_CONFIG
    except (OSError, ImportError) as exc:
        _error(str(exc))
        return EXIT_FAILURE


def _error(message: str) -> None:
    print(f"omnictrl: error: {message}", file=sys.stderr)


def _warn(messages: Sequence[str]) -> None:
    for message in messages:
        print(f"omnictrl: warning: {message}", file=sys.stderr)


# --------------------------------------------------------------------------
# scenarios, show, validate
# --------------------------------------------------------------------------


def _cmd_scenarios(args: argparse.Namespace) -> int:
    items = builtin_scenarios()
    width = max((len(n) for n in items), default=0)
    for name, description in items.items():
        print(f"{name.ljust(width)}  {description}")
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    sys.stdout.write(scenario.to_toml())
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    report = feasibility_report(scenario)
    print("ok")
    if args.verbose:
        for line in report.summary():
            print(line)
    sys.stdout.flush()
    _warn(report.warnings)
    return EXIT_OK


# --------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------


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
    from ..scenario import _load_core

    core = _load_core()
    core_version = getattr(core, "__version__", "unknown") if core is not None else "not built"
    return [
        f"Written by {command}: omnictrl {_version()}, native core {core_version}.",
        "`omnictrl run scenario.toml --out DIR` reproduces this run: the same",
        "trajectory.csv, bit for bit (the noise signals are generated from sim.seed).",
        "",
    ]


def _run_simulation(scenario: Scenario, args: argparse.Namespace) -> SimResult:
    """Simulate the scenario for ``run`` on the plant ``--plant`` (ideal or MuJoCo)."""
    from .mujoco import run_simulation

    return run_simulation(scenario, args)


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    out: Path = args.out
    problem = check_out_dir(out, force=args.force)
    if problem is not None:
        _error(problem)
        return EXIT_FAILURE

    _warn(feasibility(scenario))
    os.environ.setdefault("MPLBACKEND", "Agg")
    from ..output import report

    result = _run_simulation(scenario, args)
    metrics = result.metrics()
    claims = report.check_claims(result, metrics)

    def write(tmp: Path) -> None:
        report.write_run(
            tmp,
            scenario=scenario,
            result=result,
            metrics=metrics,
            claims=claims,
            header=run_header(),
        )

    write_atomically(out, write)
    _print_summary(scenario, out, metrics, claims)
    for line in getattr(result, "summary_lines", list)():
        print(line)
    if args.check and not all(c.passed for c in claims):
        return EXIT_FAILURE
    return EXIT_OK


def _format_value(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "n/a"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    return str(value)


def _print_summary(
    scenario: Scenario, out: Path, metrics: Mapping[str, Any], claims: Sequence[Any]
) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console(file=sys.stdout, highlight=False)
    table = Table(title=f"scenario {escape(scenario.name)}: metrics", title_justify="left")
    table.add_column("metric")
    table.add_column("value", overflow="fold")
    for key, value in metrics.items():
        table.add_row(escape(str(key)), escape(_format_value(value)))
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


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
