"""Agreement of the peers with the native core on the first seconds of ``paper``.

Runs the first ``--duration`` seconds (default 2 s) of the ``paper``
scenario through ``omnictrl.simulate`` and through each peer (the Numba loop
and the C loop with their full logs, the JAX batch of one nominal robot in float64 and float32
with the pose and torque traced), and prints the largest difference of the
pose and of the torque against the core, and for the Numba and C loops of
the whole log. The peers are baselines, not oracles: the check only shows that they
run the same loop, so that timing them against the core is a fair
comparison.

Usage::

    python benchmarks/peers/check.py
    python benchmarks/peers/check.py --duration 5
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
from omnictrl import _core

if __package__ in (None, ""):  # run as a script: make ``peers`` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from peers import c_loop, numba_loop

POSE = ("x", "y", "theta")
TAU = ("tau_1", "tau_2", "tau_3")


def _core_log(duration: float) -> tuple[np.ndarray, tuple[str, ...], dict[str, Any]]:
    result = omnictrl.simulate("paper", overrides=[f"sim.duration={duration:g}"])
    config = omnictrl.load_scenario("paper").to_config()
    return np.asarray(result.data), tuple(result.columns), config


def loop_agreement(duration: float = 2.0) -> dict[str, Any]:
    """Largest differences of the Numba and the C loop from the core over ``duration`` s.

    Parameters
    ----------
    duration : float
        Simulated time (s) from the start of ``paper``.

    Returns
    -------
    dict
        ``duration_s``, and per loop (``numba``, ``c``) a dict of the max
        absolute differences of the pose (``pose``, m or rad), the torque
        (``tau``, N m) and every column (``log``).

    Raises
    ------
    RuntimeError
        If a loop's columns are not the core's.
    """
    data, columns, config = _core_log(duration)
    if tuple(columns) != numba_loop.COLUMNS:
        msg = "the Numba and C loops' columns differ from the core's"
        raise RuntimeError(msg)
    index = {name: i for i, name in enumerate(columns)}
    pose, tau = [index[c] for c in POSE], [index[c] for c in TAU]
    out: dict[str, Any] = {"duration_s": duration}
    for tag, peer in (("numba", numba_loop), ("c", c_loop)):
        log = peer.simulate(config, duration=duration)
        out[tag] = {
            "pose": float(np.max(np.abs(log[:, pose] - data[:, pose]))),
            "tau": float(np.max(np.abs(log[:, tau] - data[:, tau]))),
            "log": float(np.max(np.abs(log - data))),
        }
    return out


def check(duration: float = 2.0, k: int = 16) -> dict[str, float]:
    """Largest differences of each peer against the core over ``duration`` s.

    Parameters
    ----------
    duration : float
        Simulated time (s) from the start of ``paper``.
    k : int
        Lanes of the drawn batch checked lane by lane (0: none).

    Returns
    -------
    dict of str to float
        ``numba_pose``, ``numba_tau``, ``numba_log``, ``c_pose``, ``c_tau``,
        ``c_log`` and ``jax_f64_pose``,
        ``jax_f64_tau``, ``jax_f32_pose``, ``jax_f32_tau`` (the nominal robot
        alone) and ``batch_f64_pose``, ``batch_f64_tau`` (every lane of a
        drawn batch of ``k`` robots against the core on its config): max
        absolute differences (m or rad for the pose, N m for the torque).
    """
    from peers import jax_loop  # imported here: the loops' check needs no JAX

    data, columns, config = _core_log(duration)
    index = {name: i for i, name in enumerate(columns)}
    pose = data[:, [index[c] for c in POSE]]
    tau = data[:, [index[c] for c in TAU]]
    out: dict[str, float] = {}
    for tag, diff in loop_agreement(duration).items():
        if isinstance(diff, dict):
            out.update({f"{tag}_{key}": value for key, value in diff.items()})
    nominal = jax_loop.Batch(
        configs=[config],
        a=np.array([jax_loop.plant_terms(config["plant"])[:3]]),
        B=jax_loop.plant_terms(config["plant"])[3][None],
        q0=np.asarray(config["initial"]["q"], dtype=np.float64)[None],
    )
    for dtype in ("float64", "float32"):
        res = jax_loop.Study(config, dtype, duration=duration, trace=True)(nominal)
        tag = "f64" if dtype == "float64" else "f32"
        out[f"jax_{tag}_pose"] = float(np.max(np.abs(res["q"][0].astype(np.float64) - pose)))
        out[f"jax_{tag}_tau"] = float(np.max(np.abs(res["tau"][0].astype(np.float64) - tau)))
    if k > 0:
        batch = jax_loop.draw_batch(config, k, seed=0)
        res = jax_loop.Study(config, "float64", duration=duration, trace=True)(batch)
        out["batch_f64_pose"] = out["batch_f64_tau"] = 0.0
        for lane, cfg in enumerate(batch.configs):
            cfg = {**cfg, "sim": {**cfg["sim"], "duration": duration}}
            lane_data = np.asarray(_core.simulate(cfg)[0])
            dq = np.max(np.abs(res["q"][lane] - lane_data[:, [index[c] for c in POSE]]))
            dtau = np.max(np.abs(res["tau"][lane] - lane_data[:, [index[c] for c in TAU]]))
            out["batch_f64_pose"] = max(out["batch_f64_pose"], float(dq))
            out["batch_f64_tau"] = max(out["batch_f64_tau"], float(dtau))
    return out


def report(duration: float, k: int = 16) -> dict[str, float]:
    """Run :func:`check` and print its figures."""
    out = check(duration, k)
    print(f"agreement with omnictrl.simulate on the first {duration:g} s of 'paper' (max |diff|):")
    print(f"  {'peer':<22}{'pose':>12}{'torque N m':>14}{'whole log':>12}")
    for tag, name in (("numba", "numba (f64)"), ("c", "C, cc -O3 (f64)")):
        print(f"  {name:<22}{out[f'{tag}_pose']:>12.2e}{out[f'{tag}_tau']:>14.2e}", end="")
        print(f"{out[f'{tag}_log']:>12.2e}")
    for tag in ("f64", "f32"):
        print(f"  {'jax scan (' + tag + ')':<22}{out[f'jax_{tag}_pose']:>12.2e}", end="")
        print(f"{out[f'jax_{tag}_tau']:>14.2e}{'-':>12}")
    if k > 0:
        name = f"jax f64, {k} lanes"
        print(f"  {name:<22}{out['batch_f64_pose']:>12.2e}{out['batch_f64_tau']:>14.2e}{'-':>12}")
    return out


def main() -> None:
    """Print the agreement of every peer with the core."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated s (default 2)")
    parser.add_argument("--k", type=int, default=16, help="lanes of the batch check (default 16)")
    args = parser.parse_args()
    report(args.duration, args.k)


if __name__ == "__main__":
    main()
