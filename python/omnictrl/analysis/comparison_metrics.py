"""Metrics for comparing controllers on the same scenario.

Every controller of :mod:`omnictrl.compare` is scored on the true tracking
error ``e = q - q_r`` (not on the barrier error ``e1 = q - q_r - beta1``,
which only the paper's controller has) and on the true velocity error
``V - V_r`` with ``V_r = S(theta)^T q_r'``. The functions below work on plain
arrays so that they can be checked by hand on small synthetic trajectories;
:func:`compute` applies them to a simulation result.

Integration rules (as in :mod:`omnictrl.metrics`):

* integrals of **state errors** (IAE, ISE, ITAE, RMS) use the trapezoid rule
  over the samples;
* integrals and time fractions of **per-row flags and torques** (violation
  time, time saturated, control energy) weight row ``k`` by the interval
  ``[t_k, t_k+1)`` it is held over; the last row is never applied, so it
  counts in the number of violating rows but not in their time;
* the chattering index is the total variation of the applied torque
  sequence ``sat(tau_0) .. sat(tau_{n-2})``, summed over the wheels and
  divided by the applied time span ``t_{n-1} - t_0``.

Axis order is (x, y, theta), wheel order (1, 2, 3). The theta error is taken
as is (not wrapped).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .metrics import (
    POSE_COLUMNS,
    REF_COLUMNS,
    VELOCITY_COLUMNS,
    WHEELS,
    ResultLike,
    _Columns,
    controller_limits,
)

__all__ = [
    "COMPARISON_METRIC_DOCS",
    "DEFAULT_RMS_WINDOW",
    "chattering_index",
    "compute",
    "control_energy",
    "iae",
    "ise",
    "itae",
    "rms_tail",
    "saturated_fraction",
    "violation_mask",
    "violation_time",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Length of the trailing window of the RMS error, s.
DEFAULT_RMS_WINDOW = 10.0

#: name -> (description, unit) of every entry :func:`compute` returns.
COMPARISON_METRIC_DOCS: dict[str, tuple[str, str]] = {
    "iae": ("∫|q_i - q_r,i| dt per axis (trapezoid rule)", "m·s, m·s, rad·s"),
    "iae_total": ("sum of iae over the axes", "mixed (m·s and rad·s)"),
    "ise": ("∫(q_i - q_r,i)² dt per axis", "m²·s, m²·s, rad²·s"),
    "ise_total": ("sum of ise over the axes", "mixed"),
    "itae": ("∫ t |q_i - q_r,i| dt per axis", "m·s², m·s², rad·s²"),
    "itae_total": ("sum of itae over the axes", "mixed"),
    "rms_last": ("RMS of q_i - q_r,i over the trailing window, per axis", "m, m, rad"),
    "rms_last_total": ("sqrt of the sum of the squared per-axis RMS values", "mixed"),
    "rms_window_s": ("length of the trailing window actually used", "s"),
    "max_abs_error": ("max |q_i - q_r,i| over all rows, per axis", "m, m, rad"),
    "violation_rows": (
        "rows with |q - q_r| >= b1 or |V - V_r| >= b2 on some axis",
        "rows",
    ),
    "violation_time_s": ("time of those rows, each weighted by its interval", "s"),
    "first_true_violation_t": ("time of the first such row (None if none)", "s"),
    "own_constraint_held": (
        "the controller's own constraint_ok flag is set on every row",
        "-",
    ),
    "own_violation_rows": ("rows with constraint_ok = 0", "rows"),
    "first_own_violation_t": ("time of the first row with constraint_ok = 0", "s"),
    "finite": ("every logged value is finite", "-"),
    "sat_fraction": ("fraction of the time at least one wheel saturated", "-"),
    "control_energy": ("∫|sat(tau)|² dt, summed over the wheels", "N²·m²·s"),
    "chattering": (
        "total variation of sat(tau) per second, summed over the wheels",
        "N·m/s",
    ),
    "tau_max_abs": ("max |sat(tau_i)| over all rows, any wheel", "N·m"),
}


# ----------------------------------------------------------------------------
# array-level metrics
# ----------------------------------------------------------------------------


def _check_time(t: FloatArray) -> FloatArray:
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        msg = f"t must be a non-empty 1-D array, got shape {t.shape}"
        raise ValueError(msg)
    return t


def _trapezoid(f: FloatArray, t: FloatArray) -> FloatArray:
    """``sum_k (f_k + f_k+1) / 2 (t_k+1 - t_k)`` along axis 0; shape f.shape[1:]."""
    dt = np.diff(t).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.sum(0.5 * (f[1:] + f[:-1]) * dt, axis=0)


def _rectangle(f: FloatArray, t: FloatArray) -> FloatArray:
    """``sum_{k <= n-2} f_k (t_k+1 - t_k)`` along axis 0; shape f.shape[1:]."""
    dt = np.diff(t).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.sum(f[:-1] * dt, axis=0)


def iae(err: FloatArray, t: FloatArray) -> FloatArray:
    """Integral of the absolute error.

    Parameters
    ----------
    err : ndarray, shape (n, m)
        Error samples (e.g. m, m, rad).
    t : ndarray, shape (n,)
        Sample times, s, increasing.

    Returns
    -------
    ndarray, shape (m,)
        ``∫|e| dt`` by the trapezoid rule (unit of e times s).
    """
    t = _check_time(t)
    return _trapezoid(np.abs(np.asarray(err, dtype=np.float64)), t)


def ise(err: FloatArray, t: FloatArray) -> FloatArray:
    """Integral of the squared error.

    Parameters
    ----------
    err : ndarray, shape (n, m)
        Error samples.
    t : ndarray, shape (n,)
        Sample times, s.

    Returns
    -------
    ndarray, shape (m,)
        ``∫e² dt`` by the trapezoid rule (unit of e squared times s).
    """
    t = _check_time(t)
    return _trapezoid(np.asarray(err, dtype=np.float64) ** 2, t)


def itae(err: FloatArray, t: FloatArray) -> FloatArray:
    """Integral of the time-weighted absolute error.

    Parameters
    ----------
    err : ndarray, shape (n, m)
        Error samples.
    t : ndarray, shape (n,)
        Sample times, s (the weight is the time itself, not ``t - t_0``).

    Returns
    -------
    ndarray, shape (m,)
        ``∫ t |e| dt`` by the trapezoid rule (unit of e times s²).
    """
    t = _check_time(t)
    return _trapezoid(t[:, None] * np.abs(np.asarray(err, dtype=np.float64)), t)


def rms_tail(
    err: FloatArray, t: FloatArray, *, window: float = DEFAULT_RMS_WINDOW
) -> tuple[FloatArray, float]:
    """RMS of the error over the trailing window.

    Parameters
    ----------
    err : ndarray, shape (n, m)
        Error samples.
    t : ndarray, shape (n,)
        Sample times, s.
    window : float, optional
        Window length, s (> 0); the whole run if it is shorter.

    Returns
    -------
    rms : ndarray, shape (m,)
        ``sqrt(∫ e² dt / T)`` over ``[t_end - T, t_end]`` (trapezoid rule);
        ``|e|`` of the last row if the window holds a single sample.
    span : float
        The window length ``T`` used, s.
    """
    if not window > 0.0:
        msg = f"window must be > 0 s, got {window!r}"
        raise ValueError(msg)
    t = _check_time(t)
    err = np.asarray(err, dtype=np.float64)
    tol = 1e-9 * max(1.0, abs(float(t[-1])))
    k0 = int(np.searchsorted(t, t[-1] - window - tol, side="left"))
    tw, ew = t[k0:], err[k0:]
    span = float(tw[-1] - tw[0])
    if tw.size < 2 or span <= 0.0:
        return np.abs(ew[-1]), 0.0
    return np.sqrt(_trapezoid(ew**2, tw) / span), span


def violation_mask(
    err: FloatArray,
    verr: FloatArray,
    *,
    b1: FloatArray,
    b2: FloatArray,
) -> BoolArray:
    """Rows where a true error reaches its bound.

    Parameters
    ----------
    err : ndarray, shape (n, 3)
        ``q - q_r`` (m, m, rad).
    verr : ndarray, shape (n, 3)
        ``V - V_r`` (m/s, m/s, rad/s).
    b1, b2 : array_like, shape (3,)
        Bounds (m, m, rad) and (m/s, m/s, rad/s).

    Returns
    -------
    ndarray of bool, shape (n,)
        ``True`` where ``|err_i| >= b1_i`` or ``|verr_i| >= b2_i`` on some
        axis, or where a value is not finite.
    """
    err = np.asarray(err, dtype=np.float64)
    verr = np.asarray(verr, dtype=np.float64)
    inside1 = np.abs(err) < np.asarray(b1, dtype=np.float64)
    inside2 = np.abs(verr) < np.asarray(b2, dtype=np.float64)
    return ~(inside1.all(axis=1) & inside2.all(axis=1))


def violation_time(mask: BoolArray, t: FloatArray) -> float:
    """Total time of the flagged rows.

    Parameters
    ----------
    mask : ndarray of bool, shape (n,)
        Per-row flag, each row held over ``[t_k, t_k+1)``.
    t : ndarray, shape (n,)
        Sample times, s.

    Returns
    -------
    float
        ``sum_{k <= n-2} mask_k (t_k+1 - t_k)``, s (the last row has no
        interval).
    """
    t = _check_time(t)
    return float(_rectangle(np.asarray(mask, dtype=np.float64), t))


def saturated_fraction(sat: BoolArray, t: FloatArray) -> float:
    """Fraction of the time at least one wheel saturated.

    Parameters
    ----------
    sat : ndarray of bool, shape (n, 3)
        Per-row, per-wheel saturation flags.
    t : ndarray, shape (n,)
        Sample times, s.

    Returns
    -------
    float
        In [0, 1]; the flag of the single row when ``n == 1``.
    """
    t = _check_time(t)
    any_sat = np.asarray(sat, dtype=bool).any(axis=1).astype(np.float64)
    if t.size < 2 or t[-1] <= t[0]:
        return float(any_sat[-1])
    return float(_rectangle(any_sat, t) / (t[-1] - t[0]))


def control_energy(tau: FloatArray, t: FloatArray) -> float:
    """Integral of the squared applied torque.

    Parameters
    ----------
    tau : ndarray, shape (n, 3)
        Applied torque ``sat(tau)`` per wheel, N·m, held over each interval.
    t : ndarray, shape (n,)
        Sample times, s.

    Returns
    -------
    float
        ``∫ |sat(tau)|² dt``, N²·m²·s (rectangle rule over rows 0..n-2).
    """
    t = _check_time(t)
    tau = np.asarray(tau, dtype=np.float64)
    return float(_rectangle(np.sum(tau**2, axis=1), t))


def chattering_index(tau: FloatArray, t: FloatArray) -> float:
    """Total variation of the applied torque per second, summed over wheels.

    Parameters
    ----------
    tau : ndarray, shape (n, 3)
        Applied torque per wheel, N·m; rows 0..n-2 are applied.
    t : ndarray, shape (n,)
        Sample times, s.

    Returns
    -------
    float
        ``sum_i sum_{k=0}^{n-3} |tau_i,k+1 - tau_i,k| / (t_{n-1} - t_0)``,
        N·m/s; 0 for fewer than three rows.
    """
    t = _check_time(t)
    tau = np.asarray(tau, dtype=np.float64)
    if t.size < 3 or t[-1] <= t[0]:
        return 0.0
    applied = tau[:-1]
    return float(np.sum(np.abs(np.diff(applied, axis=0))) / (t[-1] - t[0]))


# ----------------------------------------------------------------------------
# on a result
# ----------------------------------------------------------------------------


def _clean(value: Any) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


def _clean_list(values: FloatArray) -> list[float | None]:
    return [_clean(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _first(mask: BoolArray, t: FloatArray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def compute(result: ResultLike, *, rms_window: float = DEFAULT_RMS_WINDOW) -> dict[str, Any]:
    """The comparison metrics of one run.

    Parameters
    ----------
    result : ResultLike
        A simulation result with the standard columns (n >= 1 rows); the
        bounds ``b1``, ``b2`` are read from ``result.params["controller"]``.
    rms_window : float, optional
        Trailing window of ``rms_last``, s (default 10).

    Returns
    -------
    dict
        The entries of :data:`COMPARISON_METRIC_DOCS`: Python floats, ints,
        bools, ``None`` (not finite, or no such event) and lists of 3 floats
        per axis.
    """
    t = _check_time(np.asarray(result.t, dtype=np.float64))
    vr_names = ("vr_x", "vr_y", "vr_theta")
    tau_names = tuple(f"tau_{w}" for w in WHEELS)
    sat_names = tuple(f"sat_{w}" for w in WHEELS)
    cols = _Columns(
        result,
        [
            POSE_COLUMNS,
            REF_COLUMNS,
            VELOCITY_COLUMNS,
            vr_names,
            tau_names,
            sat_names,
            ("constraint_ok",),
        ],
    )
    err = cols.stack(POSE_COLUMNS) - cols.stack(REF_COLUMNS)
    verr = cols.stack(VELOCITY_COLUMNS) - cols.stack(vr_names)
    tau = cols.stack(tau_names)
    sat = cols.stack(sat_names) >= 0.5
    lim = controller_limits(result)
    own_bad = ~(cols["constraint_ok"] >= 0.5)
    true_bad = violation_mask(err, verr, b1=lim["b1"], b2=lim["b2"])

    a, s, w = iae(err, t), ise(err, t), itae(err, t)
    rms, span = rms_tail(err, t, window=rms_window)
    data = getattr(result, "data", None)
    finite = (
        bool(np.all(np.isfinite(data)))
        if data is not None
        else bool(np.all(np.isfinite(err)) and np.all(np.isfinite(tau)))
    )
    return {
        "iae": _clean_list(a),
        "iae_total": _clean(np.sum(a)),
        "ise": _clean_list(s),
        "ise_total": _clean(np.sum(s)),
        "itae": _clean_list(w),
        "itae_total": _clean(np.sum(w)),
        "rms_last": _clean_list(rms),
        "rms_last_total": _clean(np.sqrt(np.sum(rms**2))),
        "rms_window_s": _clean(span),
        "max_abs_error": _clean_list(np.max(np.abs(err), axis=0)),
        "violation_rows": int(np.count_nonzero(true_bad)),
        "violation_time_s": _clean(violation_time(true_bad, t)),
        "first_true_violation_t": _first(true_bad, t),
        "own_constraint_held": bool(not own_bad.any()),
        "own_violation_rows": int(np.count_nonzero(own_bad)),
        "first_own_violation_t": _first(own_bad, t),
        "finite": finite,
        "sat_fraction": _clean(saturated_fraction(sat, t)),
        "control_energy": _clean(control_energy(tau, t)),
        "chattering": _clean(chattering_index(tau, t)),
        "tau_max_abs": _clean(np.max(np.abs(tau))) if tau.size else None,
    }
