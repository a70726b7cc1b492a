"""``omnictrl faults``: what each fault does to each controller, cell by cell."""

from __future__ import annotations

import argparse

from ..experiments.faults import DEFAULT_FAULT_CONTROLLERS, DEFAULT_SIZES, fault_study
from ..output.study_reports import write_faults
from ..scenario.faults import FAULT_KINDS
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
    "faults": "--fault",
    "controllers": "--controllers",
    "samples": "--samples",
    "seed": "--seed",
    "start": "--start",
    "band": "--band",
    "plant": "--plant",
    **EXECUTOR_FLAGS,
}


def _kinds_help() -> str:
    return "; ".join(
        f"{name} ({k.doc}; {','.join(f'{s:g}' for s in DEFAULT_SIZES[name])}"
        f"{' ' + k.unit if k.unit else ''})"
        for name, k in FAULT_KINDS.items()
    )


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl faults``."""
    p = sub.add_parser(
        "faults",
        help="inject faults of several sizes and see which controller survives them",
        description=(
            "Fault study: for every --fault at each of its sizes and every controller, "
            "run the scenario --samples times (each with its own seed) with the fault "
            "from --start on, and write into DIR: faults.csv and .parquet (one row per "
            "cell: the share of runs that held the bounds with its 95 %% interval, the "
            "peak true error after the fault, the time to recover into --band, what the "
            "controller flagged), runs.csv and .parquet (one row per run), faults.md, "
            "faults.json, scenario.toml, heatmaps.png and report.html. Faults and their "
            f"default sizes: {_kinds_help()}."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument(
        "--fault",
        action="append",
        default=None,
        dest="faults",
        metavar="NAME[=S1,S2,...]",
        help=(
            "a fault and its sizes, e.g. delay=5,20 or pulse (its default sizes); "
            "repeatable (default: every fault the plant takes)"
        ),
    )
    p.add_argument(
        "--controllers",
        default=",".join(DEFAULT_FAULT_CONTROLLERS),
        help=f"controllers, comma-separated ({','.join(DEFAULT_FAULT_CONTROLLERS)})",
    )
    p.add_argument("--samples", "-n", type=int, default=8, help="runs per cell (8)")
    p.add_argument("--seed", type=int, default=0, help="seed of the study (0)")
    p.add_argument(
        "--start", type=float, default=None, help="when the faults start, s (a third of the run)"
    )
    p.add_argument(
        "--band",
        type=float,
        default=None,
        help="recovery band, m and rad (a tenth of the smallest controller.b1)",
    )
    p.add_argument(
        "--plant",
        choices=PLANTS,
        default="ideal",
        help="the rigid-body plant (all but slip) or MuJoCo (wheel and slip)",
    )
    add_output_arguments(p, default="out/<scenario name>-faults")
    add_executor_arguments(p)
    p.set_defaults(func=_faults, flags=_FLAGS)


def _faults(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    out, inputs = prepare(args, scenario, "-faults")
    with executor_from_args(args) as executor, progress_bar("runs", 1) as update:
        study = fault_study(
            scenario,
            faults=args.faults,
            controllers=args.controllers,
            samples=args.samples,
            seed=args.seed,
            start=args.start,
            band=args.band,
            plant=plant_named(args.plant),
            executor=executor,
            progress=update,
        )
    write(args, out, inputs, lambda folder: write_faults(study, folder), command="omnictrl faults")
    counts = ", ".join(f"{k} {v}" for k, v in study.counts().items() if v)
    cells = study.cells()
    print(f"{len(study.results)} runs in {len(cells)} cells of {scenario.name}: {counts}")
    print(f"wrote {out}")
    return EXIT_OK
