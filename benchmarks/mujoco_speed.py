"""Wall-clock time of the paper's 60 s scenario closed on the MuJoCo robot.

Times three things, each the median of ``--runs`` runs:

* ``closed loop``: :func:`omnictrl.mujoco.run_mujoco` without the ideal-plant
  twin and without rendering, timed around the loop itself (the controller
  at 1 ms, MuJoCo stepping in between, the disturbance applied every MuJoCo
  step, every row logged); its ratio to real time is the headline figure;
* ``MuJoCo alone``: the same number of ``mj_step`` calls replaying the
  closed loop's torques open loop (the physics without the controller and
  the Python loop);
* ``ideal plant``: ``omnictrl.simulate("paper")`` (native core, RK4).

Usage::

    python benchmarks/mujoco_speed.py                 # 3 runs
    python benchmarks/mujoco_speed.py --runs 5
    python benchmarks/mujoco_speed.py --json out.json   # the figures elsewhere

The figures, with the date, the machine and the commit, go to
``target/bench/mujoco_speed.json`` (``--json`` for another file), which
``benchmarks/report.py`` reads.
"""

from __future__ import annotations

import argparse
import gc
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import provenance  # benchmarks/, the script's own directory

# keep this directory off the path so that `import mujoco` finds the MuJoCo
# package, never a script of this directory
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import numpy as np  # noqa: E402
import omnictrl  # noqa: E402
from omnictrl.mujoco import ModelOptions, MujocoRobot, run_mujoco  # noqa: E402

SCENARIO = "paper"


def time_closed_loop(options: ModelOptions) -> tuple[float, float, np.ndarray]:
    """One closed-loop run.

    Parameters
    ----------
    options : ModelOptions
        The MuJoCo model.

    Returns
    -------
    wall : float
        Seconds spent in the loop.
    simulated : float
        Seconds simulated.
    tau : ndarray, shape (n_rows, 3)
        The torques applied, N m.
    """
    gc.collect()
    result = run_mujoco(SCENARIO, options=options, compare_ideal=False, frames=False)
    simulated = result.info["n_steps"] * result.info["dt"]
    return float(result.diagnostics["wall_time_s"]), float(simulated), np.asarray(result.vec("tau"))


def time_mujoco_alone(options: ModelOptions, tau: np.ndarray, dt: float) -> float:
    """Seconds of the ``mj_step`` calls of one run, replaying ``tau`` open loop.

    Parameters
    ----------
    options : ModelOptions
        The MuJoCo model.
    tau : ndarray, shape (n_rows, 3)
        Torque per controller period, N m.
    dt : float
        Controller period, s.

    Returns
    -------
    float
    """
    scenario = omnictrl.load_scenario(SCENARIO)
    config = scenario.to_config()
    robot = MujocoRobot(config["plant"], options=options)
    robot.place(config["initial"]["q"], config["initial"]["V"])
    substeps = round(dt / options.timestep)
    ctrl = robot.data.ctrl
    step = robot.step
    gc.collect()
    start = time.perf_counter()
    for row in tau[:-1]:
        ctrl[:3] = row
        step(substeps)
    return time.perf_counter() - start


def measure(*, runs: int) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    runs : int
        Timed runs of each item.

    Returns
    -------
    dict
        All figures (JSON-serialisable).
    """
    import mujoco

    options = ModelOptions()
    loop_times: list[float] = []
    alone_times: list[float] = []
    ideal_times: list[float] = []
    simulated = 0.0
    dt = float(omnictrl.load_scenario(SCENARIO).sim.dt)
    omnictrl.simulate(SCENARIO)  # warm-up
    for _ in range(runs):
        wall, simulated, tau = time_closed_loop(options)
        loop_times.append(wall)
        alone_times.append(time_mujoco_alone(options, tau, dt))
        gc.collect()
        start = time.perf_counter()
        omnictrl.simulate(SCENARIO)
        ideal_times.append(time.perf_counter() - start)

    def fig(times: list[float]) -> dict[str, Any]:
        median = statistics.median(times)
        return {
            "runs": times,
            "median_s": median,
            "min_s": min(times),
            "real_time_factor": simulated / median,
        }

    return {
        "scenario": SCENARIO,
        "simulated_s": simulated,
        "controller_dt_s": dt,
        "mujoco_timestep_s": options.timestep,
        "rollers": f"{options.n_rollers} {options.roller_shape} per wheel",
        "figures": {
            "closed_loop": fig(loop_times),
            "mujoco_alone": fig(alone_times),
            "ideal_plant": fig(ideal_times),
        },
        "environment": {
            "omnictrl": omnictrl.__version__,
            "mujoco": mujoco.__version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "machine": platform.machine(),
            "processor": platform.processor(),
        },
    }


def print_table(result: dict[str, Any]) -> None:
    """Print the figures as a small table."""
    print(
        f"scenario {result['scenario']!r} on MuJoCo: {result['simulated_s']:g} s simulated, "
        f"controller period {result['controller_dt_s'] * 1e3:g} ms, MuJoCo step "
        f"{result['mujoco_timestep_s'] * 1e3:g} ms, {result['rollers']}"
    )
    labels = {
        "closed_loop": "closed loop (controller + MuJoCo)",
        "mujoco_alone": "MuJoCo alone (mj_step replay)",
        "ideal_plant": "ideal plant (omnictrl.simulate)",
    }
    header = f"{'':36} {'runs':>4} {'median s':>10} {'min s':>10} {'x real time':>12}"
    print(header)
    print("-" * len(header))
    for key, label in labels.items():
        f = result["figures"][key]
        print(
            f"{label:36} {len(f['runs']):>4} {f['median_s']:>10.3f} {f['min_s']:>10.3f}"
            f" {f['real_time_factor']:>11.1f}x"
        )


def main() -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs (default 3)")
    parser.add_argument(
        "--json",
        type=Path,
        metavar="PATH",
        help="write the figures here (default target/bench/mujoco_speed.json)",
    )
    args = parser.parse_args()
    result = measure(runs=max(1, args.runs))
    print_table(result)
    print(f"wrote {provenance.write_json('mujoco_speed', result, args.json)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
