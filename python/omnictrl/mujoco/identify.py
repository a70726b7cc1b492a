"""Identification of the plant coefficients from MuJoCo data.

:func:`identify` drives the MuJoCo robot open loop with seeded excitation
torques (a multisine or a PRBS per wheel), samples the body-frame velocity
at the controller period with the torque held over each sample, and fits
``V' = A1 V + F(V) + B tau`` by least squares: ``a1, a2, a3`` and the nine
entries of ``B``. ``V'`` is the forward difference over a sample, regressed
on the velocity at the middle of the sample, which is exact to second order
for a torque held over the sample. The fit is set against the corrected
model's formulas (:func:`omnictrl.mujoco.model.plant_coefficients`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .model import ModelOptions, input_pattern, plant_coefficients

__all__ = ["Identification", "excitation", "fit_coefficients", "identify"]

FloatArray = NDArray[np.float64]

#: Excitation signals :func:`excitation` can make.
EXCITATIONS: tuple[str, ...] = ("multisine", "prbs")


def excitation(
    t: FloatArray,
    *,
    kind: str = "multisine",
    amplitude: float = 0.4,
    band: tuple[float, float] = (0.05, 2.0),
    n_tones: int = 12,
    hold: float = 0.25,
    seed: int = 0,
) -> FloatArray:
    """Seeded excitation torques for the three wheels.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    kind : {"multisine", "prbs"}
        ``"multisine"``: per wheel, ``n_tones`` sines log-spaced over
        ``band`` with random phases, scaled to the peak ``amplitude``.
        ``"prbs"``: per wheel, a random binary sequence ``+-amplitude``
        holding each level a whole number of ``hold`` periods (geometric,
        mean 2).
    amplitude : float
        Peak torque, N m.
    band : tuple of float
        Frequency band of the multisine, Hz.
    n_tones : int
        Number of sines per wheel.
    hold : float
        Base hold time of the PRBS, s.
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    ndarray, shape (n, 3)
        Torques, N m.
    """
    rng = np.random.default_rng(seed)
    t = np.asarray(t, dtype=np.float64)
    out = np.zeros((t.size, 3))
    if kind == "multisine":
        freqs = np.geomspace(band[0], band[1], n_tones)
        for i in range(3):
            # per wheel, slightly detuned so that the wheels are not collinear
            f = freqs * rng.uniform(0.9, 1.1, n_tones)
            phase = rng.uniform(0.0, 2.0 * math.pi, n_tones)
            weight = 1.0 / np.sqrt(f / f[0])  # more at low frequency: larger velocities
            sig = (weight[None, :] * np.sin(2.0 * math.pi * t[:, None] * f + phase)).sum(axis=1)
            peak = np.max(np.abs(sig)) if t.size else 1.0
            out[:, i] = amplitude * sig / (peak if peak > 0 else 1.0)
    elif kind == "prbs":
        duration = float(t[-1]) if t.size else 0.0
        for i in range(3):
            edges = [0.0]
            while edges[-1] <= duration:
                edges.append(edges[-1] + hold * rng.geometric(0.5))
            levels = rng.choice([-1.0, 1.0], size=len(edges))
            idx = np.searchsorted(np.asarray(edges), t, side="right") - 1
            out[:, i] = amplitude * levels[idx]
    else:
        raise ValueError(f"kind = {kind!r}: allowed values: {', '.join(EXCITATIONS)}")
    return out


def fit_coefficients(v: FloatArray, dv: FloatArray, tau: FloatArray) -> dict[str, Any]:
    """Least-squares fit of ``V' = A1 V + F(V) + B tau``.

    Parameters
    ----------
    v : ndarray, shape (n, 3)
        Body velocities (vx, vy, omega), (m/s, m/s, rad/s).
    dv : ndarray, shape (n, 3)
        Their derivatives, (m/s^2, m/s^2, rad/s^2).
    tau : ndarray, shape (n, 3)
        Wheel torques, N m.

    Returns
    -------
    dict
        ``a1, a2, a3`` (float), ``B`` (3x3), ``b1, b2`` (the projections of
        ``B`` on the pattern of the core's input matrix,
        :func:`omnictrl.mujoco.model.input_pattern`), ``residual_rms`` (per
        axis) and ``r2`` (coefficient of determination per axis).
    """
    v = np.asarray(v, dtype=np.float64)
    dv = np.asarray(dv, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64)
    n = v.shape[0]
    zero = np.zeros((n, 3))
    # unknowns: a1, a2, B row 0 (3), B row 1 (3) from the two translational axes
    rows_x = np.column_stack([v[:, 0], v[:, 2] * v[:, 1], tau, zero])
    rows_y = np.column_stack([v[:, 1], -v[:, 2] * v[:, 0], zero, tau])
    mat = np.vstack([rows_x, rows_y])
    rhs = np.concatenate([dv[:, 0], dv[:, 1]])
    sol_xy, *_ = np.linalg.lstsq(mat, rhs, rcond=None)
    mat_w = np.column_stack([v[:, 2], tau])
    sol_w, *_ = np.linalg.lstsq(mat_w, dv[:, 2], rcond=None)
    big_b = np.vstack([sol_xy[2:5], sol_xy[5:8], sol_w[1:4]])
    pattern = input_pattern()
    b1 = float(np.sum(big_b[:2] * pattern) / np.sum(pattern * pattern))
    b2 = float(np.mean(big_b[2]))
    pred = np.column_stack(
        [
            sol_xy[0] * v[:, 0] + sol_xy[1] * v[:, 2] * v[:, 1] + tau @ big_b[0],
            sol_xy[0] * v[:, 1] - sol_xy[1] * v[:, 2] * v[:, 0] + tau @ big_b[1],
            sol_w[0] * v[:, 2] + tau @ big_b[2],
        ]
    )
    resid = dv - pred
    var = np.var(dv, axis=0)
    r2 = 1.0 - np.mean(resid**2, axis=0) / np.where(var > 0, var, 1.0)
    return {
        "a1": float(sol_xy[0]),
        "a2": float(sol_xy[1]),
        "a3": float(sol_w[0]),
        "B": big_b,
        "b1": b1,
        "b2": b2,
        "residual_rms": np.sqrt(np.mean(resid**2, axis=0)),
        "r2": r2,
    }


@dataclass(frozen=True)
class Identification:
    """Identified coefficients against the corrected model's formulas.

    Attributes
    ----------
    fitted : dict
        ``a1, a2, a3, b1, b2, B`` from the MuJoCo data, plus
        ``residual_rms`` and ``r2``.
    expected : dict
        The same from the formulas.
    options : ModelOptions
        The model identified.
    duration, dt : float
        Length of the experiment and sample period, s.
    excitation : str
        Excitation kind.
    seed : int
        Its seed.
    velocity_range : ndarray, shape (3,)
        Largest ``|V|`` reached per axis during the experiment.
    wall_time : float
        Time the MuJoCo run took, s.
    """

    fitted: dict[str, Any]
    expected: dict[str, Any]
    options: ModelOptions
    duration: float
    dt: float
    excitation: str
    seed: int
    velocity_range: FloatArray
    wall_time: float
    extra: dict[str, Any] = field(default_factory=dict)

    def relative_error(self, name: str) -> float | FloatArray:
        """``(fitted - expected) / |expected|`` of a coefficient.

        For ``"B"`` the error of each entry relative to the largest entry of
        its row (the zero entry of row 2 has no scale of its own).
        """
        fit = np.asarray(self.fitted[name], dtype=np.float64)
        exp = np.asarray(self.expected[name], dtype=np.float64)
        if name == "B":
            scale = np.max(np.abs(exp), axis=1, keepdims=True)
            return np.asarray((fit - exp) / scale)
        return float((fit - exp) / abs(exp))

    def max_B_error(self) -> float:
        """Largest relative error of an entry of ``B`` (see :meth:`relative_error`)."""
        return float(np.max(np.abs(self.relative_error("B"))))

    def rows(self) -> list[tuple[str, float, float, float]]:
        """``(name, fitted, formula, relative error)`` for a1, a2, a3, b1, b2 and B's entries."""
        out: list[tuple[str, float, float, float]] = []
        for name in ("a1", "a2", "a3", "b1", "b2"):
            err = self.relative_error(name)
            out.append((name, float(self.fitted[name]), float(self.expected[name]), float(err)))
        big_err = np.asarray(self.relative_error("B"))
        fit_b = np.asarray(self.fitted["B"])
        exp_b = np.asarray(self.expected["B"])
        for i in range(3):
            for j in range(3):
                out.append(
                    (f"B[{i + 1},{j + 1}]", float(fit_b[i, j]), float(exp_b[i, j]), big_err[i, j])
                )
        return out

    def table(self, *, markdown: bool = False) -> str:
        """The comparison as a text (or Markdown) table."""
        rows = self.rows()
        if markdown:
            lines = [
                "| coefficient | MuJoCo fit | formula | relative error |",
                "|---|---:|---:|---:|",
            ]
            lines += [f"| {n} | {f:.5g} | {e:.5g} | {100 * r:+.2f} % |" for n, f, e, r in rows]
            return "\n".join(lines)
        head = f"{'coefficient':<12} {'MuJoCo fit':>12} {'formula':>12} {'rel. error':>11}"
        lines = [head, "-" * len(head)]
        lines += [f"{n:<12} {f:>12.5g} {e:>12.5g} {100 * r:>+10.2f}%" for n, f, e, r in rows]
        return "\n".join(lines)

    def summary(self) -> str:
        """A header line and the table."""
        o = self.options
        header = (
            f"MuJoCo identification: {o.n_rollers} {o.roller_shape} rollers per wheel, "
            f"timestep {o.timestep:g} s, solref {tuple(o.solref)}, friction {o.friction:g}; "
            f"{self.excitation} excitation (seed {self.seed}) for {self.duration:g} s, "
            f"|V| up to ({', '.join(f'{x:.3g}' for x in self.velocity_range)}); "
            f"fit R^2 = ({', '.join(f'{x:.4f}' for x in self.fitted['r2'])})"
        )
        return header + "\n" + self.table()

    def __str__(self) -> str:
        return self.summary()

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""

        def plain(d: Mapping[str, Any]) -> dict[str, Any]:
            return {
                k: (np.asarray(v).tolist() if hasattr(v, "tolist") else v) for k, v in d.items()
            }

        return {
            "fitted": plain(self.fitted),
            "expected": plain({k: self.expected[k] for k in ("a1", "a2", "a3", "b1", "b2", "B")}),
            "relative_error": {
                n: np.asarray(self.relative_error(n)).tolist()
                for n in ("a1", "a2", "a3", "b1", "b2", "B")
            },
            "options": self.options.to_dict(),
            "duration": self.duration,
            "dt": self.dt,
            "excitation": self.excitation,
            "seed": self.seed,
            "velocity_range": self.velocity_range.tolist(),
            "wall_time": self.wall_time,
        }


def _plant_of(plant: Any) -> tuple[Any, tuple[float, ...] | None, tuple[float, ...] | None]:
    """Plant parameters (and torque limits) of a scenario, name, path or plant."""
    from pathlib import Path

    from ..scenario import PlantParams, Scenario, load_scenario

    if isinstance(plant, (str, Path)):
        plant = load_scenario(plant)
    if isinstance(plant, Scenario):
        c = plant.controller
        return plant.plant, tuple(c.tau_min), tuple(c.tau_max)
    if plant is None:
        return PlantParams(), None, None
    if isinstance(plant, Mapping) and "plant" in plant:
        ctl = plant.get("controller") or {}
        lo, hi = ctl.get("tau_min"), ctl.get("tau_max")
        return (
            plant["plant"],
            tuple(lo) if lo is not None else None,
            tuple(hi) if hi is not None else None,
        )
    return plant, None, None


def identify(
    plant: Any = None,
    *,
    options: ModelOptions | None = None,
    duration: float = 30.0,
    dt: float = 1e-3,
    kind: str = "multisine",
    amplitude: float = 0.4,
    seed: int = 0,
    discard: float = 0.5,
    verbose: bool = False,
    **changes: Any,
) -> Identification:
    """Identify ``a1, a2, a3`` and ``B`` of the MuJoCo robot by least squares.

    Parameters
    ----------
    plant : Scenario, str, Path, Mapping or PlantParams, optional
        The robot: a scenario (name, file or object; its plant and torque
        limits are used), a resolved configuration, or plant parameters;
        default the paper's robot.
    options : ModelOptions, optional
        Model options.
    duration : float
        Length of the experiment, s.
    dt : float
        Sample period (the torque is held over each sample), s; a whole
        multiple of the MuJoCo time step.
    kind : {"multisine", "prbs"}
        Excitation (see :func:`excitation`).
    amplitude : float
        Peak excitation torque, N m (clipped to the torque limits).
    seed : int
        Seed of the excitation.
    discard : float
        Initial time left out of the fit, s.
    verbose : bool
        Print the comparison table.
    **changes
        :class:`ModelOptions` fields to change.

    Returns
    -------
    Identification
    """
    from .plant import MujocoRobot

    params, lo, hi = _plant_of(plant)
    opts = options if options is not None else ModelOptions()
    if changes:
        opts = opts.with_(**changes)
    substeps = round(dt / opts.timestep)
    if substeps < 1 or abs(substeps * opts.timestep - dt) > 1e-9 * dt:
        raise ValueError(
            f"dt = {dt} is not a whole multiple of the MuJoCo time step {opts.timestep}"
        )
    robot = MujocoRobot(params, options=opts, tau_min=lo, tau_max=hi)
    robot.place((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    tau = excitation(t, kind=kind, amplitude=amplitude, seed=seed)
    if lo is not None and hi is not None:
        tau = np.clip(tau, np.asarray(lo), np.asarray(hi))
    v = np.zeros((n + 1, 3))
    start = time.perf_counter()
    for k in range(n + 1):
        _q, vel = robot.state()
        v[k] = vel
        if k == n:
            break
        robot.apply(tau[k])
        robot.step(substeps)
    wall = time.perf_counter() - start
    first = min(n - 1, round(discard / dt))
    dv = (v[first + 1 :] - v[first:-1]) / dt
    vm = 0.5 * (v[first + 1 :] + v[first:-1])
    fitted = fit_coefficients(vm, dv, tau[first:-1])
    result = Identification(
        fitted=fitted,
        expected=plant_coefficients(params),
        options=opts,
        duration=float(duration),
        dt=float(dt),
        excitation=kind,
        seed=int(seed),
        velocity_range=np.max(np.abs(v), axis=0),
        wall_time=wall,
    )
    if verbose:
        print(result.summary())
    return result
