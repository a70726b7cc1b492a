"""``omnictrl identify --plant mujoco``: the MuJoCo robot's model by least squares.

Importing this module does not import MuJoCo.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from .common import add_overrides_argument

if TYPE_CHECKING:
    pass

__all__ = ["add"]


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``identify`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers
        The subcommands of ``omnictrl``.
    """
    p = sub.add_parser(
        "identify",
        help="identify a1, a2, a3 and B of the MuJoCo robot by least squares",
        description=(
            "Drive the MuJoCo robot of a scenario (default: paper) open loop with "
            "seeded excitation torques, fit V' = A1 V + F(V) + B tau to the sampled "
            "body velocities by least squares and print the fit against the corrected "
            "model's formulas with relative errors."
        ),
    )
    p.add_argument(
        "scenario",
        metavar="NAME_OR_FILE",
        nargs="?",
        default="paper",
        help="built-in scenario name or TOML file whose robot to identify (default: paper)",
    )
    add_overrides_argument(p, example="--set plant.c=0.05")
    p.add_argument("--plant", choices=("mujoco",), default="mujoco", help="plant (mujoco)")
    p.add_argument("--duration", type=float, default=30.0, help="experiment length, s (default 30)")
    p.add_argument(
        "--excitation",
        choices=("multisine", "prbs"),
        default="multisine",
        help="excitation torques (default multisine)",
    )
    p.add_argument(
        "--amplitude", type=float, default=0.4, help="peak excitation torque, N m (default 0.4)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the excitation (default 0)")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the result as JSON")
    p.add_argument(
        "--tolerance",
        type=float,
        metavar="REL",
        help="exit with status 1 if an entry of B is off by more than REL (e.g. 0.1)",
    )
    p.set_defaults(func=_identify)


def _identify(args: argparse.Namespace) -> int:
    """Run ``omnictrl identify``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of :func:`add_identify`.

    Returns
    -------
    int
        0, or 1 if ``--tolerance`` is given and exceeded.
    """
    from ..mujoco.identify import identify
    from ..scenario import load_scenario

    scenario = load_scenario(args.scenario, overrides=args.overrides)
    if not args.duration > 1.0:
        raise ConfigError(f"--duration = {args.duration}: allowed range: > 1 s", "duration")
    result = identify(
        scenario,
        duration=float(args.duration),
        dt=float(scenario.sim.dt),
        kind=args.excitation,
        amplitude=float(args.amplitude),
        seed=int(args.seed),
    )
    print(f"scenario {scenario.name}: " + result.summary())
    print(f"MuJoCo wall time {result.wall_time:.2f} s for {result.duration:g} s simulated")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result.to_dict(), indent=2) + "\n", encoding="utf-8")
    if args.tolerance is not None and result.max_B_error() > args.tolerance:
        print(
            f"omnictrl: B is off by up to {100 * result.max_B_error():.2f} % "
            f"(tolerance {100 * args.tolerance:g} %)",
            file=sys.stderr,
        )
        return 1
    return 0
