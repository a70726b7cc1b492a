"""The native core against its peers: a Numba loop and a JAX batch, on one core.

Prints, measured side by side in one run pinned to one CPU:

1. one run of ``paper`` with its full log (``benchmarks/single_run.py``):
   ``omnictrl.simulate("paper")`` (and ``omnictrl._core.simulate`` on a
   prepared config) against the Numba loop and the C loop writing the same
   columns, median of ``--runs`` alternated rounds after a warm-up, the
   Numba compile time apart, and the ratios;
2. the agreement of each peer with ``omnictrl.simulate`` on the first 2 s of
   ``paper`` (``benchmarks/peers/check.py``);
3. a Monte Carlo study of ``paper`` (true mass and yaw inertia +-30 %,
   initial pose +-0.05): closed-loop steps per second of the JAX batch of
   ``--k`` robots (``lax.scan`` over the periods, ``vmap`` over the lanes) in
   float64 and float32, against the native core on the same number of
   samples, one thread: ``_core.simulate_metrics`` in a loop over the same
   draw, ``monte_carlo(..., executor=ThreadExecutor(1))`` (its own draw
   of the same distribution, with the study's bookkeeping, on the core's
   SIMD lanes), and ``_core.simulate_batch`` on the same draw (the batch
   simulator's lanes, the best instruction set and AVX2). The paths are
   alternated over ``--repeat`` rounds; the JAX compile time is apart. The
   per-lane metrics of the JAX batch are checked against the core's.

Needs numba and jax (the ``bench`` extra: ``pip install -e ".[bench]"``, or
``make develop``), which omnictrl itself does not need, and a C compiler.

Usage::

    python benchmarks/peers.py                 # 60 s runs, K = 128
    python benchmarks/peers.py --quick         # 10 s single runs, 5 s study runs
    python benchmarks/peers.py --k 32 --repeat 3
    python benchmarks/peers.py --xla-max-isa AVX   # XLA without FMA
    python benchmarks/peers.py --record        # also into benchmarks/README.md

The output, headed by the date, the machine and the commit, goes to
``target/bench/peers.txt``; with ``--record`` also into the ``peers`` block
of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import provenance  # benchmarks/, the script's own directory

PIN_ENV = {
    "XLA_FLAGS": "--xla_force_host_platform_device_count=1 --xla_cpu_multi_thread_eigen=false",
    "OMP_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def _pin(cpu: int, xla_max_isa: str | None) -> None:
    """Run on one CPU; one thread for XLA, Numba and BLAS (before they are imported)."""
    for key, value in PIN_ENV.items():
        os.environ.setdefault(key, value)
    if xla_max_isa:
        os.environ["XLA_FLAGS"] += f" --xla_cpu_max_isa={xla_max_isa}"
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})


def _machine() -> str:
    """CPU model, CPU count and platform, one line."""
    model = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()}"


def _median_runs(functions: list[Callable[[], Any]], runs: int) -> list[list[float]]:
    """Wall times of ``runs`` rounds, each calling every function once, in order."""
    times: list[list[float]] = [[] for _ in functions]
    for _ in range(runs):
        for i, function in enumerate(functions):
            start = time.perf_counter()
            function()
            times[i].append(time.perf_counter() - start)
    return times


def _single_run(duration: float, runs: int) -> None:
    """(a) One run of ``paper`` with its full log: the core against the Numba and C loops."""
    import single_run  # benchmarks/, the script's own directory

    print("(a) ", end="")
    single_run.report(single_run.measure(duration, runs))


def _rel(a: Any, b: Any) -> float:
    import numpy as np

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def _study(duration: float, k: int, repeat: int) -> None:
    """Monte Carlo of ``paper``: JAX batch (f64, f32) against the core's study path."""
    import numpy as np
    import omnictrl
    from omnictrl import _core
    from omnictrl.experiments.engine import ThreadExecutor
    from omnictrl.experiments.montecarlo import monte_carlo, parse_variation
    from peers import jax_loop

    overrides = [f"sim.duration={duration:g}"]
    config = omnictrl.load_scenario("paper", overrides=overrides).to_config()
    n_steps = round(duration / float(config["sim"]["dt"]))
    batch = jax_loop.draw_batch(config, k, seed=0)
    variations = [parse_variation(v) for v in ("plant.m=30%", "plant.Iv=30%", "initial.q=0.05")]

    studies = {}
    compile_s = {}
    for dtype in ("float64", "float32"):
        studies[dtype] = jax_loop.Study(config, dtype)
        compile_s[dtype] = studies[dtype].compile(batch)
        studies[dtype](batch)  # warm-up

    results: dict[str, Any] = {}
    native: list[dict[str, Any]] = []

    def jax64() -> None:
        results["float64"] = studies["float64"](batch)

    def jax32() -> None:
        results["float32"] = studies["float32"](batch)

    def core_loop() -> None:
        native[:] = [_core.simulate_metrics(cfg) for cfg in batch.configs]

    lanes: list[dict[str, Any]] = []

    def core_lanes() -> None:
        lanes[:] = _core.simulate_batch(batch.configs)[0]

    def core_lanes_avx2() -> None:
        _core.simulate_batch(batch.configs, isa="avx2")

    def core_study() -> None:
        monte_carlo(
            "paper",
            samples=k,
            variations=variations,
            overrides=overrides,
            executor=ThreadExecutor(1),
        )

    names = [
        "jax vmap+scan, float64",
        "jax vmap+scan, float32",
        "core: _core.simulate_metrics loop",
        "core: monte_carlo, ThreadExecutor(1)",
        "core: _core.simulate_batch (lanes)",
        "core: _core.simulate_batch, avx2",
    ]
    functions = [jax64, jax32, core_loop, core_study, core_lanes, core_lanes_avx2]
    core_loop()  # warm-up of the core paths
    monte_carlo("paper", samples=2, variations=variations, overrides=["sim.duration=1"])
    times = _median_runs(functions, repeat)
    total = k * n_steps
    print(
        f"(b) Monte Carlo of 'paper': K = {k} robots x {duration:g} s ({n_steps} steps each, "
        f"{total:,} closed-loop steps), one thread, median of {repeat} alternated rounds"
    )
    print(f"    {'path':<40}{'median s':>10}{'min s':>10}{'steps/s':>14}{'ms/run':>9}")
    rates = []
    for name, ts in zip(names, times, strict=True):
        med = statistics.median(ts)
        rates.append(total / med)
        print(
            f"    {name:<40}{med:>10.3f}{min(ts):>10.3f}{total / med:>14,.0f}{1e3 * med / k:>9.2f}"
        )
    print(
        f"    jax trace + compile (ahead of time, apart): float64 {compile_s['float64']:.2f} s, "
        f"float32 {compile_s['float32']:.2f} s"
    )
    r64, r32, loop, study, lane, lane2 = rates
    print(
        f"    ratio core loop / jax f64: {loop / r64:.2f}, core loop / jax f32: {loop / r32:.2f}; "
        f"core study / jax f64: {study / r64:.2f}, core study / jax f32: {study / r32:.2f}"
    )
    print(
        f"    ratio core lanes / jax f64: {lane / r64:.2f}, "
        f"core lanes / jax f32: {lane / r32:.2f}; "
        f"core lanes (avx2) / jax f64: {lane2 / r64:.2f}; core lanes / core loop: {lane / loop:.2f}"
    )
    worst = max(
        _rel(a["rms_error_last"], b["rms_error_last"]) for a, b in zip(lanes, native, strict=True)
    )
    print(f"    core lanes against the core loop: rms_error_last within {worst:.1e} relative")
    core_rms = np.array([m["rms_error_last"] for m in native])
    core_err = np.array([m["tracking_error_max_abs"] for m in native])
    core_tau = np.array([m["tau_max_abs"] for m in native])
    core_held = np.array([m["constraint_held"] for m in native])
    for dtype in ("float64", "float32"):
        res = results[dtype]
        same_held = bool(np.array_equal(res["constraint_held"], core_held))
        print(
            f"    jax {dtype} vs core, per lane (max relative): trailing-10 s RMS "
            f"{_rel(res['rms_error_last'], core_rms):.1e}, max |q - q_r| "
            f"{_rel(res['tracking_error_max_abs'], core_err):.1e}, max |tau| "
            f"{_rel(res['tau_max_abs'], core_tau):.1e}; constraint held "
            f"{'same' if same_held else 'DIFFERENT'} ({int(core_held.sum())}/{k})"
        )


def main() -> None:
    """Pin to one CPU, check the peers, then time the single run and the study."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s single runs, 5 s study runs")
    parser.add_argument("--k", type=int, default=128, help="robots in the study (default 128)")
    parser.add_argument("--runs", type=int, default=5, help="runs of the single run (default 5)")
    parser.add_argument("--repeat", type=int, default=2, help="rounds of the study (default 2)")
    parser.add_argument("--cpu", type=int, default=0, help="the CPU to run on (default 0)")
    parser.add_argument(
        "--xla-max-isa",
        metavar="ISA",
        help="limit XLA's instruction set (e.g. AVX: no FMA, the lanes then round as the core)",
    )
    provenance.run_recorded("peers", parser, _run)


def _run(args: argparse.Namespace) -> None:
    """Pin to one CPU, check the peers, then time the single run and the study."""
    _pin(args.cpu, args.xla_max_isa)

    import jax
    import numba
    import numpy as np
    import omnictrl
    from peers import check

    print(f"machine: {_machine()}; pinned to CPU {args.cpu}; XLA_FLAGS={os.environ['XLA_FLAGS']}")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
        f"jax {jax.__version__}, omnictrl {omnictrl.__version__}"
    )
    print()
    # first, so that the check does not hide the Numba loop's compile time
    _single_run(10.0 if args.quick else 60.0, args.runs)
    print()
    check.report(2.0)
    print()
    _study(5.0 if args.quick else 60.0, args.k, args.repeat)


if __name__ == "__main__":
    main()
