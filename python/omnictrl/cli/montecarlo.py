"""``omnictrl montecarlo``: a scenario run many times with randomly perturbed parameters."""

from __future__ import annotations

import argparse
import threading

from ..experiments.executors import ThreadExecutor
from ..experiments.montecarlo import monte_carlo, parse_variation, spread_warnings
from ..output.study_reports import write_monte_carlo
from .common import (
    EXIT_OK,
    add_output_arguments,
    add_scenario_arguments,
    load_scenario_args,
    progress_bar,
    warn,
)
from .studies import EXECUTOR_FLAGS, add_executor_arguments, executor_from_args, prepare, write

__all__ = ["add"]

_FLAGS = {"samples": "--samples", "seed": "--seed", "variation": "--vary", **EXECUTOR_FLAGS}


def add(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``omnictrl montecarlo``."""
    p = sub.add_parser(
        "montecarlo",
        help="run a scenario many times with randomly perturbed parameters",
        description=(
            "Monte Carlo robustness study: draw --samples variants of the scenario with "
            "the --vary fields perturbed at random (the controller keeps the nominal "
            "model), run them in parallel and write into DIR: samples.csv and .parquet "
            "(drawn values and metrics per sample), summary.csv and summary.md "
            "(distribution of each metric, share of runs that held the bounds with its "
            "95 % interval), study.json, scenario.toml, three figures and report.html."
        ),
    )
    add_scenario_arguments(p)
    p.add_argument("--samples", "-n", type=int, default=100, help="number of runs (100)")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="FIELD=[DIST:]SPREAD",
        help=(
            "perturb a field: plant.m=30%% (uniform, +-30 %% of nominal), "
            "plant.Iv=normal:10%% (std 10 %%), initial.q=[0.05,0.05,0.1] (absolute); repeatable"
        ),
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the study (0)")
    p.add_argument(
        "--fixed-noise-seed",
        action="store_true",
        help="keep the scenario's sim.seed in every sample (default: draw one per sample)",
    )
    add_output_arguments(p, default="out/<scenario name>-montecarlo")
    add_executor_arguments(p)
    p.set_defaults(func=_montecarlo, flags=_FLAGS)


def _import_writers() -> None:
    """Import what writing the study's files takes (pandas, Parquet, matplotlib)."""
    try:
        import matplotlib.backends.backend_agg
        import matplotlib.figure  # noqa: F401
        import pandas  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:  # the writers say what is missing
        pass


def _montecarlo(args: argparse.Namespace) -> int:
    scenario = load_scenario_args(args)
    out, inputs = prepare(args, scenario, "-montecarlo")
    variations = [parse_variation(text) for text in args.vary]
    warn([m.replace("variation ", "--vary ", 1) for m in spread_warnings(scenario, variations)])
    imports = threading.Thread(target=_import_writers, name="omnictrl-imports", daemon=True)
    with (
        executor_from_args(args) as executor,
        progress_bar("samples", max(args.samples, 1)) as update,
    ):
        if isinstance(executor, ThreadExecutor):
            # The writers' imports (a second or two) go while the core runs the samples
            # (not beside a Dask cluster's scheduler, which runs in this process).
            imports.start()
        study = monte_carlo(
            scenario,
            samples=args.samples,
            variations=variations,
            seed=args.seed,
            executor=executor,
            vary_noise_seed=not args.fixed_noise_seed,
            progress=update,
        )
    if imports.is_alive():
        imports.join()
    write(
        args,
        out,
        inputs,
        lambda folder: write_monte_carlo(study, folder),
        command="omnictrl montecarlo",
    )
    counts = ", ".join(f"{k} {v}" for k, v in study.counts().items() if v)
    frac, low, high = study.held_fraction()
    print(
        f"{study.n} samples of {scenario.name}: {counts}; held {100 * frac:.1f} % "
        f"(95 % CI {100 * low:.1f}–{100 * high:.1f} %)"
    )
    print(f"wrote {out}")
    return EXIT_OK
