"""A fault study's cells on the core's SIMD lanes against the same runs alone.

Runs a fault study of ``paper`` (the paper's law, ``--samples`` runs per
cell that differ only by ``sim.seed``, every fault the lanes take at one
size each, ``--seconds`` long) twice per round, alternated over
``--repeat`` rounds in one process: with each cell's runs in lockstep on the
batch simulator's lanes (the default), and with every run alone on the
scalar path. Prints the median wall times, the ratio, and for each fault the
ratio of the runs' summed wall shares; checks that both give the same
statuses and counts the runs whose metrics differ by more than 1e-9
relative.

Usage::

    python benchmarks/faults_lanes.py                 # 16 runs per cell, 20 s runs
    python benchmarks/faults_lanes.py --samples 8 --seconds 10 --repeat 3
    python benchmarks/faults_lanes.py --record    # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/faults_lanes.txt``; with ``--record`` also into the
``faults_lanes`` block of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import provenance  # benchmarks/, the script's own directory
from lanes import differences, each_alone  # benchmarks/lanes.py
from omnictrl.experiments.engine import ThreadExecutor
from omnictrl.experiments.faults import FaultStudy, fault_study

#: One size of every fault the batch simulator takes, in each fault's unit.
FAULTS: dict[str, tuple[float, ...]] = {
    "delay": (10,),
    "missed": (0.5,),
    "jitter": (5e-4,),
    "encoders": (1024,),
    "dropout": (0.9,),
    "outliers": (0.2,),
    "bias": (0.05,),
    "stuck": (1.0,),
    "torque_limit": (1e-3,),
    "payload": (9.0,),
    "pulse": (10.0,),
    "reference_jump": (0.2,),
    "wheel": (0.5,),
}


def _study(samples: int, seconds: float, *, lanes: bool) -> tuple[float, FaultStudy]:
    """Wall time and result of the study, on lanes or each run alone."""
    with each_alone(not lanes):
        start = time.perf_counter()
        study = fault_study(
            "paper",
            FAULTS,
            controllers=["blf-dsc"],
            samples=samples,
            seed=1,
            overrides=[f"sim.duration={seconds:g}"],
            executor=ThreadExecutor(),
        )
        return time.perf_counter() - start, study


def main() -> None:
    """Command-line entry point: time the study, print and keep the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=16, help="runs per cell (default 16)")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated s (default 20)")
    parser.add_argument("--repeat", type=int, default=3, help="rounds (default 3)")
    provenance.run_recorded("faults_lanes", parser, _run)


def _walls(study: FaultStudy) -> dict[str, float]:
    """Each fault's summed wall shares of its runs, s, in study order."""
    out: dict[str, float] = {}
    for o in study.results.outcomes:
        fault = str(o.variant.columns["fault"])
        out[fault] = out.get(fault, 0.0) + o.wall_s
    return out


def _run(args: argparse.Namespace) -> None:
    """Time the study on lanes and alone, and print the figures."""
    cpus = os.cpu_count() or 1
    _study(2, 1.0, lanes=True)  # warm-up
    on_lanes: list[float] = []
    alone: list[float] = []
    shares: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        t, lanes_study = _study(args.samples, args.seconds, lanes=True)
        on_lanes.append(t)
        t, alone_study = _study(args.samples, args.seconds, lanes=False)
        alone.append(t)
        walls_lanes, walls_alone = _walls(lanes_study), _walls(alone_study)
        for fault, w in walls_lanes.items():
            shares.setdefault(fault, []).append(walls_alone[fault] / w)
    a, b = lanes_study.runs(), alone_study.runs()
    assert list(a["status"]) == list(b["status"]), "statuses differ"
    per_run, worst, where = differences(a, b)
    beyond = int(np.sum(per_run > 1e-9))
    t_lanes, t_alone = statistics.median(on_lanes), statistics.median(alone)
    runs = len(a)
    steps = round(args.seconds * 1e3) + 1
    print(
        f"Fault study of 'paper' (blf-dsc, {len(FAULTS)} faults at one size and no fault, "
        f"{args.samples} runs per cell, {args.seconds:g} s runs), {cpus} threads, "
        f"median of {args.repeat} rounds"
    )
    print(f"{'path':<28}{'runs':>6}{'wall s':>9}{'ms/run':>9}{'M steps/s':>11}")
    for name, t in (("cells on lanes", t_lanes), ("each run alone", t_alone)):
        print(f"{name:<28}{runs:>6}{t:>9.2f}{1e3 * t / runs:>9.2f}{runs * steps / t / 1e6:>11.2f}")
    print(f"lanes / alone: {t_alone / t_lanes:.2f}x (wall time of the whole study)")
    print("per cell, alone / lanes of the runs' wall shares (median over the rounds):")
    print("  " + ", ".join(f"{f} {statistics.median(r):.2f}x" for f, r in shares.items()))
    print(
        f"same statuses; metrics of {runs - beyond} of {runs} runs within 1e-9 relative "
        f"(median {np.median(per_run):.1e}); {beyond} beyond, the largest {worst:.1e} in {where}"
    )


if __name__ == "__main__":
    main()
