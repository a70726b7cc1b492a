"""Today's build against the baseline's: is a single run slower than it was?

The baseline is the newest ``v*`` tag, or, when there is none, the commit
named in ``benchmarks/baseline`` (its first line that is not a comment).
Its Python extension is built once, from a ``git worktree`` of that commit,
into ``target/bench/baseline/<commit>/`` (``cargo build --release -p
omnictrl-py`` for this machine's CPU, as ``make develop`` builds today's),
and loaded with that commit's Python package in a subprocess of its own.

Both builds then time the same calls, each in its own process pinned to one
CPU, the two processes alternated (today, baseline, baseline, today, ...)
so that a change of the machine's load affects both alike:

* ``omnictrl.simulate("paper")``: the public entry point (loading the
  scenario, the native loop with its full log, the result);
* ``omnictrl._core.simulate(config)`` on a config prepared beforehand;
* ``omnictrl.Controller("paper").step``: one controller step from Python.

Each process gives the fastest of its calls per measure; the script prints,
per measure, the median over the processes of each build, the median of the
round-by-round ratios today / baseline, and ``SLOWER`` where that ratio is
above 1.05. It is not a test: it prints and exits 0. Only what both builds
have is timed (a measure one of them lacks is skipped, and says so).

Usage::

    python benchmarks/regression.py             # 5 rounds of 5 calls
    python benchmarks/regression.py --rounds 9 --calls 7
    python benchmarks/regression.py --baseline 032078f   # another commit
    python benchmarks/regression.py --clock cpu # each worker's CPU time, not the wall clock
    python benchmarks/regression.py --record    # also into benchmarks/README.md

The figures go to ``target/bench/regression.json``, the printed output to
``target/bench/regression.txt`` and, with ``--record``, into the
``regression`` block of ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import provenance  # benchmarks/, the script's own directory

ROOT = provenance.ROOT
#: The checked-in baseline when the repository has no release tag.
BASELINE_FILE = ROOT / "benchmarks" / "baseline"
#: Where the baseline's worktree and build live.
BUILD_DIR = provenance.BENCH_DIR / "baseline"
#: A ratio today / baseline above this is flagged.
THRESHOLD = 1.05
#: The Python extension's file name inside the package (abi3, as maturin names it).
EXTENSION = "_core.abi3.so"
#: The baseline is built with ``RUSTFLAGS`` as today's extension was (``make
#: bench`` passes the Makefile's ``NATIVE``), else for this machine's CPU.
RUSTFLAGS = os.environ.get("RUSTFLAGS", "-C target-cpu=native")
#: One thread for every library that could start some (before they are imported).
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _git(*args: str) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return done.stdout.strip()


def baseline_ref(path: Path = BASELINE_FILE) -> tuple[str, str]:
    """The baseline's ref and where it came from.

    Returns
    -------
    ref : str
        The newest ``v*`` tag, else the first non-comment line of ``path``.
    source : str
        ``"tag"`` or the file's path relative to the repository.

    Raises
    ------
    SystemExit
        If there is neither a tag nor a ref in the file.
    """
    tags = _git("tag", "--list", "v*", "--sort=-v:refname").splitlines()
    if tags:
        return tags[0], "tag"
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            ref = line.split("#", 1)[0].strip()
            if ref:
                return ref, str(path.relative_to(ROOT))
    raise SystemExit(f"no v* tag and no commit in {path}: nothing to compare against")


def build_baseline(ref: str) -> Path:
    """The baseline's Python package with its extension built (once per commit).

    Parameters
    ----------
    ref : str
        A tag or commit.

    Returns
    -------
    Path
        The ``python`` folder of the baseline's worktree, for ``PYTHONPATH``.
    """
    commit = _git("rev-parse", "--short=12", f"{ref}^{{commit}}")
    home = BUILD_DIR / commit
    source = home / "src"
    package = source / "python"
    extension = package / "omnictrl" / EXTENSION
    if extension.exists():
        return package
    if not source.exists():
        home.mkdir(parents=True, exist_ok=True)
        _git("worktree", "prune")
        _git("worktree", "add", "--detach", "--force", str(source), commit)
    print(f"building the baseline's extension ({ref}, {commit}) into {home}", file=sys.stderr)
    env = {
        **os.environ,
        "RUSTFLAGS": RUSTFLAGS,
        "CARGO_TARGET_DIR": str(home / "target"),
        "PYO3_PYTHON": sys.executable,
    }
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "-p", "omnictrl-py"],
        cwd=source,
        env=env,
        check=True,
    )
    shutil.copyfile(home / "target" / "release" / "lib_core.so", extension)
    return package


# -- the timing worker: runs in a subprocess, in either build ----------------


#: The clocks ``--clock`` chooses from: the wall clock, or the worker's CPU time.
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


def _fastest(function: Callable[[], Any], calls: int, clock: Callable[[], float]) -> float:
    """Seconds on ``clock`` of the fastest of ``calls`` calls, after one untimed call."""
    function()
    best = float("inf")
    for _ in range(calls):
        start = clock()
        function()
        best = min(best, clock() - start)
    return best


def _measures() -> dict[str, Callable[[], Any]]:
    """The calls this build offers, by name (what it lacks is left out)."""
    import omnictrl

    out: dict[str, Callable[[], Any]] = {}
    out["omnictrl.simulate('paper')"] = lambda: omnictrl.simulate("paper")
    core = importlib.import_module("omnictrl._core")
    scenario = omnictrl.load_scenario("paper")
    if hasattr(core, "simulate") and hasattr(scenario, "to_config"):
        config = scenario.to_config()
        out["_core.simulate(config)"] = lambda: core.simulate(config)
    controller = getattr(omnictrl, "Controller", None)
    if controller is not None:
        ctrl = controller("paper")
        q, v = [0.4, -0.4, 0.3], [0.1, 0.1, 0.1]
        state = ctrl.init_state(q, v)
        steps = 1000

        def step_loop() -> None:
            for k in range(steps):
                ctrl.step(state, k * 1e-3, q, v)

        out[f"Controller.step x {steps} (Python)"] = step_loop
    return out


def worker(calls: int, cpu: int, clock: str) -> None:
    """Time every measure of the build on ``sys.path`` on CPU ``cpu``; print them as JSON."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})
    tick = CLOCKS[clock]
    result = {name: _fastest(function, calls, tick) for name, function in _measures().items()}
    print(json.dumps(result))


# -- the comparison -----------------------------------------------------------


def _run_worker(
    python_path: str | None, calls: int, cpu: int, clock: str, env_extra: Mapping[str, str]
) -> dict[str, float]:
    env = {**os.environ, **ONE_THREAD, **env_extra}
    env.pop("PYTHONPATH", None)
    if python_path is not None:
        env["PYTHONPATH"] = python_path
    script = str(Path(__file__).resolve())
    command = [sys.executable, script, "--worker", "--calls", str(calls), "--cpu", str(cpu)]
    command += ["--clock", clock]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    times: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return times


def compare(
    baseline_path: str, *, rounds: int, calls: int, cpu: int, clock: str = "wall"
) -> dict[str, dict[str, Any]]:
    """Alternated processes of both builds; per measure the medians and their ratio.

    Returns
    -------
    dict
        Per measure: ``today`` and ``baseline`` (lists of seconds, one per
        process), ``ratio`` (median of the round-by-round ratios).
    """
    runs: dict[str, list[dict[str, float]]] = {"today": [], "baseline": []}
    for r in range(rounds):
        order = [("today", None), ("baseline", baseline_path)]
        if r % 2:
            order.reverse()
        for name, path in order:
            runs[name].append(_run_worker(path, calls, cpu, clock, {}))
    out: dict[str, dict[str, Any]] = {}
    names = list(runs["today"][0])
    for name in names + [n for n in runs["baseline"][0] if n not in names]:
        if not all(name in run for run in runs["today"] + runs["baseline"]):
            out[name] = {"skipped": True}
            continue
        today = [run[name] for run in runs["today"]]
        base = [run[name] for run in runs["baseline"]]
        ratios = [a / b for a, b in zip(today, base, strict=True)]
        out[name] = {"today": today, "baseline": base, "ratio": statistics.median(ratios)}
    return out


def report(
    results: Mapping[str, Mapping[str, Any]], ref: str, rounds: int, calls: int, clock: str
) -> None:
    """Print the table of :func:`compare`'s results."""
    print(
        f"today against the baseline {ref}: {rounds} alternated rounds of one process per build,"
        f" each the fastest of {calls} calls, one CPU, {clock} clock"
    )
    print(f"{'measure':<38}{'today ms':>10}{'baseline ms':>13}{'ratio':>8}")
    for name, r in results.items():
        if r.get("skipped"):
            print(f"{name:<38}{'(not in both builds: skipped)':>31}")
            continue
        flag = "  SLOWER" if r["ratio"] > THRESHOLD else ""
        today, base = statistics.median(r["today"]), statistics.median(r["baseline"])
        print(f"{name:<38}{1e3 * today:>10.2f}{1e3 * base:>13.2f}{r['ratio']:>8.3f}{flag}")
    print(f"ratio: median of the rounds' today / baseline; SLOWER above {THRESHOLD:.2f}")


def main(argv: Sequence[str] | None = None) -> None:
    """Build the baseline once, time both builds alternated, print the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="processes per build (default 5)")
    parser.add_argument("--calls", type=int, default=5, help="timed calls per process (default 5)")
    parser.add_argument("--cpu", type=int, default=1, help="the CPU to pin to (default 1)")
    parser.add_argument("--baseline", help="a tag or commit instead of the default baseline")
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="wall clock (default) or each worker's CPU time",
    )
    if "--worker" in (sys.argv[1:] if argv is None else argv):
        parser.add_argument("--worker", action="store_true")
        args = parser.parse_args(argv)
        worker(args.calls, args.cpu, args.clock)
        return

    def run(args: argparse.Namespace) -> None:
        ref = args.baseline or baseline_ref()[0]
        try:
            package = build_baseline(ref)
            results = compare(
                str(package), rounds=args.rounds, calls=args.calls, cpu=args.cpu, clock=args.clock
            )
        except subprocess.CalledProcessError as exc:
            print(f"regression: {' '.join(map(str, exc.cmd))} failed:\n{exc.stderr or ''}")
            return
        report(results, ref, args.rounds, args.calls, args.clock)
        record = {"baseline": ref, "clock": args.clock, "measures": results}
        provenance.write_json("regression", record)

    provenance.run_recorded("regression", parser, run, argv)


if __name__ == "__main__":
    main()
