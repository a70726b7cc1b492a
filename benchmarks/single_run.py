"""One logged run of ``paper``: the core against a Numba loop and a C loop, on one CPU.

Times, side by side in one run pinned to one CPU (the four alternated round
by round after an untimed warm-up round, each call after a garbage
collection):

* ``omnictrl.simulate("paper")``: the public entry point (the scenario, the
  native loop with its full log, the ``SimResult``);
* ``omnictrl._core.simulate(config)`` on a config prepared beforehand;
* the Numba peer (``peers/numba_loop.py``), its compile time apart;
* the C peer (``peers/c_loop.c``, ``cc -O3 -march=native``, through ctypes).

Each writes every column ``simulate`` writes, one row per controller period,
into a new array. The script first checks that the peers compute the same
loop (their largest differences from ``omnictrl.simulate`` on the first 2 s),
then prints the medians and the ratios of each peer's time to
``omnictrl.simulate``'s (the median of the round-by-round ratios), against
the targets: at least 1.5 for the Numba loop and 1.2 for the C loop.

Needs numba (the ``bench`` extra: ``pip install -e ".[bench]"``, or ``make
develop``) and a C compiler (``cc``, or ``CC``).

Usage::

    python benchmarks/single_run.py             # 9 rounds
    python benchmarks/single_run.py --runs 15 --record
    python benchmarks/single_run.py --clock cpu  # the thread's CPU time, not the wall clock

The figures, with the date, the machine and the commit, go to
``target/bench/single_run.json`` (``--json`` for another file), which
``benchmarks/report.py`` reads; the printed output to
``target/bench/single_run.txt`` and, with ``--record``, into the
``single_run`` block of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import provenance  # benchmarks/, the script's own directory

#: One thread for every library that could start some, set before they are imported.
ONE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}

#: Each peer's time over ``omnictrl.simulate``'s must reach these.
TARGETS = {"numba": 1.5, "c": 1.2}

LABELS = {
    "simulate": "omnictrl.simulate('paper') (full log)",
    "core_simulate": "_core.simulate(config)",
    "numba": "numba loop (full log)",
    "c": "C loop, cc -O3 -march=native (full log)",
}


def pin(cpu: int) -> None:
    """Run on CPU ``cpu``, one thread for Numba, XLA's Eigen and BLAS (before they load)."""
    for key, value in ONE_THREAD.items():
        os.environ.setdefault(key, value)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})


#: The clocks ``--clock`` chooses from.
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


def measure(duration: float, runs: int, clock: str = "wall") -> dict[str, Any]:
    """Time the four paths of one logged run of ``duration`` s of ``paper``.

    Parameters
    ----------
    duration : float
        Simulated seconds.
    runs : int
        Timed rounds (each calls every path once, in turn).
    clock : {"wall", "cpu"}, optional
        The wall clock, or the CPU time of this thread (user and system:
        the log's page faults included), which other processes on a shared
        machine disturb less.

    Returns
    -------
    dict
        ``figures`` (per path: its run times, median, minimum, µs per step),
        ``ratios`` (per peer: the median of the rounds' peer / simulate and
        peer / _core.simulate), the Numba compile time, the agreement of
        the peers with the core and the shape of the log.
    """
    import numpy as np
    import omnictrl
    from omnictrl import _core
    from paper import summary, time_runs
    from peers import c_loop, check, numba_loop

    # The call users make, omnictrl.simulate("paper"), at the scenario's own duration.
    default = omnictrl.load_scenario("paper").sim.duration
    overrides = [] if duration == default else [f"sim.duration={duration:g}"]
    config = omnictrl.load_scenario("paper", overrides=overrides).to_config()
    n_steps = round(duration / float(config["sim"]["dt"]))
    compile_s = numba_loop.compile_seconds(config)
    c_loop.build()
    agreement = check.loop_agreement(min(duration, 2.0))

    paths: dict[str, Callable[[], Any]] = {
        "simulate": lambda: omnictrl.simulate("paper", overrides=overrides),
        "core_simulate": lambda: _core.simulate(config),
        "numba": lambda: numba_loop.simulate(config),
        "c": lambda: c_loop.simulate(config),
    }
    timed = time_runs(list(paths.values()), runs, warm_up=True, clock=CLOCKS[clock])
    times = dict(zip(paths, timed, strict=True))
    data = np.asarray(omnictrl.simulate("paper", overrides=overrides).data)
    ratios = {
        peer: {
            base: statistics.median(p / b for p, b in zip(times[peer], times[base], strict=True))
            for base in ("simulate", "core_simulate")
        }
        for peer in TARGETS
    }
    return {
        "scenario": "paper",
        "clock": clock,
        "duration_s": duration,
        "n_steps": n_steps,
        "rows": int(data.shape[0]),
        "columns": int(data.shape[1]),
        "figures": {name: summary(ts, n_steps) for name, ts in times.items()},
        "ratios": ratios,
        "targets": TARGETS,
        "numba_compile_s": compile_s,
        "agreement": agreement,
        "compiler": c_loop.compiler_version(),
    }


def report(result: dict[str, Any]) -> None:
    """Print :func:`measure`'s figures."""
    runs = len(result["figures"]["simulate"]["runs"])
    print(
        f"one run of 'paper' with its full log: {result['duration_s']:g} s, "
        f"{result['n_steps']} steps, {result['rows']} rows x {result['columns']} columns; "
        f"one CPU, {runs} alternated rounds, {result['clock']} clock"
    )
    agreement = result["agreement"]
    print(
        f"agreement with omnictrl.simulate on the first {agreement['duration_s']:g} s "
        "(max |diff|: pose, torque N m, whole log):"
    )
    for peer in TARGETS:
        a = agreement[peer]
        print(f"    {LABELS[peer]:<44}{a['pose']:>10.2e}{a['tau']:>10.2e}{a['log']:>10.2e}")
    print(f"    {'path':<44}{'median ms':>10}{'min ms':>10}{'us/step':>9}")
    for key, label in LABELS.items():
        f = result["figures"][key]
        print(
            f"    {label:<44}{1e3 * f['median_s']:>10.2f}{1e3 * f['min_s']:>10.2f}"
            f"{f['us_per_step']:>9.3f}"
        )
    print(f"    numba compile (first call, apart): {result['numba_compile_s']:.2f} s")
    print(f"    C compiler: {result['compiler']}")
    for peer, target in result["targets"].items():
        r = result["ratios"][peer]
        met = "met" if r["simulate"] >= target else "NOT met"
        print(
            f"    {peer} / simulate: {r['simulate']:.2f} (target >= {target:g}: {met}); "
            f"{peer} / _core.simulate: {r['core_simulate']:.2f}"
        )


def main() -> None:
    """Pin to one CPU, check the peers, time the four paths, print and keep the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="timed rounds (default 9)")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s (default 60)")
    parser.add_argument("--cpu", type=int, default=1, help="the CPU to run on (default 1)")
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="wall clock (default) or this thread's CPU time",
    )
    parser.add_argument(
        "--json",
        type=Path,
        metavar="PATH",
        help="write the figures here (default target/bench/single_run.json)",
    )

    def run(args: argparse.Namespace) -> None:
        if args.runs < 1:
            parser.error("--runs must be >= 1")
        pin(args.cpu)
        result = measure(args.duration, args.runs, args.clock)
        report(result)
        path = provenance.write_json("single_run", result, args.json)
        shown = path.relative_to(provenance.ROOT) if path.is_relative_to(provenance.ROOT) else path
        print(f"(figures in {shown})")

    provenance.run_recorded("single_run", parser, run)


if __name__ == "__main__":
    main()
