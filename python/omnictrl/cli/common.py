"""What every subcommand shares: scenario and output arguments, messages, progress.

Only the :mod:`omnictrl.cli` package parses arguments or names a flag; the
library below it raises :class:`~omnictrl.ConfigError` naming its own
parameters (``samples``, ``grid``), which :func:`flag_message` turns into the
flag the user typed. Likewise a command that runs on a chosen plant offers
``--plant`` with the names of :data:`PLANTS`, and :func:`plant_named` turns
the name into the :class:`~omnictrl.run.plants.Plant` object the library
takes (the only place that knows which object a name stands for).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

from ..errors import ConfigError
from ..run.plants import RIGID_BODY, Plant
from ..scenario import Scenario, load_scenario

__all__ = [
    "EXIT_CONFIG",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "LOG_CHOICES",
    "PLANTS",
    "add_output_arguments",
    "add_overrides_argument",
    "add_scenario_arguments",
    "default_out",
    "error",
    "flag_message",
    "load_scenario_args",
    "parse_log",
    "plant_named",
    "progress_bar",
    "scenario_inputs",
    "warn",
]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_CONFIG = 2
#: 128 + SIGINT, as a shell reports a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130

#: ``--log`` values besides a whole number k (every k-th row).
LOG_CHOICES = ("full", "none")

#: The values of ``--plant``: the core's rigid-body model, the MuJoCo robot.
PLANTS: tuple[str, ...] = ("ideal", "mujoco")

_SCENARIO_HELP = "built-in scenario name or TOML file"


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


def add_output_arguments(
    parser: argparse.ArgumentParser, *, default: str, log: bool = False
) -> None:
    """Add ``--out DIR``, ``--force`` and, for commands that write a trajectory, ``--log``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser; ``args.out`` (Path or None), ``args.force``
        and ``args.log`` are then set.
    default : str
        How the default folder is named, for the help text.
    log : bool, optional
        Whether to add ``--log``.
    """
    parser.add_argument(
        "--out",
        "-o",
        type=_out_path,
        default=None,
        metavar="DIR",
        help=f"output folder (default {default}); it must not exist or be empty",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help=(
            "replace DIR if omnictrl wrote it and it holds nothing else (never the "
            "current or a home folder, nor one holding an input)"
        ),
    )
    if log:
        parser.add_argument(
            "--log",
            default="full",
            metavar="{full,none,K}",
            help=(
                "trajectory files: every row (full, the default), every K-th row "
                "(K a whole number >= 1) or none"
            ),
        )


def _out_path(text: str) -> Path:
    """``--out``: a folder name; an empty one is refused (it would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path is not an output folder")
    return Path(text)


def parse_log(text: str) -> int:
    """The row stride of ``--log``: 1 for ``full``, 0 for ``none``, k for a number.

    Parameters
    ----------
    text : str
        The ``--log`` value.

    Returns
    -------
    int
        The stride (0: no trajectory files).

    Raises
    ------
    ConfigError
        For anything else.
    """
    if text == "full":
        return 1
    if text == "none":
        return 0
    try:
        stride = int(text)
    except ValueError:
        stride = 0
    if stride < 1 or str(stride) != text.strip():
        raise ConfigError(
            f"--log {text!r}: allowed values: full, none, or a whole number >= 1", "--log"
        )
    return stride


def plant_named(name: str) -> Plant:
    """The plant a ``--plant`` value names.

    Parameters
    ----------
    name : str
        One of :data:`PLANTS`.

    Returns
    -------
    Plant
        :data:`~omnictrl.run.plants.RIGID_BODY` for ``"ideal"``,
        ``omnictrl.mujoco.MujocoPlant()`` (default model options) for
        ``"mujoco"``; MuJoCo itself is imported only when a run starts.

    Raises
    ------
    ConfigError
        With field ``"plant"`` for any other name.
    """
    if name == "ideal":
        return RIGID_BODY
    if name == "mujoco":
        from ..mujoco.loop_plant import MujocoPlant

        return MujocoPlant()
    raise ConfigError(f"plant {name!r}: allowed values: {', '.join(PLANTS)}", "plant")


def default_out(scenario: Scenario, suffix: str = "") -> Path:
    """The default output folder of a command: ``out/<scenario name><suffix>``.

    Parameters
    ----------
    scenario : Scenario
        The scenario the command runs.
    suffix : str, optional
        E.g. ``"-compare"``.

    Returns
    -------
    Path
    """
    name = "".join(c if c.isalnum() or c in "-_." else "_" for c in scenario.name) or "scenario"
    return Path("out") / f"{name.lstrip('.') or 'scenario'}{suffix}"


def scenario_inputs(args: argparse.Namespace) -> list[Path]:
    """Files a command reads: its scenario file, if it names one.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``scenario``.

    Returns
    -------
    list of Path
    """
    path = Path(str(getattr(args, "scenario", "")))
    return [path] if path.is_file() else []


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


def error(message: str) -> None:
    """Print ``omnictrl: error: message`` on stderr."""
    print(f"omnictrl: error: {message}", file=sys.stderr)


def warn(messages: Sequence[str]) -> None:
    """Print each message as ``omnictrl: warning: ...`` on stderr."""
    for message in messages:
        print(f"omnictrl: warning: {message}", file=sys.stderr)


def flag_message(exc: ConfigError, flags: Mapping[str, str]) -> str:
    """The message of a library error with its parameter named as the user's flag.

    Parameters
    ----------
    exc : ConfigError
        The error; its ``field`` is a library parameter (``"samples"``) or a
        scenario field (``"plant.m"``).
    flags : Mapping of str to str
        Library parameter -> flag (``{"samples": "--samples"}``).

    Returns
    -------
    str
    """
    message = str(exc)
    flag = flags.get(exc.field)
    if flag is not None and message.startswith(exc.field):
        return flag + message[len(exc.field) :]
    return message


@contextmanager
def progress_bar(description: str, total: int) -> Iterator[Callable[..., None]]:
    """A progress bar on stderr (only on a terminal) for ``total`` units of work.

    Parameters
    ----------
    description : str
        What is counted (``"runs"``).
    total : int
        How many.

    Yields
    ------
    callable
        ``update(done, total, note="")``, to pass as a study's ``progress``;
        a note (the best value so far) is shown after the description.
    """
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    console = Console(file=sys.stderr)
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task(description, total=total)

        def update(done: int, of: int, note: str = "") -> None:
            text = f"{description} ({note})" if note else description
            bar.update(task, completed=done, total=of, description=text)

        yield update
