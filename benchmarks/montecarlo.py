"""Throughput of a Monte Carlo study: the 60 s paper scenario, perturbed.

Runs the same study (``--samples`` samples of ``paper`` with the mass and the
yaw inertia of the true robot +-30 % and the initial pose +-5 cm / 0.05 rad)
with one worker thread and with every CPU, and prints the wall time, the runs
per second and the speed-up. The native core releases the GIL while it
simulates, so threads run samples in parallel.

It times the command line's whole study, ``omnictrl montecarlo paper
--samples 1000`` (60 s runs on every CPU, its tables, figures and report
written): the process's wall time, as a user waits for it, for the paper's
scenario as it is (its samples differ in their noise seed only, which this
scenario, without noise, does not use: every sample is the same run) and
with the mass, the yaw inertia and the initial pose varied (1000 runs of
their own).

It measures the Python side of a study per run: a study of 1000 runs of
10 ms (whose closed loops cost next to nothing), the samples run as one
configuration with their per-run values and, alternated with it, as one
validated scenario each (the engine's path for any other change).

Then it times one run of the study both ways, side by side: on the logged
path (the core writes the 60,001-row log, numpy copies it and
``analysis.metrics.compute`` reduces it, ``numpy.interp`` samples the
envelope) and on the streamed path (the core accumulates the metrics and
samples the envelope while it runs, no log), alternating the two on the same
samples, and prints the per-run times and their ratio. It checks that both
paths give the same statuses and notes and metrics within 1e-12.

Usage::

    python benchmarks/montecarlo.py              # 16 samples
    python benchmarks/montecarlo.py --samples 64
    python benchmarks/montecarlo.py --paths-only --repeat 5
    python benchmarks/montecarlo.py --cli-only --repeat 3   # the command line's study
    python benchmarks/montecarlo.py --json out.json   # the figures elsewhere

The figures, with the date, the machine and the commit, go to
``target/bench/montecarlo.json`` (``--json`` for another file), which
``benchmarks/report.py`` reads (with ``--cli-only``:
``target/bench/montecarlo_cli.json``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import provenance  # benchmarks/, the script's own directory
from omnictrl.experiments import engine
from omnictrl.experiments.engine import ThreadExecutor, apply_changes, evaluate
from omnictrl.experiments.montecarlo import (
    ENVELOPE_POINTS,
    monte_carlo,
    parse_variation,
    pin_model,
    sample_variant,
)
from omnictrl.experiments.results import Outcome
from omnictrl.scenario import load_scenario

VARIATIONS = ["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"]


def _summary(times: list[float]) -> dict[str, Any]:
    """Median, minimum and mean of run times, s, and the times themselves."""
    return {
        "runs": times,
        "median_s": statistics.median(times),
        "min_s": min(times),
        "mean_s": statistics.fmean(times),
    }


def _study_throughput(samples: int) -> dict[str, Any]:
    """Time the whole study with one worker and with every CPU.

    Parameters
    ----------
    samples : int
        Runs of the study.

    Returns
    -------
    dict
        ``workers``: per worker count (a string key), the wall time ``wall_s``,
        ``per_run_s`` and ``held`` (runs that held their bounds); ``speedup``:
        the one-worker wall time over that on every CPU (None on one CPU).
    """
    variations = [parse_variation(v) for v in VARIATIONS]
    cpus = os.cpu_count() or 1
    monte_carlo("paper", samples=2, variations=variations, overrides=["sim.duration=1"])
    times: dict[int, float] = {}
    held_by: dict[int, int] = {}
    for workers in sorted({1, cpus}):
        start = time.perf_counter()
        study = monte_carlo(
            "paper", samples=samples, variations=variations, executor=ThreadExecutor(workers)
        )
        times[workers] = time.perf_counter() - start
        held = study.counts()["held"]
        held_by[workers] = int(held)
        per_run = 1e3 * times[workers] / samples
        print(
            f"workers {workers}: {samples} runs of 60 s in {times[workers]:.2f} s "
            f"({samples / times[workers]:.1f} runs/s, {per_run:.1f} ms per run), "
            f"{held} held their bounds"
        )
    speedup = times[1] / times[cpus] if cpus > 1 else None
    if speedup is not None:
        print(f"speed-up with {cpus} workers: {speedup:.2f}x")
    return {
        "samples": samples,
        "workers": {
            str(w): {"wall_s": t, "per_run_s": t / samples, "held": held_by[w]}
            for w, t in times.items()
        },
        "speedup": speedup,
        "cpus": cpus,
    }


def _cli(samples: int, repeat: int) -> dict[str, Any]:
    """Wall time of ``omnictrl montecarlo paper --samples N --out DIR``, whole processes.

    Parameters
    ----------
    samples : int
        ``--samples``.
    repeat : int
        Runs of each command, alternated.

    Returns
    -------
    dict
        Per command (``"noise seed only"``: as given; ``"varied"``: with
        ``--vary`` for each of :data:`VARIATIONS`) the command, its wall
        times and their median, s.
    """
    commands = {
        "noise seed only": [],
        "varied": [arg for v in VARIATIONS for arg in ("--vary", v)],
    }
    times: dict[str, list[float]] = {name: [] for name in commands}
    folder = Path(tempfile.mkdtemp(prefix="omnictrl-bench-"))
    base = [sys.executable, "-m", "omnictrl", "montecarlo", "paper", "--samples", str(samples)]
    try:
        for _ in range(repeat):
            for name, extra in commands.items():
                out = folder / name.replace(" ", "-")
                start = time.perf_counter()
                subprocess.run(
                    [*base, *extra, "--out", str(out), "--force"],
                    check=True,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                times[name].append(time.perf_counter() - start)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(
        f"omnictrl montecarlo paper --samples {samples} (60 s runs, {os.cpu_count()} CPUs, "
        f"tables, figures and report; {repeat} runs each, alternated):"
    )
    result = {}
    for name, extra in commands.items():
        median = statistics.median(times[name])
        print(f"  {name:<16} {median:6.2f} s (median; min {min(times[name]):.2f} s)")
        result[name] = {"args": extra, **_summary(times[name])}
    return {"samples": samples, "commands": result}


def _overhead(samples: int, repeat: int) -> dict[str, Any]:
    """Python-side time per run of a study, per-run values against a scenario per run.

    Runs of 10 ms make the closed loops' cost negligible: what is left is
    the study's own (drawing, checking, building and recording each run).

    Parameters
    ----------
    samples : int
        Runs of each study.
    repeat : int
        Studies of each kind, alternated.

    Returns
    -------
    dict
        ``per_run_values`` and ``per_scenario``: study times (s) and their
        median per run; ``ratio``: per-scenario over per-run-values (medians).
    """
    variations = [parse_variation(v) for v in VARIATIONS]
    kw: dict[str, Any] = {
        "samples": samples,
        "variations": variations,
        "overrides": ["sim.duration=0.01"],
    }
    plan = engine.plan_lanes
    times: dict[str, list[float]] = {"per_run_values": [], "per_scenario": []}
    monte_carlo("paper", **{**kw, "samples": 8})  # warm-up
    try:
        for _ in range(repeat):
            for name in times:
                engine.plan_lanes = plan if name == "per_run_values" else (lambda b, f: None)  # type: ignore[assignment]
                start = time.perf_counter()
                monte_carlo("paper", **kw)
                times[name].append(time.perf_counter() - start)
    finally:
        engine.plan_lanes = plan  # type: ignore[assignment]
    per_run = {k: 1e3 * statistics.median(v) / samples for k, v in times.items()}
    ratio = per_run["per_scenario"] / per_run["per_run_values"]
    print(
        f"Python side of a study, per run ({samples} runs of 10 ms, {repeat} studies each, "
        f"alternated): {per_run['per_run_values']:.3f} ms with per-run values, "
        f"{per_run['per_scenario']:.3f} ms with a scenario per run ({ratio:.1f}x)"
    )
    return {
        "samples": samples,
        **{k: {**_summary(v), "per_run_ms": per_run[k]} for k, v in times.items()},
        "ratio": ratio,
    }


def _worst_difference(a: Outcome, b: Outcome) -> float:
    """Largest relative difference between the float metrics of two outcomes."""
    assert (a.status, a.note) == (b.status, b.note), (a.status, a.note, b.status, b.note)
    assert a.metrics is not None and b.metrics is not None
    worst = 0.0
    for key, x in a.metrics.items():
        y = b.metrics[key]
        xs, ys = (x, y) if isinstance(x, list) else ([x], [y])
        for u, v in zip(xs, ys, strict=True):
            if isinstance(u, float) and isinstance(v, float) and u != v:
                worst = max(worst, abs(u - v) / max(abs(u), 1e-300))
            else:
                assert u == v, (key, u, v)
    return worst


def _paths(samples: int, repeat: int) -> dict[str, Any]:
    """Per-run time of the logged and the streamed path, alternated on the same samples.

    Parameters
    ----------
    samples : int
        Samples of the study.
    repeat : int
        Passes over the samples.

    Returns
    -------
    dict
        ``logged`` and ``streamed`` (run times, median, minimum and mean, s),
        ``speedup_median`` and ``speedup_min`` (logged over streamed) and
        ``max_rel_diff`` (the metrics' largest relative difference).
    """
    variations = [parse_variation(v) for v in VARIATIONS]
    base = pin_model(load_scenario("paper"))
    grid = np.linspace(0.0, base.sim.duration, ENVELOPE_POINTS)
    scenarios = []
    for i in range(samples):
        variant = sample_variant(base, variations, seed=0, index=i)
        scenarios.append(apply_changes(base, variant.changes))
    evaluate(scenarios[0], t_grid=grid)  # warm-up of both paths
    evaluate(scenarios[0], t_grid=grid, stream=False)
    logged: list[float] = []
    streamed: list[float] = []
    worst = 0.0
    for _ in range(repeat):
        for scenario in scenarios:
            start = time.perf_counter()
            a = evaluate(scenario, t_grid=grid, stream=False)
            logged.append(time.perf_counter() - start)
            start = time.perf_counter()
            b = evaluate(scenario, t_grid=grid)
            streamed.append(time.perf_counter() - start)
            worst = max(worst, _worst_difference(a, b))
            assert a.envelope is not None and b.envelope is not None
            np.testing.assert_allclose(b.envelope, a.envelope, rtol=1e-12, atol=0.0)
    runs = len(logged)
    print(
        f"one run of the study ({runs} runs per path, 60 s each, envelope of "
        f"{ENVELOPE_POINTS} points, one thread, alternated):"
    )
    print(f"{'path':<34}{'median ms':>10}{'min ms':>10}{'mean ms':>10}")
    for name, times in (
        ("logged (log + numpy metrics)", logged),
        ("streamed (metrics in the core)", streamed),
    ):
        print(
            f"{name:<34}{1e3 * statistics.median(times):>10.1f}{1e3 * min(times):>10.1f}"
            f"{1e3 * statistics.fmean(times):>10.1f}"
        )
    ratio = statistics.median(logged) / statistics.median(streamed)
    print(f"speed-up streamed / logged: {ratio:.2f}x (medians), ", end="")
    print(f"{min(logged) / min(streamed):.2f}x (minima)")
    same = "identical" if worst == 0.0 else f"within {worst:.1e} relative"
    print(f"same statuses and notes; metrics {same}")
    return {
        "samples": samples,
        "repeat": repeat,
        "envelope_points": ENVELOPE_POINTS,
        "logged": _summary(logged),
        "streamed": _summary(streamed),
        "speedup_median": ratio,
        "speedup_min": min(logged) / min(streamed),
        "max_rel_diff": worst,
    }


def main() -> None:
    """Time the command line's study, the Python side per run, the study with one worker
    and with every CPU, then the two paths of a run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=1, help="passes over the samples (paths)")
    parser.add_argument(
        "--paths-only", action="store_true", help="only the logged / streamed comparison"
    )
    parser.add_argument(
        "--cli-only", action="store_true", help="only the command line's study and the overhead"
    )
    parser.add_argument(
        "--cli-samples", type=int, default=1000, help="samples of the command line's study"
    )
    parser.add_argument(
        "--json",
        type=Path,
        metavar="PATH",
        help="write the figures here (default target/bench/montecarlo.json)",
    )
    args = parser.parse_args()
    result: dict[str, Any] = {"scenario": "paper", "variations": VARIATIONS}
    if not args.paths_only:
        result["cli"] = _cli(args.cli_samples, args.repeat)
        result["overhead"] = _overhead(1000, max(args.repeat, 3))
        print()
    if not (args.paths_only or args.cli_only):
        result["study"] = _study_throughput(args.samples)
        print()
    if not args.cli_only:
        result["paths"] = _paths(args.samples, args.repeat)
    # the command line's figures alone go to a file of their own (report.py reads montecarlo.json)
    name = "montecarlo_cli" if args.cli_only else "montecarlo"
    print(f"wrote {provenance.write_json(name, result, args.json)}")


if __name__ == "__main__":
    main()
