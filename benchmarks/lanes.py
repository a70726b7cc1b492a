"""A Monte Carlo of the 60 s paper scenario on the core's SIMD lanes.

Runs ``--samples`` runs of ``paper`` (true mass and yaw inertia +-30 %,
initial pose +-0.05; 60 s each) on every CPU with the runs in lockstep on the
batch simulator's lanes (the default), and the first ``--alone`` of the same
samples each alone on the scalar path, alternated over ``--repeat`` rounds.
Prints the wall times, the closed-loop steps per second and the ratio per
run, checks that both give the same statuses, and counts the runs whose
metrics differ by more than 1e-9 relative (a run whose differentiator
switches sign on a rounding difference of the lanes' kernels drifts apart).

Usage::

    python benchmarks/lanes.py                    # 1000 runs, 200 of them alone
    python benchmarks/lanes.py --samples 128 --alone 128 --repeat 3
    python benchmarks/lanes.py --record    # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/lanes.txt``; with ``--record`` also into the ``lanes`` block
of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import time
from collections.abc import Iterator

import numpy as np
import pandas as pd
import provenance  # benchmarks/, the script's own directory
from omnictrl.experiments import engine
from omnictrl.experiments.engine import ThreadExecutor
from omnictrl.experiments.montecarlo import monte_carlo
from omnictrl.experiments.variations import parse_variation

VARIATIONS = ("plant.m=30%", "plant.Iv=30%", "initial.q=0.05")


@contextlib.contextmanager
def each_alone(alone: bool) -> Iterator[None]:
    """Within it, with ``alone``, the engine runs every run alone on the scalar path."""
    keep = engine._lanes_apply
    if alone:
        engine._lanes_apply = lambda options: False  # type: ignore[assignment]
    try:
        yield
    finally:
        engine._lanes_apply = keep  # type: ignore[assignment]


def differences(a: pd.DataFrame, b: pd.DataFrame) -> tuple[np.ndarray, float, str]:
    """Per row of ``b``, the largest relative difference of the float columns
    of ``a`` and ``b`` (``wall_s`` aside, non-finite values skipped); the
    largest of all and its column."""
    worst, where = 0.0, ""
    per_run = np.zeros(len(b))
    for col in a.columns:
        if col != "wall_s" and pd.api.types.is_float_dtype(a[col]):
            x, y = a[col].to_numpy(), b[col].to_numpy()
            ok = np.isfinite(x) & np.isfinite(y)
            with np.errstate(invalid="ignore"):
                rel = np.where(ok, np.abs(x - y) / np.maximum(np.abs(y), 1e-300), 0.0)
            per_run = np.maximum(per_run, rel)
            if rel.max(initial=0.0) > worst:
                worst, where = float(rel.max()), col
    return per_run, worst, where


def _study(samples: int, *, lanes: bool) -> tuple[float, object]:
    """Wall time and result of the study, on lanes or each run alone."""
    with each_alone(not lanes):
        start = time.perf_counter()
        result = monte_carlo(
            "paper",
            samples=samples,
            variations=[parse_variation(v) for v in VARIATIONS],
            seed=1,
            executor=ThreadExecutor(),
        )
        return time.perf_counter() - start, result


def main() -> None:
    """Command-line entry point: time the study, print and keep the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000, help="runs on lanes (default 1000)")
    parser.add_argument("--alone", type=int, default=200, help="runs alone (default 200)")
    parser.add_argument("--repeat", type=int, default=2, help="rounds (default 2)")
    provenance.run_recorded("lanes", parser, _run)


def _run(args: argparse.Namespace) -> None:
    """Time the study on lanes and alone, and print the figures."""
    steps = 60_000 + 1
    cpus = os.cpu_count() or 1
    _study(8, lanes=True)  # warm-up
    on_lanes: list[float] = []
    alone: list[float] = []
    for _ in range(args.repeat):
        t, lanes_result = _study(args.samples, lanes=True)
        on_lanes.append(t)
        t, alone_result = _study(args.alone, lanes=False)
        alone.append(t)
    a = lanes_result.samples().head(args.alone)  # type: ignore[attr-defined]
    b = alone_result.samples()  # type: ignore[attr-defined]
    assert list(a["status"]) == list(b["status"]), "statuses differ"
    per_run, worst, where = differences(a, b)
    beyond = int(np.sum(per_run > 1e-9))
    t_lanes, t_alone = statistics.median(on_lanes), statistics.median(alone)
    per_lanes, per_alone = t_lanes / args.samples, t_alone / args.alone
    print(
        f"Monte Carlo of 'paper', 60 s runs ({', '.join(VARIATIONS)}), {cpus} threads, "
        f"median of {args.repeat} rounds"
    )
    print(f"{'path':<28}{'runs':>6}{'wall s':>9}{'ms/run':>9}{'M steps/s':>11}")
    for name, n, t in (
        ("on lanes", args.samples, t_lanes),
        ("each run alone", args.alone, t_alone),
    ):
        print(f"{name:<28}{n:>6}{t:>9.2f}{1e3 * t / n:>9.2f}{n * steps / t / 1e6:>11.2f}")
    print(
        f"lanes / alone, per run: {per_alone / per_lanes:.2f}x; "
        f"{args.samples} runs on lanes in {t_lanes:.2f} s"
    )
    print(
        f"same statuses; metrics of {len(b) - beyond} of {len(b)} runs within 1e-9 relative "
        f"(median {np.median(per_run):.1e}); {beyond} beyond, the largest {worst:.1e} in {where}"
    )


if __name__ == "__main__":
    main()
