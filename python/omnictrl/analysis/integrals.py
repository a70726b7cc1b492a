"""Array-level metrics: integrals, windows and fractions of sampled signals.

Plain arrays in, plain arrays out, so that each can be checked by hand on a
few samples. Row ``k`` of a signal is held over ``[t_k, t_k+1)``:

* integrals of **state errors** (IAE, ISE, ITAE, RMS) use the trapezoid rule
  over the samples;
* integrals and time fractions of **per-row flags and torques** (violation
  time, time saturated, control energy) weight row ``k`` by its interval;
  the last row is never applied, so it counts in the number of rows but not
  in their time;
* the chattering index is the total variation of the applied torque
  sequence ``sat(tau_0) .. sat(tau_{n-2})``, summed over the wheels and
  divided by the applied time span ``t_{n-1} - t_0``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEFAULT_RMS_WINDOW",
    "chattering_index",
    "control_energy",
    "iae",
    "ise",
    "itae",
    "nan_reduce",
    "rectangle",
    "rms_tail",
    "saturated_fraction",
    "time_fraction",
    "trapezoid",
    "violation_mask",
    "violation_time",
]

FloatArray = NDArray[np.float64]

#: Default length of the trailing window of the RMS error, s.
DEFAULT_RMS_WINDOW = 10.0


def nan_reduce(values: FloatArray, *, op: str) -> FloatArray:
    """Column-wise max or min ignoring non-finite samples.

    Parameters
    ----------
    values : ndarray, shape (n, m)
        Samples.
    op : {"max", "min"}
        Reduction.

    Returns
    -------
    ndarray, shape (m,)
        The reduction per column; NaN for a column without a finite sample.
    """
    finite = np.isfinite(values)
    fill = -np.inf if op == "max" else np.inf
    masked = np.where(finite, values, fill)
    out = masked.max(axis=0) if op == "max" else masked.min(axis=0)
    return np.where(finite.any(axis=0), out, np.nan)


def trapezoid(f: FloatArray, t: FloatArray) -> FloatArray:
    """Trapezoid integral of samples over time.

    Parameters
    ----------
    f : ndarray, shape (n,) or (n, m)
        Samples at the times ``t``.
    t : ndarray, shape (n,)
        Sample times in s.

    Returns
    -------
    ndarray, shape () or (m,)
        ``sum_k (f_k + f_{k+1}) / 2 * (t_{k+1} - t_k)``; zero for ``n < 2``.
    """
    dt = np.diff(t)
    if f.ndim == 2:
        dt = dt[:, None]
    return np.sum(0.5 * (f[1:] + f[:-1]) * dt, axis=0)


def rectangle(f: FloatArray, t: FloatArray) -> FloatArray:
    """Left-rectangle integral over the intervals ``[t_k, t_k+1)``.

    Parameters
    ----------
    f : ndarray, shape (n,) or (n, m)
        Value held over the interval that starts at each row.
    t : ndarray, shape (n,)
        Sample times in s.

    Returns
    -------
    ndarray, shape () or (m,)
        ``sum_{k=0}^{n-2} f_k (t_{k+1} - t_k)``; zero for ``n < 2``.
    """
    dt = np.diff(t)
    if f.ndim == 2:
        dt = dt[:, None]
    return np.sum(f[:-1] * dt, axis=0)


def time_fraction(flag: NDArray[np.bool_], t: FloatArray) -> FloatArray:
    """Fraction of time a per-row flag (held over each interval) is set.

    Parameters
    ----------
    flag : ndarray of bool, shape (n,) or (n, m)
        Flag at each row, held over ``[t_k, t_k+1)``.
    t : ndarray, shape (n,)
        Sample times in s.

    Returns
    -------
    ndarray, shape () or (m,)
        Time-weighted fraction in [0, 1]. With a single row the row itself
        is the fraction (0 or 1).
    """
    f = flag.astype(np.float64)
    if t.size < 2 or t[-1] <= t[0]:
        return f[-1] if f.size else np.zeros(f.shape[1:])
    return rectangle(f, t) / (t[-1] - t[0])


def _check_time(t: FloatArray) -> FloatArray:
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        msg = f"t must be a non-empty 1-D array, got shape {t.shape}"
        raise ValueError(msg)
    return t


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
    return trapezoid(np.abs(np.asarray(err, dtype=np.float64)), t)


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
    return trapezoid(np.asarray(err, dtype=np.float64) ** 2, t)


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
    return trapezoid(t[:, None] * np.abs(np.asarray(err, dtype=np.float64)), t)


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
    return np.sqrt(trapezoid(ew**2, tw) / span), span


def violation_mask(
    err: FloatArray,
    verr: FloatArray,
    *,
    b1: FloatArray,
    b2: FloatArray,
) -> NDArray[np.bool_]:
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


def violation_time(mask: NDArray[np.bool_], t: FloatArray) -> float:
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
    return float(rectangle(np.asarray(mask, dtype=np.float64), t))


def saturated_fraction(sat: NDArray[np.bool_], t: FloatArray) -> float:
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
    return float(rectangle(any_sat, t) / (t[-1] - t[0]))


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
    return float(rectangle(np.sum(tau**2, axis=1), t))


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
