"""A Monte Carlo study on threads and on a local Dask cluster: wall time, scaling, overhead.

Runs the same study (``--samples`` samples of ``paper`` with the mass and the
yaw inertia of the true robot +-30 % and the initial pose +-0.05) on the
thread executor (every CPU) and on Dask with one and with two local worker
processes (one thread each), checks that every executor gives the same
table, and prints for each the wall time and the runs per second, the
scaling from one to two Dask workers, the Dask overhead per run (its wall
time against the threads' on as many CPUs, per run) and the round trip of a
chunk of the same tasks through an empty function (and of one task per
run, without chunks).

Usage::

    python benchmarks/dask_montecarlo.py                      # 2000 runs of 60 s
    python benchmarks/dask_montecarlo.py --samples 200 --duration 10   # a quick look
    python benchmarks/dask_montecarlo.py --record   # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/dask_montecarlo.txt``; with ``--record`` also into the
``dask_montecarlo`` block of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
import provenance  # benchmarks/, the script's own directory
from omnictrl import load_scenario
from omnictrl.experiments.engine import _Task
from omnictrl.experiments.executors import DaskExecutor, Executor, ThreadExecutor
from omnictrl.experiments.montecarlo import (
    ENVELOPE_POINTS,
    StudyResult,
    monte_carlo,
    parse_variation,
    sample_variant,
)

VARIATIONS = ["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"]
SEED = 1


def _noop(task: Any) -> None:
    """Nothing: the round trip of a chunk without its runs."""
    return None


def _study(executor: Executor, samples: int, overrides: Sequence[str]) -> tuple[StudyResult, float]:
    variations = [parse_variation(v) for v in VARIATIONS]
    start = time.perf_counter()
    study = monte_carlo(
        "paper",
        samples=samples,
        variations=variations,
        seed=SEED,
        executor=executor,
        overrides=overrides,
    )
    return study, time.perf_counter() - start


def _round_trip(executor: DaskExecutor, samples: int, overrides: Sequence[str]) -> float:
    """Wall time per chunk of mapping an empty function over the study's own tasks, s."""
    base = load_scenario("paper", overrides=list(overrides))
    variations = [parse_variation(v) for v in VARIATIONS]
    options = {"t_grid": np.linspace(0.0, base.sim.duration, ENVELOPE_POINTS)}
    tasks = [
        _Task(base, sample_variant(base, variations, seed=SEED, index=i), options)
        for i in range(samples)
    ]
    start = time.perf_counter()
    executor.map(_noop, tasks)
    wall = time.perf_counter() - start
    return wall / math.ceil(samples / executor.chunk_size_for(samples))


def main() -> None:
    """Time the study on every executor and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="runs per study (2000)")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time per run, s (default: the scenario's, 60 s)",
    )
    provenance.run_recorded("dask_montecarlo", parser, _run)


def _run(args: argparse.Namespace) -> None:
    """Time the study on every executor and print the figures."""
    overrides = [] if args.duration is None else [f"sim.duration={args.duration:g}"]
    duration = load_scenario("paper", overrides=overrides).sim.duration
    cpus = os.cpu_count() or 1
    print(
        f"Monte Carlo of 'paper': {args.samples} runs of {duration:g} s "
        f"({', '.join(VARIATIONS)}), {cpus} CPUs"
    )
    _study(ThreadExecutor(), 4, ["sim.duration=1"])  # warm-up (imports, first allocation)
    reference, wall_threads = _study(ThreadExecutor(), args.samples, overrides)
    table = reference.results.table(timing=False)
    rows: list[tuple[str, float, str]] = [(f"threads ({cpus})", wall_threads, "")]
    walls: dict[int, float] = {}
    trips: dict[int, float] = {}
    sizes: dict[int, int] = {}
    for n in (1, 2):
        start = time.perf_counter()
        with DaskExecutor.local(n) as executor:
            startup = time.perf_counter() - start
            _study(executor, 2 * n, ["sim.duration=1"])  # warm-up: the workers import omnictrl
            study, walls[n] = _study(executor, args.samples, overrides)
            trips[n] = _round_trip(executor, args.samples, overrides)
            chunk = sizes[n] = executor.chunk_size_for(args.samples)
            if n == 2:  # what chunking saves: one task per run
                single = DaskExecutor(executor.client, chunk_size=1)
                trip_single = _round_trip(single, args.samples, overrides)
        pd.testing.assert_frame_equal(study.results.table(timing=False), table)
        chunks = math.ceil(args.samples / chunk)
        rows.append(
            (
                f"dask, {n} worker{'s' if n > 1 else ''}",
                walls[n],
                f"{chunks} chunks of {chunk}; cluster start {startup:.1f} s",
            )
        )
    print(f"{'executor':<18}{'wall s':>10}{'runs/s':>10}{'ms/run':>9}  notes")
    print("-" * 76)
    for name, wall, note in rows:
        per_run = 1e3 * wall / args.samples
        print(
            f"{name:<18}{wall:>10.2f}{args.samples / wall:>10.1f}{per_run:>9.2f}  {note}".rstrip()
        )
    print("-" * 76)
    print("every executor gave the same table (timing columns aside)")
    print(f"scaling, 1 -> 2 Dask workers: {walls[1] / walls[2]:.2f}x")
    same = min(cpus, 2)
    overhead = 1e3 * (walls[same] - wall_threads) / args.samples
    print(
        f"Dask overhead per run ({same} worker{'s' if same > 1 else ''} vs {cpus} threads): "
        f"{overhead:+.2f} ms ({100 * (walls[same] / wall_threads - 1):+.1f} %)"
    )
    for n in (1, 2):
        print(
            f"empty-function round trip per chunk of {sizes[n]}, {n} worker(s): "
            f"{1e3 * trips[n]:.1f} ms ({1e3 * trips[n] / sizes[n]:.3f} ms per run)"
        )
    print(f"empty-function round trip, one run per task, 2 workers: {1e3 * trip_single:.2f} ms")


if __name__ == "__main__":
    main()
