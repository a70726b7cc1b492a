"""Scalar performance metrics of a closed-loop simulation run.

The functions here read a simulation result (anything that satisfies
:class:`ResultLike`, e.g. :class:`omnictrl.simulate.SimResult`) and reduce
its time series to a flat, JSON-serialisable dictionary.

Row convention
--------------
Row ``k`` of a result holds the plant state at ``t_k``, the controller's
terms at ``t_k`` and the torque applied over ``[t_k, t_k + dt)``; the last
row's torque is the one that would be applied next. Consequently:

* integrals of the **torque** use the rectangle rule over the intervals,
  ``sum_{k=0}^{n-2} f_k (t_{k+1} - t_k)`` (the last row is never applied),
* integrals of **state errors** use the trapezoid rule over the samples,
* time fractions (saturation) weight each row ``k <= n - 2`` by its interval,
* maxima and minima are taken over every row.

Axis order is ``(x, y, theta)`` and wheel order ``(1, 2, 3)`` for every
per-axis or per-wheel list.

Non-finite samples (flagged by ``input_ok``) are ignored by maxima and
minima; integrals and RMS values propagate them. Any non-finite result is
reported as ``None`` so that the dictionary stays strict JSON.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, SupportsFloat

import numpy as np
from numpy.typing import NDArray

from .integrals import (
    DEFAULT_RMS_WINDOW,
    chattering_index,
    control_energy,
    iae,
    ise,
    itae,
    nan_reduce,
    rms_tail,
    saturated_fraction,
    time_fraction,
    violation_mask,
    violation_time,
)

__all__ = [
    "AXES",
    "METRIC_DOCS",
    "POSE_COLUMNS",
    "REF_COLUMNS",
    "VELOCITY_COLUMNS",
    "VREF_COLUMNS",
    "WHEELS",
    "MetricValue",
    "Metrics",
    "ResultLike",
    "chattering_index",
    "compute",
    "control_energy",
    "controller_limits",
    "iae",
    "ise",
    "itae",
    "rms_tail",
    "saturated_fraction",
    "tracking_error",
    "violation_mask",
    "violation_time",
    "wheels_of",
]

FloatArray = NDArray[np.float64]

#: Axis suffixes of the 3-vector columns, in order.
AXES: tuple[str, str, str] = ("x", "y", "theta")
#: Wheel indices of the per-wheel columns, in order.
WHEELS: tuple[int, int, int] = (1, 2, 3)
#: Columns of the pose ``q`` (world frame; m, m, rad).
POSE_COLUMNS: tuple[str, str, str] = ("x", "y", "theta")
#: Columns of the reference pose ``q_r`` (m, m, rad).
REF_COLUMNS: tuple[str, str, str] = ("x_ref", "y_ref", "theta_ref")
#: Columns of the body-frame velocity ``V`` (m/s, m/s, rad/s).
VELOCITY_COLUMNS: tuple[str, str, str] = ("vx", "vy", "omega")
#: Columns of the reference body velocity ``V_r = S(theta)^T q_r'`` (m/s, m/s, rad/s).
VREF_COLUMNS: tuple[str, str, str] = ("vr_x", "vr_y", "vr_theta")


MetricValue = float | bool | None | list[float | None]
Metrics = dict[str, MetricValue]


class ResultLike(Protocol):
    """What the analysis modules need from a simulation result.

    :class:`omnictrl.simulate.SimResult` satisfies it; so does any small
    object with the same members (tests use one).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times in s, strictly increasing.
    params : Mapping
        The resolved scenario configuration; ``params["controller"]`` holds
        the bounds ``b1``, ``b2`` and the torque limits ``tau_min``,
        ``tau_max`` (3 values each).
    name : str
        Scenario name, used in titles.
    """

    @property
    def t(self) -> FloatArray:
        """Sample times, shape (n,), in s."""
        ...

    @property
    def params(self) -> Mapping[str, Any]:
        """Resolved scenario configuration."""
        ...

    @property
    def name(self) -> str:
        """Scenario name."""
        ...

    def __getitem__(self, name: str) -> FloatArray:
        """Return one column by name, shape (n,)."""
        ...

    def vec(self, prefix: str) -> FloatArray:
        """Return the columns ``prefix_x, prefix_y, prefix_theta``, shape (n, 3)."""
        ...


#: name -> (description, unit) of every metric returned by :func:`compute`.
#: Units of per-axis lists are given in axis order (x, y, theta).
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "duration_s": ("Simulated time span t_end - t_0.", "s"),
    "e1_max_abs": (
        (
            "Peak |e1_i| over all rows, per axis; e1 = q - q_r - beta1 is the "
            "constrained position error."
        ),
        "m, m, rad",
    ),
    "e2_max_abs": (
        (
            "Peak |e2_i| over all rows, per axis; e2 = V - alpha - beta2 is the "
            "constrained velocity error."
        ),
        "m/s, m/s, rad/s",
    ),
    "margin1_min": (
        (
            "Smallest barrier margin b1_i - |e1_i| over all rows, per axis "
            "(negative means the bound was crossed)."
        ),
        "m, m, rad",
    ),
    "margin2_min": (
        (
            "Smallest barrier margin b2_i - |e2_i| over all rows, per axis "
            "(negative means the bound was crossed)."
        ),
        "m/s, m/s, rad/s",
    ),
    "margin_min": (
        (
            "Smallest of all barrier margins (margin1 and margin2, every axis), "
            "in the unit of the axis where it occurs."
        ),
        "m, rad, m/s or rad/s",
    ),
    "constraint_held": (
        (
            "True when every row has constraint_ok = 1 (|e1| < b1 and |e2| < b2 "
            "on every axis) and input_ok = 1 (finite measurement)."
        ),
        "-",
    ),
    "first_violation_t": (
        "Time of the first row with constraint_ok = 0; empty if the constraints held.",
        "s",
    ),
    "first_invalid_t": (
        (
            "Time of the first row with input_ok = 0 (non-finite measurement); "
            "empty (none) if every measurement was finite."
        ),
        "s",
    ),
    "tracking_error_max_abs": (
        (
            "Peak true tracking error |q_i - q_r,i| over all rows, per axis "
            "(the theta difference is taken as is, not wrapped)."
        ),
        "m, m, rad",
    ),
    "tau_max_abs": (
        "Peak applied torque |sat(tau_i)| over all rows, per wheel.",
        "N·m",
    ),
    "tau_min_observed": (
        "Smallest applied torque sat(tau_i) over all rows, per wheel.",
        "N·m",
    ),
    "tau_max_observed": (
        "Largest applied torque sat(tau_i) over all rows, per wheel.",
        "N·m",
    ),
    "sat_fraction": (
        (
            "Fraction of the simulated time during which at least one wheel "
            "saturated (each interval [t_k, t_k+1) weighted by its length)."
        ),
        "-",
    ),
    "sat_fraction_wheel": (
        "Fraction of the simulated time during which wheel i saturated, per wheel.",
        "-",
    ),
    "rms_error_last": (
        (
            "RMS of q_i - q_r,i over the trailing window (rms_window_s), per axis: "
            "sqrt of the trapezoid integral of the squared error divided by the "
            "window length."
        ),
        "m, m, rad",
    ),
    "rms_window_s": (
        (
            "Length of the window actually used by rms_error_last (10 s, or the "
            "whole run if it is shorter)."
        ),
        "s",
    ),
    "iae": (
        "Integral of |q_i - q_r,i| dt over the run (trapezoid rule), per axis.",
        "m·s, m·s, rad·s",
    ),
    "control_energy": (
        (
            "Integral of |sat(tau)|^2 dt, summed over the wheels (rectangle rule "
            "over the intervals: the last row's torque is never applied)."
        ),
        "N²·m²·s",
    ),
    "own_constraint_held": (
        "True when the controller's own constraint_ok flag is set on every row.",
        "-",
    ),
    "own_violation_rows": ("Rows with constraint_ok = 0.", "rows"),
    "true_bounds_held": (
        (
            "True when the true errors stay inside the bounds on every row: "
            "|q_i - q_r,i| < b1_i and |V_i - V_r,i| < b2_i on every axis. Unlike "
            "constraint_held it does not subtract the auxiliary states beta1, beta2."
        ),
        "-",
    ),
    "true_violation_rows": (
        "Rows with |q - q_r| >= b1 or |V - V_r| >= b2 on some axis (or a non-finite value).",
        "rows",
    ),
    "true_violation_time_s": (
        "Time of those rows, each weighted by its interval [t_k, t_k+1).",
        "s",
    ),
    "first_true_violation_t": ("Time of the first such row; empty (none) if there is none.", "s"),
    "finite": ("True when every logged value is finite.", "-"),
    "velocity_error_max_abs": (
        "Peak true velocity error |V_i - V_r,i| over all rows, per axis (V_r = S(theta)^T q_r').",
        "m/s, m/s, rad/s",
    ),
    "rms_error_last_total": (
        "Square root of the sum of the squared per-axis rms_error_last values.",
        "mixed (m and rad)",
    ),
    "iae_total": ("Sum of iae over the axes.", "mixed (m·s and rad·s)"),
    "ise": ("Integral of (q_i - q_r,i)^2 dt per axis (trapezoid rule).", "m²·s, m²·s, rad²·s"),
    "ise_total": ("Sum of ise over the axes.", "mixed"),
    "itae": ("Integral of t |q_i - q_r,i| dt per axis (trapezoid rule).", "m·s², m·s², rad·s²"),
    "itae_total": ("Sum of itae over the axes.", "mixed"),
    "tau_peak": ("Peak applied torque |sat(tau_i)| over all rows and wheels.", "N·m"),
    "chattering": (
        (
            "Total variation of the applied torque sequence per second, summed "
            "over the wheels: a measure of chattering."
        ),
        "N·m/s",
    ),
}


# ----------------------------------------------------------------------------
# internals
# ----------------------------------------------------------------------------


def _stack(result: ResultLike, names: Sequence[str]) -> FloatArray:
    """Stack named columns into an array of shape (n, len(names))."""
    return np.column_stack([np.asarray(result[n], dtype=np.float64) for n in names])


class _Columns:
    """Named columns of a result, gathered once into a Fortran-ordered block.

    A result's log is row-major (one row per step), so each column is a
    strided view and every reduction over time strides through the whole
    log. Gathering the columns a computation needs in one pass makes each of
    them contiguous; groups of names given together stay adjacent, so
    :meth:`stack` returns a view.

    Parameters
    ----------
    result : ResultLike
        The result; its ``data`` and ``columns`` are used when it has them.
    groups : sequence of sequence of str
        The columns, in groups (e.g. ``("x", "y", "theta")``).
    """

    def __init__(self, result: ResultLike, groups: Sequence[Sequence[str]]) -> None:
        names = [name for group in groups for name in group]
        data = getattr(result, "data", None)
        columns = getattr(result, "columns", None)
        position = {c: i for i, c in enumerate(columns)} if columns is not None else {}
        if isinstance(data, np.ndarray) and data.ndim == 2 and all(n in position for n in names):
            block = np.asfortranarray(data[:, [position[n] for n in names]], dtype=np.float64)
        else:
            block = np.asfortranarray(_stack(result, names))
        self._block = block
        self._start: dict[tuple[str, ...], int] = {}
        i = 0
        for group in groups:
            self._start[tuple(group)] = i
            i += len(group)

    def stack(self, names: Sequence[str]) -> FloatArray:
        """The columns of one group, shape (n, len(names)), a view."""
        i = self._start[tuple(names)]
        return self._block[:, i : i + len(names)]

    def __getitem__(self, name: str) -> FloatArray:
        """One column of a single-name group, shape (n,)."""
        return self._block[:, self._start[(name,)]]


def _clean(value: SupportsFloat) -> float | None:
    """Return ``value`` as a Python float, or ``None`` if it is not finite."""
    v = float(value)
    return v if math.isfinite(v) else None


def _clean_list(values: FloatArray) -> list[float | None]:
    """Return a 1-D array as a list of Python floats (non-finite -> ``None``)."""
    return [_clean(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _first_time(bad: NDArray[np.bool_], t: FloatArray) -> float | None:
    """Time of the first ``True`` in ``bad``, or ``None``."""
    idx = np.flatnonzero(bad)
    return float(t[idx[0]]) if idx.size else None


def _not_one(col: FloatArray) -> NDArray[np.bool_]:
    """Rows where a 0/1 flag column is not set (NaN counts as not set)."""
    return ~(np.asarray(col, dtype=np.float64) >= 0.5)


def controller_limits(result: ResultLike) -> dict[str, FloatArray]:
    """Bounds and torque limits of the controller of a result.

    Parameters
    ----------
    result : ResultLike
        Simulation result; reads ``result.params["controller"]``.

    Returns
    -------
    dict
        ``"b1"`` (m, m, rad), ``"b2"`` (m/s, m/s, rad/s), ``"tau_min"`` and
        ``"tau_max"`` (N·m, per wheel), arrays of shape (3,) for the bounds
        and (n_wheels,) for the limits.
    """
    ctrl = result.params["controller"]
    n = len(wheels_of(result))
    out = {
        key: np.broadcast_to(np.asarray(ctrl[key], dtype=np.float64), (3,)).copy()
        for key in ("b1", "b2")
    }
    for key in ("tau_min", "tau_max"):
        out[key] = np.broadcast_to(np.asarray(ctrl[key], dtype=np.float64), (n,)).copy()
    return out


def wheels_of(result: ResultLike) -> tuple[int, ...]:
    """The wheel numbers of a result's torque columns (``tau_1`` … ``tau_N``).

    Parameters
    ----------
    result : ResultLike
        A simulation result (its ``columns``).

    Returns
    -------
    tuple of int
        ``(1, 2, ..., N)``; ``(1, 2, 3)`` for the paper's robot.
    """
    names = set(result.columns)
    n = 3
    while f"tau_{n + 1}" in names:
        n += 1
    return tuple(range(1, n + 1))


def tracking_error(result: ResultLike) -> FloatArray:
    """True tracking error ``q - q_r``.

    Parameters
    ----------
    result : ResultLike
        Simulation result.

    Returns
    -------
    ndarray, shape (n, 3)
        ``q - q_r`` per axis in m, m, rad. The theta difference is taken as
        is (not wrapped to (-pi, pi]).
    """
    return _stack(result, POSE_COLUMNS) - _stack(result, REF_COLUMNS)


# ----------------------------------------------------------------------------
# public API
# ----------------------------------------------------------------------------


#: The 3-vector column groups :func:`compute` reads (``e1_x`` .. ``margin2_theta``).
_VECTOR_PREFIXES: tuple[str, ...] = ("e1", "e2", "margin1", "margin2")


def compute(result: ResultLike, *, rms_window: float = DEFAULT_RMS_WINDOW) -> Metrics:
    """Compute every metric of a simulation run (documented in :data:`METRIC_DOCS`).

    Parameters
    ----------
    result : ResultLike
        Simulation result with the standard columns (n rows, n >= 1); the
        bounds ``b1``, ``b2`` are read from ``result.params["controller"]``.
    rms_window : float, optional
        Length in s of the trailing window of ``rms_error_last`` (default
        10 s; the whole run is used if it is shorter).

    Returns
    -------
    dict
        JSON-serialisable mapping documented in :data:`METRIC_DOCS`: Python
        floats, ints, bools, ``None`` and lists of 3 floats (axis order x, y,
        theta or wheel order 1, 2, 3). Torque integrals and time fractions
        use the rectangle rule over the intervals (rows 0..n-2); state-error
        integrals use the trapezoid rule.

    Raises
    ------
    ValueError
        If the result has no rows or ``rms_window`` is not positive.
    """
    if not rms_window > 0.0:
        msg = f"rms_window must be > 0 s, got {rms_window!r}"
        raise ValueError(msg)
    t = np.asarray(result.t, dtype=np.float64)
    if t.size == 0:
        msg = "the result has no rows"
        raise ValueError(msg)

    vectors = {prefix: tuple(f"{prefix}_{a}" for a in AXES) for prefix in _VECTOR_PREFIXES}
    tau_names = tuple(f"tau_{w}" for w in wheels_of(result))
    sat_names = tuple(f"sat_{w}" for w in wheels_of(result))
    cols = _Columns(
        result,
        [
            *vectors.values(),
            POSE_COLUMNS,
            REF_COLUMNS,
            VELOCITY_COLUMNS,
            VREF_COLUMNS,
            tau_names,
            sat_names,
            ("constraint_ok",),
            ("input_ok",),
        ],
    )
    e1 = cols.stack(vectors["e1"])
    e2 = cols.stack(vectors["e2"])
    margin1 = cols.stack(vectors["margin1"])
    margin2 = cols.stack(vectors["margin2"])
    err = cols.stack(POSE_COLUMNS) - cols.stack(REF_COLUMNS)
    verr = cols.stack(VELOCITY_COLUMNS) - cols.stack(VREF_COLUMNS)
    tau = cols.stack(tau_names)
    sat = cols.stack(sat_names) >= 0.5
    lim = controller_limits(result)

    bad_constraint = _not_one(cols["constraint_ok"])
    bad_input = _not_one(cols["input_ok"])
    true_bad = violation_mask(err, verr, b1=lim["b1"], b2=lim["b2"])

    margin1_min = nan_reduce(margin1, op="min")
    margin2_min = nan_reduce(margin2, op="min")
    all_margins = np.concatenate([margin1_min, margin2_min])
    margin_min = float(np.nanmin(all_margins)) if np.isfinite(all_margins).any() else math.nan

    rms, span = rms_tail(err, t, window=rms_window)
    a, s, w = iae(err, t), ise(err, t), itae(err, t)
    data = getattr(result, "data", None)
    finite = (
        bool(np.all(np.isfinite(data)))
        if data is not None
        else bool(np.all(np.isfinite(err)) and np.all(np.isfinite(tau)))
    )

    return {
        "duration_s": _clean(t[-1] - t[0]),
        "e1_max_abs": _clean_list(nan_reduce(np.abs(e1), op="max")),
        "e2_max_abs": _clean_list(nan_reduce(np.abs(e2), op="max")),
        "margin1_min": _clean_list(margin1_min),
        "margin2_min": _clean_list(margin2_min),
        "margin_min": _clean(margin_min),
        "constraint_held": bool(not bad_constraint.any() and not bad_input.any()),
        "first_violation_t": _first_time(bad_constraint, t),
        "first_invalid_t": _first_time(bad_input, t),
        "own_constraint_held": bool(not bad_constraint.any()),
        "own_violation_rows": int(np.count_nonzero(bad_constraint)),
        "true_bounds_held": bool(not true_bad.any()),
        "true_violation_rows": int(np.count_nonzero(true_bad)),
        "true_violation_time_s": _clean(violation_time(true_bad, t)),
        "first_true_violation_t": _first_time(true_bad, t),
        "finite": finite,
        "tracking_error_max_abs": _clean_list(nan_reduce(np.abs(err), op="max")),
        "velocity_error_max_abs": _clean_list(nan_reduce(np.abs(verr), op="max")),
        "rms_error_last": _clean_list(rms),
        "rms_error_last_total": _clean(np.sqrt(np.sum(rms**2))),
        "rms_window_s": _clean(span),
        "iae": _clean_list(a),
        "iae_total": _clean(np.sum(a)),
        "ise": _clean_list(s),
        "ise_total": _clean(np.sum(s)),
        "itae": _clean_list(w),
        "itae_total": _clean(np.sum(w)),
        "tau_max_abs": _clean_list(nan_reduce(np.abs(tau), op="max")),
        "tau_peak": _clean(np.max(np.abs(tau))) if tau.size else None,
        "tau_min_observed": _clean_list(nan_reduce(tau, op="min")),
        "tau_max_observed": _clean_list(nan_reduce(tau, op="max")),
        "sat_fraction": _clean(time_fraction(sat.any(axis=1), t)),
        "sat_fraction_wheel": _clean_list(time_fraction(sat, t)),
        "control_energy": _clean(control_energy(tau, t)),
        "chattering": _clean(chattering_index(tau, t)),
    }
