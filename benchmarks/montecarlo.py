"""Throughput of a Monte Carlo study: the 60 s paper scenario, perturbed.

Runs the same study (``--samples`` samples of ``paper`` with the mass and the
yaw inertia of the true robot +-30 % and the initial pose +-5 cm / 0.05 rad)
with one worker thread and with every CPU, and prints the wall time, the runs
per second and the speed-up. The native core releases the GIL while it
simulates, so threads run samples in parallel.

Usage::

    python benchmarks/montecarlo.py              # 16 samples
    python benchmarks/montecarlo.py --samples 64
"""

from __future__ import annotations

import argparse
import os
import time

from omnictrl.experiments.engine import ThreadExecutor
from omnictrl.experiments.montecarlo import monte_carlo, parse_variation

VARIATIONS = ["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"]


def main() -> None:
    """Time the study with one worker and with every CPU."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=16)
    args = parser.parse_args()
    variations = [parse_variation(v) for v in VARIATIONS]
    cpus = os.cpu_count() or 1
    monte_carlo("paper", samples=2, variations=variations, overrides=["sim.duration=1"])
    times = {}
    for workers in sorted({1, cpus}):
        start = time.perf_counter()
        study = monte_carlo(
            "paper", samples=args.samples, variations=variations, executor=ThreadExecutor(workers)
        )
        times[workers] = time.perf_counter() - start
        held = study.counts()["held"]
        per_run = 1e3 * times[workers] / args.samples
        print(
            f"workers {workers}: {args.samples} runs of 60 s in {times[workers]:.2f} s "
            f"({args.samples / times[workers]:.1f} runs/s, {per_run:.1f} ms per run), "
            f"{held} held their bounds"
        )
    if cpus > 1:
        print(f"speed-up with {cpus} workers: {times[1] / times[cpus]:.2f}x")


if __name__ == "__main__":
    main()
