"""Worst-case step time on the host: single controller steps, f32 and f64.

Builds and runs the ``step_latency`` bench of the core (``cargo bench -p
omnictrl-core --bench step_latency``, the bench profile: thin LTO, one
codegen unit, no ``target-cpu``): every controller step of the paper's closed
loop timed on its own with ``std::time::Instant``, 10^6 per precision, f32
and f64 in alternating blocks of 1000 steps, and an empty timer bracket
after each pair of blocks. Runs it ``--runs`` times (default 3) and prints
the median over the runs of each figure (p50, p99, p99.9, max and mean, in
ns), the f64/f32 ratios, and p50 less the timer's own p50.

Usage::

    python benchmarks/step_latency.py                  # 3 runs of 10^6 steps
    python benchmarks/step_latency.py --runs 5 --steps 100000
    python benchmarks/step_latency.py --record   # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/step_latency.txt``; with ``--record`` also into the
``step_latency`` block of ``benchmarks/README.md``.

About 15 s per run after the build. On a shared machine the max is
whatever preemption the run met, and is not reproducible.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
from pathlib import Path

import provenance  # benchmarks/, the script's own directory

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ("p50", "p99", "p99.9", "max", "mean")
ROWS = ("f32", "f64", "timer")


def one_run(steps: int) -> dict[str, list[float]]:
    cmd = ["cargo", "bench", "-q", "-p", "omnictrl-core", "--bench", "step_latency"]
    done = subprocess.run(
        [*cmd, "--", "--steps", str(steps)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    figures: dict[str, list[float]] = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if parts and parts[0] in ROWS:
            # what, n, p50, p99, p99.9, max, mean
            figures[parts[0]] = [float(x) for x in parts[2:7]]
    if set(figures) != set(ROWS):
        raise SystemExit(f"unexpected output:\n{done.stdout}{done.stderr}")
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1_000_000, help="timed steps per precision")
    provenance.run_recorded("step_latency", parser, _run)


def _run(args: argparse.Namespace) -> None:
    """Run the bench ``--runs`` times and print the medians."""
    rustc = subprocess.run(["rustc", "-V"], capture_output=True, text=True, check=True).stdout
    load = os.getloadavg()[0]
    print(f"machine: {provenance.cpu_model()}, {os.cpu_count()} logical CPUs, load {load:.1f}")
    print(f"toolchain: {rustc.strip()}; bench profile, no target-cpu")
    runs = []
    for i in range(args.runs):
        runs.append(one_run(args.steps))
        f = runs[-1]
        print(
            f"run {i + 1}: p50 f32 {f['f32'][0]:.0f} f64 {f['f64'][0]:.0f}, "
            f"max f32 {f['f32'][3]:.0f} f64 {f['f64'][3]:.0f} ns"
        )
    med = {
        row: [statistics.median(r[row][c] for r in runs) for c in range(len(COLUMNS))]
        for row in ROWS
    }
    print()
    print(f"median of {args.runs} runs, {args.steps} timed steps per precision per run, ns:")
    print()
    print("| | " + " | ".join(COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    labels = {"timer": "timer (empty bracket)"}
    for row in ROWS:
        cells = " | ".join(f"{x:.0f}" for x in med[row])
        print(f"| {labels.get(row, row)} | {cells} |")
    ratio = [a / b for a, b in zip(med["f64"], med["f32"], strict=True)]
    print("| f64 / f32 | " + " | ".join(f"{x:.2f}" for x in ratio) + " |")
    print()
    timer = med["timer"][0]
    print(
        f"p50 less the timer's p50 ({timer:.0f} ns): "
        f"f32 {med['f32'][0] - timer:.0f} ns, f64 {med['f64'][0] - timer:.0f} ns"
    )


if __name__ == "__main__":
    main()
