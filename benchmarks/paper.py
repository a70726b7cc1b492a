"""Wall-clock figures of the paper's 60 s scenario: native core against numpy.

Times three ways of running the ``paper`` scenario (60 s at dt = 1 ms, 60,000
controller periods, every row logged):

* ``omnictrl.simulate("paper")``: the public entry point, including loading
  and validating the scenario and wrapping the log in a ``SimResult``;
* ``omnictrl._core.simulate(config)`` alone, with the config dict built
  beforehand: the native loop plus the copy of the log into a numpy array.
  The difference to the first figure is the Python overhead;
* ``tests/oracle.py``: the plain-numpy transcription of the same loop (slow).

Usage::

    python benchmarks/paper.py                  # median of 5 / 5 / 3 runs
    python benchmarks/paper.py --quick          # the numpy loop once
    python benchmarks/paper.py --json out.json  # the figures elsewhere

The figures, with the date, the machine and the commit, go to
``target/bench/paper.json`` (``--json`` for another file), which
``benchmarks/report.py`` reads.
"""

from __future__ import annotations

import argparse
import gc
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
from omnictrl import _core

TESTS_DIR = Path(__file__).resolve().parents[1] / "tests"
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import oracle  # noqa: E402 - after the sys.path entry above
import provenance  # noqa: E402 - benchmarks/, the script's own directory

SCENARIO = "paper"


def time_call(function: Callable[[], Any], clock: Callable[[], float] = time.perf_counter) -> float:
    """Seconds of one call on ``clock`` (default the wall clock), after a garbage collection."""
    gc.collect()
    start = clock()
    function()
    return clock() - start


def time_runs(
    functions: list[Callable[[], Any]],
    runs: int,
    *,
    warm_up: bool,
    clock: Callable[[], float] = time.perf_counter,
) -> list[list[float]]:
    """Wall-clock times of repeated calls, the functions interleaved.

    Parameters
    ----------
    functions : list of callable
        Each called without arguments; one round calls each once, in order,
        so that a drift of the machine's load affects all alike.
    runs : int
        Number of timed rounds.
    warm_up : bool
        Make one untimed round first (imports, caches, page faults).
    clock : callable, optional
        The clock, seconds (default :func:`time.perf_counter`, the wall
        clock; :func:`time.thread_time` counts the calling thread's CPU time).

    Returns
    -------
    list of list of float
        Seconds per call: one list per function, in call order.
    """
    if warm_up:
        for function in functions:
            function()
    times: list[list[float]] = [[] for _ in functions]
    for _ in range(runs):
        for function, record in zip(functions, times, strict=True):
            record.append(time_call(function, clock))
    return times


def summary(times: list[float], n_steps: int) -> dict[str, Any]:
    """Median, minimum and per-step cost of a list of run times.

    Parameters
    ----------
    times : list of float
        Seconds per run.
    n_steps : int
        Controller periods per run.

    Returns
    -------
    dict
        ``runs`` (the times), ``median_s``, ``min_s``, ``us_per_step``
        (from the median).
    """
    median = statistics.median(times)
    return {
        "runs": times,
        "median_s": median,
        "min_s": min(times),
        "us_per_step": median / n_steps * 1e6,
    }


def measure(*, runs: int, oracle_runs: int) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    runs : int
        Timed runs of each native entry point.
    oracle_runs : int
        Timed runs of the numpy loop (it is not warmed up: one run takes
        seconds).

    Returns
    -------
    dict
        All figures (JSON-serialisable).
    """
    config = omnictrl.load_scenario(SCENARIO).to_config()
    n_steps = round(config["sim"]["duration"] / config["sim"]["dt"])

    full, core_only = time_runs(
        [lambda: omnictrl.simulate(SCENARIO), lambda: _core.simulate(config)],
        runs,
        warm_up=True,
    )

    oracle_result: dict[str, np.ndarray] = {}

    def run_oracle() -> None:
        oracle_result.update(oracle.simulate(config))

    (numpy_loop,) = time_runs([run_oracle], oracle_runs, warm_up=False)

    data, columns, _ = _core.simulate(config)
    reference = np.column_stack([oracle_result[name] for name in columns])
    max_diff = float(np.max(np.abs(np.asarray(data) - reference)))

    figures = {
        "simulate": summary(full, n_steps),
        "core_simulate": summary(core_only, n_steps),
        "numpy_oracle": summary(numpy_loop, n_steps),
    }
    simulate_median = figures["simulate"]["median_s"]
    core_median = figures["core_simulate"]["median_s"]
    oracle_median = figures["numpy_oracle"]["median_s"]
    return {
        "scenario": SCENARIO,
        "duration_s": float(config["sim"]["duration"]),
        "dt_s": float(config["sim"]["dt"]),
        "n_steps": n_steps,
        "rows": int(np.asarray(data).shape[0]),
        "columns": len(columns),
        "figures": figures,
        "python_overhead_s": simulate_median - core_median,
        "python_overhead_min_s": figures["simulate"]["min_s"] - figures["core_simulate"]["min_s"],
        "speedup_simulate": oracle_median / simulate_median,
        "speedup_core": oracle_median / core_median,
        "max_abs_diff_core_vs_oracle": max_diff,
        "environment": {
            "omnictrl": omnictrl.__version__,
            "core": _core.__version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "machine": platform.machine(),
            "system": platform.system(),
            "processor": platform.processor(),
        },
    }


def print_table(result: dict[str, Any]) -> None:
    """Print the figures as a small table."""
    print(
        f"scenario {result['scenario']!r}: {result['duration_s']:g} s at dt = "
        f"{result['dt_s'] * 1e3:g} ms, {result['n_steps']} steps, "
        f"{result['rows']} rows x {result['columns']} columns"
    )
    labels = {
        "simulate": "omnictrl.simulate (full)",
        "core_simulate": "_core.simulate only",
        "numpy_oracle": "numpy loop (tests/oracle.py)",
    }
    header = f"{'':30} {'runs':>4} {'median s':>10} {'min s':>10} {'us/step':>9}"
    print(header)
    print("-" * len(header))
    for key, label in labels.items():
        f = result["figures"][key]
        print(
            f"{label:30} {len(f['runs']):>4} {f['median_s']:>10.4f} {f['min_s']:>10.4f}"
            f" {f['us_per_step']:>9.3f}"
        )
    print("-" * len(header))
    print(
        f"{'Python overhead':30} {'':>4} {result['python_overhead_s']:>10.4f}"
        f" {result['python_overhead_min_s']:>10.4f}"
    )
    print(f"{'speed-up numpy / simulate':30} {'':>4} {result['speedup_simulate']:>9.0f}x")
    print(f"{'speed-up numpy / _core.simulate':30} {'':>4} {result['speedup_core']:>9.0f}x")
    print(f"max |core - numpy| over the log: {result['max_abs_diff_core_vs_oracle']:.3g}")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="run the numpy loop once, not 3 times")
    parser.add_argument(
        "--runs", type=int, default=5, help="timed runs of each native entry point (default 5)"
    )
    parser.add_argument(
        "--json",
        type=Path,
        metavar="PATH",
        help="write the figures here (default target/bench/paper.json)",
    )
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    result = measure(runs=args.runs, oracle_runs=1 if args.quick else 3)
    print_table(result)
    print(f"wrote {provenance.write_json('paper', result, args.json)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
