"""The scenario's time signals on whole time grids: reference ``q_r`` and disturbance ``d``.

A loop written in Python (the MuJoCo loop) feeds the controller the same
reference and applies the same disturbance as the core's simulator. The
reference is the core's own (``omnictrl._core.eval_reference``, through
:func:`omnictrl.references.evaluate_all`). The core evaluates the
disturbance only inside a plant step (``omnictrl._core.plant_step``, which
the ideal plant uses); :func:`disturbance` is its numpy transcription, for
the log's ``d`` columns and for a plant the core does not step (MuJoCo).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import noise
from .references import evaluate_all

__all__ = ["disturbance", "reference", "reference_with_acceleration"]

FloatArray = NDArray[np.float64]


def _vec(section: Mapping[str, Any], key: str, default: float = 0.0) -> FloatArray:
    value = section.get(key)
    if value is None:
        return np.full(3, default, dtype=np.float64)
    out = np.asarray(value, dtype=np.float64).reshape(3)
    return out


def _rows(section: Mapping[str, Any], key: str) -> FloatArray:
    """One 3-vector or rows of them, as an array of shape (rows, 3) (zeros if absent)."""
    value = section.get(key)
    if value is None:
        return np.zeros((1, 3), dtype=np.float64)
    return np.asarray(value, dtype=np.float64).reshape(-1, 3)


def reference(config: Mapping[str, Any], t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Reference pose and its derivative on a time grid.

    See :func:`reference_with_acceleration` (this drops the acceleration).

    Parameters
    ----------
    config : Mapping
        A resolved scenario configuration (``Scenario.to_config()``); its
        ``reference`` section is a ``"sinusoid"`` (with optional ``rate``)
        or a ``"spline"`` (``breaks``, ``coeffs``).
    t : ndarray, shape (n,)
        Times, s.

    Returns
    -------
    q_r, dq_r : ndarray, shape (n, 3)
        ``q_r(t)`` (m, m, rad) and ``q_r'(t)`` (m/s, m/s, rad/s).

    Raises
    ------
    ConfigError
        For an unknown reference type or inconsistent spline arrays.
    """
    q, dq, _ = reference_with_acceleration(config, t)
    return q, dq


def reference_with_acceleration(
    config: Mapping[str, Any], t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reference pose and its first two derivatives on a time grid.

    Parameters
    ----------
    config : Mapping
        A resolved scenario configuration (``Scenario.to_config()``); its
        ``reference`` section is a ``"sinusoid"`` (with optional ``rate``)
        or a ``"spline"`` (``breaks``, ``coeffs``).
    t : ndarray, shape (n,)
        Times, s.

    Returns
    -------
    q_r, dq_r, ddq_r : ndarray, shape (n, 3)
        ``q_r(t)`` (m, m, rad), ``q_r'(t)`` (m/s, m/s, rad/s) and
        ``q_r''(t)`` (m/s^2, m/s^2, rad/s^2), as the core evaluates them.

    Raises
    ------
    ConfigError
        For an unknown reference type or inconsistent spline arrays.
    ImportError
        If the native core is not built.
    """
    return evaluate_all(config["reference"], t)


def disturbance(config: Mapping[str, Any], t: FloatArray) -> FloatArray:
    """The disturbance ``d(t)`` (body-frame acceleration) on a time grid.

    ``sum_k amplitude_k * sin(omega_k t + phase_k) + bias`` (one row of
    ``amplitude``, ``omega``, ``phase`` per sinusoid) plus, when the
    configuration has it (``disturbance.noise``), the core's band-limited
    noise: its samples at the controller period, interpolated linearly as the
    core does (held after the last sample).

    Parameters
    ----------
    config : Mapping
        A resolved scenario configuration.
    t : ndarray, shape (n,)
        Times, s.

    Returns
    -------
    ndarray, shape (n, 3)
        ``d(t)`` in (m/s^2, m/s^2, rad/s^2).
    """
    dist = config.get("disturbance") or {}
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    bias = _vec(dist, "bias")
    d = np.broadcast_to(bias, (t.size, 3)).copy()
    rows = {key: _rows(dist, key) for key in ("amplitude", "omega", "phase")}
    for amp, omega, phase in zip(rows["amplitude"], rows["omega"], rows["phase"], strict=True):
        d += amp * np.sin(t[:, None] * omega[None, :] + phase[None, :])
    if dist.get("noise"):
        values = noise.signals(config)["disturbance_noise"]
        grid = np.arange(values.shape[0]) * float(config["sim"]["dt"])
        for i in range(3):
            d[:, i] += np.interp(np.maximum(t, 0.0), grid, values[:, i])
    return np.asarray(d, dtype=np.float64)
