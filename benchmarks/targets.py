"""The batch simulator's lanes against their targets, side by side on one core.

A Monte Carlo of the 60 s scenarios (true mass and yaw inertia +-30 %,
initial pose +-0.05, the draw of ``benchmarks/peers/jax_loop.py``), one
thread pinned to one CPU, the paths alternated over ``--repeat`` rounds in
one process, medians:

* ``paper`` on the core's f64 lanes (``_core.simulate_batch``) and in the JAX
  peer (``vmap`` over the robots, ``lax.scan`` over the periods, float64; its
  compile time apart), and the ratio of the two;
* ``omni4`` and ``mecanum4`` (four wheels, the optimal allocation) on the
  core's f64 lanes (the JAX peer implements the three-wheeled robot only);
* ``paper`` with every run alone on the scalar path, the reference of the
  lanes' gain.

Closed-loop steps per second are ``K x n_steps / median``. With ``--cli``
the script also times ``omnictrl montecarlo paper --samples 1000`` (60 s
runs, the three variations, figures and report included) on every CPU, as
whole processes.

The f32 lanes are not reachable from Python (the binding's batch is f64);
their figure is the ``batch`` bench's (``benchmarks/batch.py``).

Needs jax (the ``bench`` extra). Usage::

    python benchmarks/targets.py                  # K = 128, 60 s runs, 3 rounds
    python benchmarks/targets.py --k 32 --duration 10 --repeat 1   # a quick look
    python benchmarks/targets.py --cli --record   # also into benchmarks/README.md
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import provenance  # benchmarks/, the script's own directory
from peers import pin

#: Targets: closed-loop steps per second on one core, and the ratio to JAX.
TARGETS = {
    "paper, f64 lanes": 5.0e6,
    "omni4, optimal, f64 lanes": 2.5e6,
    "mecanum4, optimal, f64 lanes": 2.5e6,
}
JAX_RATIO_TARGET = 4.0
CLI_TARGET_S = 8.0
VARIATIONS = ("plant.m=30%", "plant.Iv=30%", "initial.q=0.05")


def _median_rounds(functions: list[Callable[[], Any]], rounds: int) -> list[float]:
    """Median wall time of each function, the functions alternated round by round."""
    times: list[list[float]] = [[] for _ in functions]
    for _ in range(rounds):
        for ts, f in zip(times, functions, strict=True):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)
    return [statistics.median(ts) for ts in times]


def _cli_seconds(repeat: int) -> float:
    """Median wall time of the 1000-run Monte Carlo from the command line, s."""
    args = [sys.executable, "-m", "omnictrl", "montecarlo", "paper", "--samples", "1000"]
    for v in VARIATIONS:
        args += ["--vary", v]
    times = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            subprocess.run([*args, "--out", out], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _run(args: argparse.Namespace) -> None:
    cli = _cli_seconds(args.repeat) if args.cli else None  # on every CPU, before pinning
    pin(args.cpu, None)
    import omnictrl
    from omnictrl import _core
    from peers import jax_loop

    overrides = [f"sim.duration={args.duration:g}"]
    batches = {
        name: jax_loop.draw_batch(
            omnictrl.load_scenario(name, overrides=overrides).to_config(), args.k, seed=0
        )
        for name in ("paper", "omni4", "mecanum4")
    }
    n_steps = round(args.duration / float(batches["paper"].configs[0]["sim"]["dt"]))
    jax64 = jax_loop.Study(batches["paper"].configs[0], "float64")
    compile_s = jax64.compile(batches["paper"])
    alone = batches["paper"].configs[: max(1, args.k // 8)]

    def lanes(name: str) -> Callable[[], Any]:
        return lambda: _core.simulate_batch(batches[name].configs)

    functions = [
        lambda: jax64(batches["paper"]),
        lanes("paper"),
        lanes("omni4"),
        lanes("mecanum4"),
        lambda: [_core.simulate_metrics(c) for c in alone],
    ]
    for f in functions:  # warm-up
        f()
    jax_s, paper_s, omni4_s, mecanum4_s, alone_s = _median_rounds(functions, args.repeat)
    total = args.k * n_steps
    rate = {
        "jax vmap, float64": total / jax_s,
        "paper, f64 lanes": total / paper_s,
        "omni4, optimal, f64 lanes": total / omni4_s,
        "mecanum4, optimal, f64 lanes": total / mecanum4_s,
        "paper, runs alone (scalar)": len(alone) * n_steps / alone_s,
    }
    print(
        f"Monte Carlo, K = {args.k} robots x {args.duration:g} s ({n_steps} steps each), one "
        f"thread on CPU {args.cpu}, median of {args.repeat} alternated rounds "
        f"(JAX compile {compile_s:.1f} s, apart)"
    )
    print()
    print("| what | M steps/s | target | met |")
    print("|---|---:|---:|---|")
    for name, r in rate.items():
        target = TARGETS.get(name)
        shown = f"{target / 1e6:.1f}" if target else ""
        met = ("yes" if r >= target else "no") if target else ""
        print(f"| {name} | {r / 1e6:.2f} | {shown} | {met} |")
    ratio = rate["paper, f64 lanes"] / rate["jax vmap, float64"]
    met = "yes" if ratio >= JAX_RATIO_TARGET else "no"
    print(f"| paper: f64 lanes / JAX vmap f64 | {ratio:.2f}x | {JAX_RATIO_TARGET:.0f}x | {met} |")
    gain = rate["paper, f64 lanes"] / rate["paper, runs alone (scalar)"]
    print(f"| paper: f64 lanes / runs alone | {gain:.2f}x | | |")
    if cli is not None:
        met = "yes" if cli <= CLI_TARGET_S else "no"
        print(
            f"| `omnictrl montecarlo paper --samples 1000`, 3 variations, 2 CPUs, wall "
            f"| {cli:.1f} s | {CLI_TARGET_S:.0f} s | {met} |"
        )


def main(argv: list[str] | None = None) -> None:
    """Parse the arguments and measure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--k", type=int, default=128, help="robots per study (default 128)")
    parser.add_argument("--duration", type=float, default=60.0, help="run length, s")
    parser.add_argument("--repeat", type=int, default=3, help="alternated rounds (default 3)")
    parser.add_argument("--cpu", type=int, default=0, help="the CPU to run on (default 0)")
    parser.add_argument("--cli", action="store_true", help="also the 1000-run CLI study")
    provenance.run_recorded("targets", parser, _run, argv)


if __name__ == "__main__":
    main()
