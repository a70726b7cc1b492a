"""Identification of the plant coefficients from MuJoCo data.

:func:`identify` drives the MuJoCo robot open loop with seeded excitation
torques (a multisine or a PRBS per wheel), samples the body-frame velocity
at the controller period with the torque held over each sample, and fits
the velocity dynamics by least squares. ``V'`` is the forward difference
over a sample, regressed on the velocity at the middle of the sample, which
is exact to second order for a torque held over the sample.

* The kiwi (three omni wheels, the paper's robot): ``V' = A1 V + F(V) + B
  tau`` with ``a1, a2, a3`` and the nine entries of ``B``
  (:func:`fit_coefficients`), set against the corrected model's formulas
  (:func:`omnictrl.mujoco.model.plant_coefficients`).
* Any layout of N wheels: ``V' = A V + C (omega vy, -omega vx) + B tau``
  with a full 3 x 3 ``A``, the 3 x 2 Coriolis coefficients ``C`` and the
  3 x N ``B`` (:func:`fit_model`), set against the rigid-body model of the
  wheels (:func:`omnictrl.mujoco.layout.rigid_body_model`). The kiwi's
  identification carries that fit's ``A`` and ``C`` too.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .layout import Wheel, rigid_body_model
from .model import ModelOptions, input_pattern, plant_coefficients, resolve_wheels

__all__ = ["Identification", "excitation", "fit_coefficients", "fit_model", "identify"]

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
    n_channels: int = 3,
) -> FloatArray:
    """Seeded excitation torques for the wheels.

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
    n_channels : int
        Number of wheels N (the first three channels do not depend on it).

    Returns
    -------
    ndarray, shape (n, N)
        Torques, N m.
    """
    rng = np.random.default_rng(seed)
    t = np.asarray(t, dtype=np.float64)
    out = np.zeros((t.size, int(n_channels)))
    if kind == "multisine":
        freqs = np.geomspace(band[0], band[1], n_tones)
        for i in range(int(n_channels)):
            # per wheel, slightly detuned so that the wheels are not collinear
            f = freqs * rng.uniform(0.9, 1.1, n_tones)
            phase = rng.uniform(0.0, 2.0 * math.pi, n_tones)
            weight = 1.0 / np.sqrt(f / f[0])  # more at low frequency: larger velocities
            sig = (weight[None, :] * np.sin(2.0 * math.pi * t[:, None] * f + phase)).sum(axis=1)
            peak = np.max(np.abs(sig)) if t.size else 1.0
            out[:, i] = amplitude * sig / (peak if peak > 0 else 1.0)
    elif kind == "prbs":
        duration = float(t[-1]) if t.size else 0.0
        for i in range(int(n_channels)):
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


def fit_model(v: FloatArray, dv: FloatArray, tau: FloatArray) -> dict[str, Any]:
    """Least-squares fit of ``V' = A V + C (omega vy, -omega vx) + B tau``, axis by axis.

    Parameters
    ----------
    v : ndarray, shape (n, 3)
        Body velocities (vx, vy, omega), (m/s, m/s, rad/s).
    dv : ndarray, shape (n, 3)
        Their derivatives, (m/s^2, m/s^2, rad/s^2).
    tau : ndarray, shape (n, N)
        Wheel torques, N m.

    Returns
    -------
    dict
        ``A`` (3 x 3, 1/s), ``C`` (3 x 2, dimensionless), ``B`` (3 x N,
        1/(kg m) and 1/(kg m^2)), ``residual_rms`` (per axis) and ``r2``
        (coefficient of determination per axis).
    """
    v = np.asarray(v, dtype=np.float64)
    dv = np.asarray(dv, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64)
    coriolis = np.column_stack([v[:, 2] * v[:, 1], -v[:, 2] * v[:, 0]])
    regressors = np.column_stack([v, coriolis, tau])
    # scale the columns so that the solve does not depend on the units
    scale = np.sqrt(np.mean(regressors**2, axis=0))
    scale = np.where(scale > 0.0, scale, 1.0)
    sol, *_ = np.linalg.lstsq(regressors / scale, dv, rcond=None)
    sol = (sol / scale[:, None]).T  # (3, 5 + N)
    pred = regressors @ sol.T
    resid = dv - pred
    var = np.var(dv, axis=0)
    r2 = 1.0 - np.mean(resid**2, axis=0) / np.where(var > 0, var, 1.0)
    return {
        "A": sol[:, :3],
        "C": sol[:, 3:5],
        "B": sol[:, 5:],
        "residual_rms": np.sqrt(np.mean(resid**2, axis=0)),
        "r2": r2,
    }


#: Matrices whose relative error is taken against the largest entry of each row.
_ROW_SCALED: tuple[str, ...] = ("A", "B")
_SCALARS: tuple[str, ...] = ("a1", "a2", "a3", "b1", "b2")


@dataclass(frozen=True)
class Identification:
    """Identified coefficients against the corrected model's formulas.

    Attributes
    ----------
    fitted : dict
        From the MuJoCo data: ``A`` (3 x 3), ``C`` (3 x 2), ``B`` (3 x N),
        ``residual_rms`` and ``r2``; for the kiwi also ``a1, a2, a3, b1,
        b2`` with ``B`` and the residuals of the kiwi's structured fit
        (:func:`fit_coefficients`).
    expected : dict
        The same from the formulas (:func:`omnictrl.mujoco.layout.rigid_body_model`,
        for the kiwi :func:`omnictrl.mujoco.model.plant_coefficients`).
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
    wheels : tuple of Wheel
        The robot's wheels.
    layout : str
        Their name (``"kiwi"``, ``"omni4"``, ``"mecanum4"`` or ``"<N>-wheel"``).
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
    wheels: tuple[Wheel, ...] = ()
    layout: str = "kiwi"

    def relative_error(self, name: str) -> float | FloatArray:
        """``(fitted - expected) / |expected|`` of a coefficient.

        For ``"B"`` and ``"A"`` the error of each entry relative to the
        largest entry of its row (the zero entries have no scale of their
        own); for ``"C"`` relative to its largest entry.
        """
        fit = np.asarray(self.fitted[name], dtype=np.float64)
        exp = np.asarray(self.expected[name], dtype=np.float64)
        if name in _ROW_SCALED:
            scale = np.max(np.abs(exp), axis=1, keepdims=True)
            return np.asarray((fit - exp) / scale)
        if name == "C":
            return np.asarray((fit - exp) / np.max(np.abs(exp)))
        return float((fit - exp) / abs(exp))

    def max_B_error(self) -> float:
        """Largest relative error of an entry of ``B`` (see :meth:`relative_error`)."""
        return float(np.max(np.abs(self.relative_error("B"))))

    def max_error(self, name: str) -> float:
        """Largest relative error of an entry of ``"A"``, ``"B"`` or ``"C"``."""
        return float(np.max(np.abs(self.relative_error(name))))

    def _names(self) -> tuple[list[str], list[str]]:
        """The scalar coefficients and the matrices the table shows."""
        scalars = [n for n in _SCALARS if n in self.fitted and n in self.expected]
        matrices = ["B"] if scalars else ["A", "C", "B"]
        return scalars, matrices

    def rows(self) -> list[tuple[str, float, float, float]]:
        """``(name, fitted, formula, relative error)``: kiwi a1, a2, a3, b1, b2 and B's entries.

        For other layouts the entries of ``A``, ``C`` and ``B``.
        """
        out: list[tuple[str, float, float, float]] = []
        scalars, matrices = self._names()
        for name in scalars:
            err = self.relative_error(name)
            out.append((name, float(self.fitted[name]), float(self.expected[name]), float(err)))
        for name in matrices:
            big_err = np.asarray(self.relative_error(name))
            fit_m = np.asarray(self.fitted[name])
            exp_m = np.asarray(self.expected[name])
            for i in range(exp_m.shape[0]):
                for j in range(exp_m.shape[1]):
                    out.append(
                        (
                            f"{name}[{i + 1},{j + 1}]",
                            float(fit_m[i, j]),
                            float(exp_m[i, j]),
                            float(big_err[i, j]),
                        )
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
        robot = "" if self.layout == "kiwi" else f"{self.layout} robot, "
        header = (
            f"MuJoCo identification: {robot}{o.n_rollers} {o.roller_shape} rollers per wheel, "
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

        scalars, _ = self._names()
        names = [*scalars, "A", "C", "B"]
        return {
            "fitted": plain(self.fitted),
            "expected": plain({k: self.expected[k] for k in names}),
            "relative_error": {n: np.asarray(self.relative_error(n)).tolist() for n in names},
            "layout": self.layout,
            "wheels": [
                {
                    "position": list(w.position),
                    "direction": list(w.direction),
                    "radius": w.radius,
                    "roller_angle": w.roller_angle,
                }
                for w in self.wheels
            ],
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
    wheels: str | Sequence[Wheel] | None = None,
    **changes: Any,
) -> Identification:
    """Identify the velocity dynamics of the MuJoCo robot by least squares.

    The kiwi: ``a1, a2, a3`` and ``B`` (and the free fit's ``A`` and
    ``C``); other layouts: ``A``, ``C`` and ``B`` (see the module).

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
    wheels : str or sequence of Wheel, optional
        Wheel layout (``"kiwi"``, the default, ``"omni4"``, ``"mecanum4"``
        or 3 to 8 :class:`omnictrl.mujoco.layout.Wheel`).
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
    layout = resolve_wheels(wheels, params)
    if lo is not None and hi is not None and len(lo) != len(layout):
        # a scenario's limits are per wheel of its own (three-wheeled) robot
        if len(set(lo)) != 1 or len(set(hi)) != 1:
            raise ValueError(
                f"torque limits for {len(lo)} wheels do not say what {len(layout)} wheels get"
            )
        lo, hi = (lo[0],) * len(layout), (hi[0],) * len(layout)
    robot = MujocoRobot(params, options=opts, tau_min=lo, tau_max=hi, wheels=layout)
    robot.place((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    n = round(duration / dt)
    t = np.arange(n + 1) * dt
    tau = excitation(t, kind=kind, amplitude=amplitude, seed=seed, n_channels=robot.n_wheels)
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
    free = fit_model(vm, dv, tau[first:-1])
    model = rigid_body_model(layout, robot.geometry.plant)
    name = robot.geometry.name
    if name == "kiwi":
        fitted = {**fit_coefficients(vm, dv, tau[first:-1]), "A": free["A"], "C": free["C"]}
        expected = {**plant_coefficients(params), "A": model["A"], "C": model["C"]}
    else:
        fitted = free
        expected = {key: model[key] for key in ("A", "B", "C", "M", "J")}
    result = Identification(
        fitted=fitted,
        expected=expected,
        options=opts,
        duration=float(duration),
        dt=float(dt),
        excitation=kind,
        seed=int(seed),
        velocity_range=np.max(np.abs(v), axis=0),
        wall_time=wall,
        wheels=layout,
        layout=name,
    )
    if verbose:
        print(result.summary())
    return result
