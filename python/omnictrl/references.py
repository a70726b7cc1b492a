"""Reference trajectories: the scenario's types and the native core's two forms.

A scenario describes its reference ``q_r(t) = (x_r, y_r, theta_r)`` with one
of four types (``[reference] type = ...``); the native core knows two forms,
both with an analytic derivative ``q_r'(t)``:

``"sinusoid"`` (core form)
    Per axis ``q_r = amplitude sin(omega t + phase) + offset + rate t`` and
    ``q_r' = amplitude omega cos(omega t + phase) + rate``.
``"spline"`` (core form)
    A piecewise cubic: ``breaks`` ``t_0 < ... < t_M`` (s) and ``coeffs`` of
    shape (M, 3, 4); on segment j, with ``s = t - t_j``,
    ``q_r = c0 + c1 s + c2 s^2 + c3 s^3``. Before ``t_0`` and after ``t_M`` the
    pose holds at the end value with ``q_r' = 0``.

The scenario types map onto them:

* ``"sinusoid"`` is the core form itself;
* ``"circle"`` (:func:`circle_config`) and ``"lemniscate"``
  (:func:`lemniscate_config`) are sinusoids with rates;
* ``"waypoints"`` (:func:`waypoints_config`) is a clamped cubic spline
  through timed poses, converted to the ``"spline"`` form.

:func:`evaluate`, :func:`acceleration` and :func:`evaluate_all` evaluate a
core configuration in the native core (``omnictrl._core.eval_reference``),
for the Python loops, plots and the feasibility check; :func:`body_velocity`
rotates the result into the body frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _native

__all__ = [
    "CORE_TYPES",
    "acceleration",
    "body_velocity",
    "circle_config",
    "evaluate",
    "evaluate_all",
    "lemniscate_config",
    "sinusoid_config",
    "waypoints_config",
]

FloatArray = NDArray[np.float64]

#: Reference forms the native core accepts (``reference.type`` of its config).
CORE_TYPES: tuple[str, ...] = ("sinusoid", "spline")


class HasCoreConfig(Protocol):
    """A scenario reference: anything with a ``to_core()`` method."""

    def to_core(self) -> dict[str, Any]:
        """The reference in the core's form."""
        ...


# --------------------------------------------------------------------------
# Scenario types -> core forms
# --------------------------------------------------------------------------


def sinusoid_config(
    *,
    amplitude: Sequence[float],
    omega: Sequence[float],
    phase: Sequence[float],
    offset: Sequence[float],
    rate: Sequence[float] = (0.0, 0.0, 0.0),
) -> dict[str, Any]:
    """The core's sinusoid form.

    Parameters
    ----------
    amplitude : sequence of 3 float
        Amplitudes, (m, m, rad).
    omega : sequence of 3 float
        Angular frequencies, rad/s.
    phase : sequence of 3 float
        Phases, rad.
    offset : sequence of 3 float
        Constant offsets, (m, m, rad).
    rate : sequence of 3 float
        Linear rates, (m/s, m/s, rad/s).

    Returns
    -------
    dict
        ``{"type": "sinusoid", "amplitude", "omega", "phase", "offset", "rate"}``
        with lists of 3 floats.
    """
    return {
        "type": "sinusoid",
        "amplitude": [float(x) for x in amplitude],
        "omega": [float(x) for x in omega],
        "phase": [float(x) for x in phase],
        "offset": [float(x) for x in offset],
        "rate": [float(x) for x in rate],
    }


def circle_config(
    *,
    radius: float,
    omega: float,
    centre: Sequence[float],
    phase: float,
    heading: str,
    theta0: float,
) -> dict[str, Any]:
    """A circle as the core's sinusoid-with-rate form.

    The position is ``centre + radius (cos phi, sin phi)`` with
    ``phi = omega t + phase``; ``omega < 0`` runs clockwise. The heading is

    * ``"tangent"``: the direction of travel plus ``theta0``,
      ``theta_r = phi + pi/2 + theta0`` (``phi - pi/2 + theta0`` when
      ``omega < 0``), so the robot turns at the rate ``omega``;
    * ``"fixed"``: ``theta_r = theta0``.

    Parameters
    ----------
    radius : float
        Radius, m.
    omega : float
        Angular speed along the circle, rad/s.
    centre : sequence of 2 float
        Centre (x, y), m.
    phase : float
        Angle phi on the circle at t = 0, rad.
    heading : {"tangent", "fixed"}
        Heading law.
    theta0 : float
        Heading offset (``"tangent"``) or constant heading (``"fixed"``), rad.

    Returns
    -------
    dict
        The core's sinusoid form (see :func:`sinusoid_config`).
    """
    if heading == "tangent":
        side = -0.5 * math.pi if omega < 0 else 0.5 * math.pi
        theta_offset, theta_rate = phase + side + theta0, omega
    elif heading == "fixed":
        theta_offset, theta_rate = theta0, 0.0
    else:
        raise ValueError(f"heading = {heading!r}: allowed values: 'tangent', 'fixed'")
    return sinusoid_config(
        amplitude=(radius, radius, 0.0),
        omega=(omega, omega, 0.0),
        phase=(phase + 0.5 * math.pi, phase, 0.0),  # cos(x) = sin(x + pi/2)
        offset=(centre[0], centre[1], theta_offset),
        rate=(0.0, 0.0, theta_rate),
    )


def lemniscate_config(
    *,
    a: float,
    omega: float,
    centre: Sequence[float],
    phase: float,
    theta0: float,
    theta_amplitude: float,
) -> dict[str, Any]:
    """A figure eight (lemniscate of Gerono) as the core's sinusoid form.

    With ``phi = omega t + phase``::

        x_r = cx + a sin(phi)
        y_r = cy + (a / 2) sin(2 phi)
        theta_r = theta0 + theta_amplitude sin(phi)

    One figure eight takes ``2 pi / |omega|`` seconds; ``theta_amplitude = 0``
    is a fixed heading.

    Parameters
    ----------
    a : float
        Half-width of the figure along x, m (its half-height along y is a/2).
    omega : float
        Angular frequency of the x motion, rad/s.
    centre : sequence of 2 float
        Centre (crossing point) (x, y), m.
    phase : float
        Phase of phi at t = 0, rad.
    theta0 : float
        Mean heading, rad.
    theta_amplitude : float
        Amplitude of the heading oscillation, rad.

    Returns
    -------
    dict
        The core's sinusoid form (see :func:`sinusoid_config`).
    """
    return sinusoid_config(
        amplitude=(a, 0.5 * a, theta_amplitude),
        omega=(omega, 2.0 * omega, omega),
        phase=(phase, 2.0 * phase, phase),
        offset=(centre[0], centre[1], theta0),
        rate=(0.0, 0.0, 0.0),
    )


def waypoints_config(*, poses: ArrayLike, times: ArrayLike) -> dict[str, Any]:
    """A clamped cubic spline through timed poses, in the core's spline form.

    The spline is ``scipy.interpolate.CubicSpline(times, poses,
    bc_type="clamped")``: it passes through every pose at its time, is twice
    continuously differentiable, and starts and ends at rest (``q_r' = 0``
    at the first and the last time).

    Parameters
    ----------
    poses : array_like, shape (N, 3)
        Poses (x, y, theta), (m, m, rad), N >= 2.
    times : array_like, shape (N,)
        Their times, s, strictly increasing.

    Returns
    -------
    dict
        ``{"type": "spline", "breaks": [N floats], "coeffs": (N - 1) x 3 x 4
        nested lists}``, ``coeffs[j][i] = [c0, c1, c2, c3]`` of axis i on
        segment j in the local variable ``s = t - times[j]``.

    Raises
    ------
    ValueError
        If the shapes do not match or the times are not strictly increasing.
    ImportError
        If scipy is not installed.
    """
    try:
        from scipy.interpolate import CubicSpline
    except ImportError as exc:  # pragma: no cover - scipy is installed with the package tests
        raise ImportError('the "waypoints" reference needs scipy (pip install scipy)') from exc
    p = np.asarray(poses, dtype=np.float64)
    t = np.asarray(times, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or t.shape != (p.shape[0],) or p.shape[0] < 2:
        raise ValueError(f"poses of shape {p.shape} and times of shape {t.shape} do not match")
    if not np.all(np.diff(t) > 0):
        raise ValueError("times must be strictly increasing")
    spline = CubicSpline(t, p, axis=0, bc_type="clamped")
    # spline.c has shape (4, N - 1, 3), highest power first.
    coeffs = np.transpose(spline.c[::-1], (1, 2, 0))  # (N - 1, 3, 4): c0..c3
    return {
        "type": "spline",
        "breaks": [float(x) for x in t],
        "coeffs": np.ascontiguousarray(coeffs).tolist(),
    }


# --------------------------------------------------------------------------
# Evaluation
# --------------------------------------------------------------------------


def _core_form(reference: Mapping[str, Any] | HasCoreConfig) -> Mapping[str, Any]:
    if isinstance(reference, Mapping):
        return reference
    to_core = getattr(reference, "to_core", None)
    if to_core is None:
        raise TypeError(f"not a reference configuration: {reference!r}")
    config: Mapping[str, Any] = to_core()
    return config


def _times(t: ArrayLike) -> FloatArray:
    return np.atleast_1d(np.asarray(t, dtype=np.float64)).reshape(-1)


def evaluate_all(
    reference: Mapping[str, Any] | HasCoreConfig, t: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The reference pose and its first two derivatives, as the native core evaluates them.

    Parameters
    ----------
    reference : Mapping or scenario reference
        The core's reference configuration (``Scenario.to_config()["reference"]``,
        type ``"sinusoid"`` or ``"spline"``), or a scenario reference object
        (anything with ``to_core()``).
    t : array_like, shape (n,) or scalar
        Times, s.

    Returns
    -------
    q_r : ndarray, shape (n, 3)
        Pose (x_r, y_r, theta_r), (m, m, rad).
    q_r_dot : ndarray, shape (n, 3)
        Its time derivative, (m/s, m/s, rad/s).
    q_r_ddot : ndarray, shape (n, 3)
        Its second time derivative, (m/s^2, m/s^2, rad/s^2).

    Raises
    ------
    ConfigError
        For an unknown reference type or inconsistent spline arrays (a
        ``ValueError``).
    ImportError
        If the native core is not built.

    Notes
    -----
    ``omnictrl._core.eval_reference``: the values the core's simulator feeds
    its controller. A spline holds its end poses at rest: ``q_r'`` and
    ``q_r''`` are zero for ``t <= t_0`` and ``t >= t_M``.
    """
    out = _native.call("eval_reference", {"reference": dict(_core_form(reference))}, _times(t))
    return (
        np.asarray(out["q"], dtype=np.float64),
        np.asarray(out["dq"], dtype=np.float64),
        np.asarray(out["ddq"], dtype=np.float64),
    )


def evaluate(
    reference: Mapping[str, Any] | HasCoreConfig, t: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The reference pose and its derivative at the times ``t``.

    See :func:`evaluate_all` (this drops the second derivative).

    Parameters
    ----------
    reference : Mapping or scenario reference
        The core's reference configuration or a scenario reference object.
    t : array_like, shape (n,) or scalar
        Times, s.

    Returns
    -------
    q_r : ndarray, shape (n, 3)
        Pose (x_r, y_r, theta_r), (m, m, rad).
    q_r_dot : ndarray, shape (n, 3)
        Its time derivative, (m/s, m/s, rad/s).
    """
    q, dq, _ = evaluate_all(reference, t)
    return q, dq


def acceleration(reference: Mapping[str, Any] | HasCoreConfig, t: ArrayLike) -> FloatArray:
    """The second time derivative of the reference, ``q_r''(t)``.

    See :func:`evaluate_all` (this keeps only the second derivative).

    Parameters
    ----------
    reference : Mapping or scenario reference
        As for :func:`evaluate`.
    t : array_like, shape (n,) or scalar
        Times, s.

    Returns
    -------
    ndarray, shape (n, 3)
        ``q_r''``, (m/s^2, m/s^2, rad/s^2); zero where a spline holds its end
        pose (``t <= t_0`` and ``t >= t_M``).
    """
    return evaluate_all(reference, t)[2]


def body_velocity(
    q_r: ArrayLike, q_r_dot: ArrayLike, q_r_ddot: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray | None]:
    """The reference velocity in the body frame, ``V_r = S(theta_r)^T q_r'``.

    Parameters
    ----------
    q_r : array_like, shape (n, 3)
        Reference pose; only theta_r (rad) is used.
    q_r_dot : array_like, shape (n, 3)
        Its derivative, (m/s, m/s, rad/s).
    q_r_ddot : array_like, shape (n, 3), optional
        Its second derivative, (m/s^2, m/s^2, rad/s^2).

    Returns
    -------
    V_r : ndarray, shape (n, 3)
        ``S(theta_r)^T q_r'``, (m/s, m/s, rad/s).
    V_r_dot : ndarray, shape (n, 3) or None
        Its time derivative ``S^T q_r'' + (dS^T/dt) q_r'`` when ``q_r_ddot``
        is given, (m/s^2, m/s^2, rad/s^2).
    """
    q = np.atleast_2d(np.asarray(q_r, dtype=np.float64))
    dq = np.atleast_2d(np.asarray(q_r_dot, dtype=np.float64))
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    V = np.stack([c * dq[:, 0] + s * dq[:, 1], -s * dq[:, 0] + c * dq[:, 1], dq[:, 2]], axis=1)
    if q_r_ddot is None:
        return V, None
    ddq = np.atleast_2d(np.asarray(q_r_ddot, dtype=np.float64))
    w = dq[:, 2]
    dV = np.stack(
        [
            c * ddq[:, 0] + s * ddq[:, 1] + w * (-s * dq[:, 0] + c * dq[:, 1]),
            -s * ddq[:, 0] + c * ddq[:, 1] - w * (c * dq[:, 0] + s * dq[:, 1]),
            ddq[:, 2],
        ],
        axis=1,
    )
    return V, dV
