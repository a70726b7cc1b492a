"""The batch simulator's lanes on one core: the ``batch`` bench of the core.

Builds and runs ``cargo bench -p omnictrl-core --features simd --bench batch
-- RUNS SECONDS ROUNDS`` for this machine's CPU (``-C target-cpu=native``,
into ``target/native`` as ``make bench`` does): a Monte Carlo of the 60 s
``paper`` scenario with every run alone on the scalar path and in lockstep on
the lanes of each instruction set, f64 and f32, and prints the bench's table
(medians, closed-loop steps per second, ratio to the runs alone).

Usage::

    python benchmarks/batch.py                   # 64 runs of 60 s, 5 rounds
    python benchmarks/batch.py --runs 16 --seconds 10 --rounds 1   # a quick look
    python benchmarks/batch.py --record          # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/batch.txt``; with ``--record`` also into the ``batch`` block
of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import provenance  # benchmarks/, the script's own directory


def _run(args: argparse.Namespace) -> None:
    """Build and run the bench, printing its output."""
    env = dict(os.environ)
    if args.native:
        env["RUSTFLAGS"] = (env.get("RUSTFLAGS", "") + " -C target-cpu=native").strip()
        env["CARGO_TARGET_DIR"] = str(provenance.ROOT / "target" / "native")
    cmd = ["cargo", "bench", "-q", "-p", "omnictrl-core", "--features", "simd", "--bench", "batch"]
    cmd += ["--", str(args.runs), str(args.seconds), str(args.rounds)]
    build = "native-CPU build" if args.native else "baseline build"
    print(f"$ {' '.join(cmd)}   ({build})")
    done = subprocess.run(cmd, cwd=provenance.ROOT, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout + done.stderr)
        raise SystemExit(done.returncode)
    print(done.stdout.rstrip())


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=64, help="runs of the study (default 64)")
    parser.add_argument("--seconds", type=int, default=60, help="simulated s per run (default 60)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    parser.add_argument(
        "--baseline",
        dest="native",
        action="store_false",
        help="build for the architecture's baseline, not for this CPU",
    )
    provenance.run_recorded("batch", parser, _run)


if __name__ == "__main__":
    main()
