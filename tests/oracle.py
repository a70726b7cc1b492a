"""Plain-numpy reference implementation of the omnictrl plant and controller.

This module is a test oracle: an independent, deliberately literal transcription
of the paper's equations (with the project's corrections) that the native core
is checked against. It favours readability over speed: one equation per line,
each tagged with the paper's equation number, and a plain Python loop for the
sampled-data simulation.

Conventions (identical to the native core):

* vectors are 3-vectors over the axes (x, y, theta); products and divisions
  between vectors are element-wise; ``S = S(theta)``;
* the controller runs with period ``dt`` at ``t_k = k * dt``: it reads
  ``q_k, V_k, q_r(t_k), q_r'(t_k)``, computes ``tau_k`` and then advances its
  own states (``beta1, beta2, xi1, xi2, W``) by one forward-Euler step, every
  derivative taken at ``t_k``;
* the plant is integrated from ``t_k`` to ``t_k + dt`` by classical RK4 with
  ``sat(tau_k)`` held and the disturbance evaluated at the RK4 stage times.

Corrections to the printed paper used here:

* ``B[1] = (sqrt3 b1, -sqrt3 b1, 0)`` (the printed ``+sqrt3 b1`` makes B
  singular), ``a1, a3 < 0`` (viscous friction damps), ``b2`` uses the
  reduction ratio ``n``;
* the lower branch of eq. (6) is ``tau_min``;
* the cross term of eq. (25) defaults to the exact non-singular form
  ``X = cos^2(pi e2^2 / (2 b2^2)) * (S^T lambda1)``;
* ``sign(0) = 0`` in the differentiator (24).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

SQRT3 = math.sqrt(3.0)

AXES = ("x", "y", "theta")
WHEELS = ("1", "2", "3")


def _axis_columns(prefix: str) -> tuple[str, ...]:
    return tuple(f"{prefix}_{axis}" for axis in AXES)


def _wheel_columns(prefix: str) -> tuple[str, ...]:
    return tuple(f"{prefix}_{wheel}" for wheel in WHEELS)


#: Output columns, in the order of the native core's table.
COLUMNS: tuple[str, ...] = (
    *("t", "x", "y", "theta", "vx", "vy", "omega"),
    *("x_ref", "y_ref", "theta_ref"),
    *("dx_ref", "dy_ref", "dtheta_ref"),
    *_axis_columns("vr"),
    *_axis_columns("e1"),
    *_axis_columns("e2"),
    *_axis_columns("alpha"),
    *_axis_columns("alpha_dot"),
    *_axis_columns("lambda1"),
    *_axis_columns("lambda2"),
    *_axis_columns("nn"),
    *_axis_columns("beta1"),
    *_axis_columns("beta2"),
    *_axis_columns("margin1"),
    *_axis_columns("margin2"),
    *_wheel_columns("tau_cmd"),
    *_wheel_columns("tau"),
    *_wheel_columns("sat"),
    *("d_x", "d_y", "d_theta"),
    *("constraint_ok", "input_ok"),
    *_axis_columns("unmet"),
    *(
        c
        for p in ("b1_upper", "b1_lower", "b2_upper", "b2_lower", "reopened1", "reopened2")
        for c in _axis_columns(p)
    ),
    "bounds_nominal",
)


# --------------------------------------------------------------------------
# Plant: eqs. (1)-(5), (8)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class PlantCoefficients:
    """Lumped coefficients of the dynamic model (5).

    Attributes
    ----------
    a1, a2, a3, b1, b2 : float
        The paper's coefficients, with the project's signs (``a1, a3 < 0``).
    """

    a1: float
    a2: float
    a3: float
    b1: float
    b2: float

    @property
    def A1(self) -> Array:
        """Linear drift matrix ``A1 = diag(a1, a1, a3)`` of eq. (5)."""
        return np.diag([self.a1, self.a1, self.a3])

    @property
    def B(self) -> Array:
        """Corrected input matrix ``B`` of eq. (5) (second row antisymmetric)."""
        b1, b2 = self.b1, self.b2
        return np.array(
            [
                [-b1, -b1, 2.0 * b1],
                [SQRT3 * b1, -SQRT3 * b1, 0.0],  # corrected: paper prints +sqrt3 b1
                [b2, b2, b2],
            ]
        )


def plant_coefficients(params: dict[str, float]) -> PlantCoefficients:
    """Compute ``a1, a2, a3, b1, b2`` of eq. (5) from the physical parameters.

    Parameters
    ----------
    params : dict
        Keys ``m, L, r, Iv, Iw, c, n`` (kg, m, m, kg m^2, kg m^2, N m s, -).

    Returns
    -------
    PlantCoefficients
        The lumped coefficients.
    """
    m, L, r = params["m"], params["L"], params["r"]
    Iv, Iw, c, n = params["Iv"], params["Iw"], params["c"], params["n"]
    D1 = 3.0 * Iw + 2.0 * m * r**2  # denominator of a1, a2, b1 (5)
    D2 = 3.0 * Iw * L**2 + Iv * r**2  # denominator of a3, b2 (5)
    return PlantCoefficients(
        a1=-3.0 * c / D1,  # (5), negative: friction damps
        a2=2.0 * m * r**2 / D1,  # (5)
        a3=-3.0 * c * L**2 / D2,  # (5), negative: friction damps
        b1=n * r / D1,  # (5)
        b2=n * r * L / D2,  # (5), gain k of the paper is n
    )


def rotation(theta: float) -> Array:
    """Kinematic matrix ``S(theta)`` of eq. (1) (body frame to world frame)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def drift(V: Array, coeffs: PlantCoefficients) -> Array:
    """Model term ``G(V) = A1 V + F(V)`` of eqs. (5) and (9).

    Parameters
    ----------
    V : ndarray, shape (3,)
        Body-frame velocity ``(vx, vy, omega)``.
    coeffs : PlantCoefficients
        Plant coefficients.

    Returns
    -------
    ndarray, shape (3,)
        ``A1 V + F(V)`` with ``F(V) = (a2 w vy, -a2 w vx, 0)``.
    """
    vx, vy, w = V
    A1V = np.array([coeffs.a1 * vx, coeffs.a1 * vy, coeffs.a3 * w])  # (5)
    F = np.array([coeffs.a2 * w * vy, -coeffs.a2 * w * vx, 0.0])  # (5)
    return A1V + F


def disturbance(t: float, dist: dict[str, Any]) -> Array:
    """External disturbance ``d(t) = amp sin(omega t + phase) + bias`` (5)."""
    amp = np.asarray(dist["amplitude"], dtype=float)
    omega = np.asarray(dist["omega"], dtype=float)
    phase = np.asarray(dist["phase"], dtype=float)
    bias = np.asarray(dist["bias"], dtype=float)
    return amp * np.sin(omega * t + phase) + bias


def plant_derivative(
    t: float,
    state: Array,
    sat_tau: Array,
    coeffs: PlantCoefficients,
    B: Array,
    dist: dict[str, Any],
) -> Array:
    """Right-hand side of the closed-loop plant (8) for the state ``(q, V)``.

    Parameters
    ----------
    t : float
        Time (s), at which the disturbance is evaluated.
    state : ndarray, shape (6,)
        ``(x, y, theta, vx, vy, omega)``.
    sat_tau : ndarray, shape (3,)
        Saturated wheel torques, held constant over the control period.
    coeffs : PlantCoefficients
        True plant coefficients.
    B : ndarray, shape (3, 3)
        True input matrix.
    dist : dict
        Disturbance parameters.

    Returns
    -------
    ndarray, shape (6,)
        ``(q', V')``.
    """
    q, V = state[:3], state[3:]
    q_dot = rotation(q[2]) @ V  # (1)
    V_dot = drift(V, coeffs) + B @ sat_tau + disturbance(t, dist)  # (5)(8)
    return np.concatenate([q_dot, V_dot])


def rk4_step(
    t: float,
    state: Array,
    h: float,
    sat_tau: Array,
    coeffs: PlantCoefficients,
    B: Array,
    dist: dict[str, Any],
) -> Array:
    """One classical RK4 step of length ``h`` of the plant with torque held."""
    k1 = plant_derivative(t, state, sat_tau, coeffs, B, dist)
    k2 = plant_derivative(t + h / 2, state + h / 2 * k1, sat_tau, coeffs, B, dist)
    k3 = plant_derivative(t + h / 2, state + h / 2 * k2, sat_tau, coeffs, B, dist)
    k4 = plant_derivative(t + h, state + h * k3, sat_tau, coeffs, B, dist)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# --------------------------------------------------------------------------
# Reference trajectory
# --------------------------------------------------------------------------


def reference(t: float, ref: dict[str, Any]) -> tuple[Array, Array]:
    """Sinusoidal reference ``q_r(t)`` and its analytic derivative ``q_r'(t)``.

    Parameters
    ----------
    t : float
        Time (s).
    ref : dict
        Keys ``amplitude, omega, phase, offset`` (3-vectors).

    Returns
    -------
    q_r, q_r_dot : ndarray, shape (3,)
        Reference pose and its time derivative.
    """
    amp = np.asarray(ref["amplitude"], dtype=float)
    omega = np.asarray(ref["omega"], dtype=float)
    phase = np.asarray(ref["phase"], dtype=float)
    offset = np.asarray(ref["offset"], dtype=float)
    q_r = amp * np.sin(omega * t + phase) + offset
    q_r_dot = amp * omega * np.cos(omega * t + phase)
    return q_r, q_r_dot


# --------------------------------------------------------------------------
# Barrier terms: eqs. (15)-(18)
# --------------------------------------------------------------------------


def sinc_u(u: Array) -> Array:
    """``sin(u) / u`` with its limit 1 for ``|u| < 1e-8``."""
    u = np.asarray(u, dtype=float)
    tiny = np.abs(u) < 1e-8
    safe_u = np.where(tiny, 1.0, u)
    return np.where(tiny, 1.0, np.sin(safe_u) / safe_u)


def barrier_h(e: Array, b: Array) -> Array:
    """Barrier term ``h(e, b) = b^2 sin(pi e^2 / b^2) / (2 pi e)`` of (18), (25).

    Evaluated as ``(e / 2) * sin(u) / u`` with ``u = pi e^2 / b^2``, which is
    regular at ``e = 0`` (the limit is ``e / 2``).

    Parameters
    ----------
    e : ndarray
        Error, inside the constraint set ``|e| < b``.
    b : ndarray
        Bound, ``b > 0``.

    Returns
    -------
    ndarray
        ``h(e, b)``, element-wise.
    """
    u = np.pi * e**2 / b**2
    return (e / 2) * sinc_u(u)  # (18), (25)


def barrier_lambda(e: Array, b: Array) -> Array:
    """Barrier gradient ``lambda = e / cos^2(pi e^2 / (2 b^2))`` of eq. (16)."""
    return e / np.cos(np.pi * e**2 / (2 * b**2)) ** 2  # (16)


def clip_to_set(e: Array, b: Array, barrier_clip: float) -> Array:
    """Clamp the error to ``|e| <= (1 - barrier_clip) b`` for the barrier terms.

    The barrier terms are defined only inside the constraint set ``|e| < b``
    and grow without bound towards its edge. They are evaluated at the
    clamped error, so that they, and hence the torque, stay finite and
    bounded, also for a state outside the set. Errors with
    ``|e| <= (1 - barrier_clip) b`` are returned unchanged.
    """
    limit = (1.0 - barrier_clip) * b
    return np.clip(e, -limit, limit)


# --------------------------------------------------------------------------
# RBF network: eqs. (9), (35)
# --------------------------------------------------------------------------


def rbf_centres(ctrl: dict[str, Any]) -> Array:
    """Centres ``c_j`` of the RBF network, shape ``(N, 3)``.

    Explicit centres are used if given; otherwise ``c_j = (c, c, c)`` with
    ``c`` in ``linspace(lo, hi, N)`` (a single node sits at the midpoint).
    """
    n_nodes = int(ctrl["rbf_nodes"])
    explicit = ctrl.get("rbf_centres")
    if explicit is not None:
        centres = np.asarray(explicit, dtype=float)
        return centres.reshape(n_nodes, 3)
    lo, hi = ctrl.get("rbf_centre_range", [-1.0, 1.0])
    if n_nodes == 1:
        return np.full((1, 3), (lo + hi) / 2)
    c = np.linspace(lo, hi, n_nodes)
    return np.repeat(c[:, None], 3, axis=1)


def rbf_basis(x: Array, centres: Array, width: float) -> Array:
    """Gaussian basis ``phi_j(x) = exp(-|x - c_j|^2 / sigma^2)`` of eq. (9).

    Parameters
    ----------
    x : ndarray, shape (3,)
        Network input (the body-frame velocity V).
    centres : ndarray, shape (N, 3)
        Centres ``c_j``.
    width : float
        Width ``sigma``.

    Returns
    -------
    ndarray, shape (N,)
        Activations.
    """
    sq_dist = np.sum((x[None, :] - centres) ** 2, axis=1)
    return np.exp(-sq_dist / width**2)  # (9)


# --------------------------------------------------------------------------
# Controller: eqs. (10)-(12), (16), (18), (24), (25), (34), (35)
# --------------------------------------------------------------------------


@dataclass
class ControllerState:
    """Internal states of the controller.

    Attributes
    ----------
    beta1, beta2 : ndarray, shape (3,)
        Auxiliary (saturation compensation) system (10).
    xi1, xi2 : ndarray, shape (3,)
        Levant differentiator (24).
    W : ndarray, shape (3, N)
        RBF weights, row ``i`` is ``W_i`` of (35).
    """

    beta1: Array
    beta2: Array
    xi1: Array
    xi2: Array
    W: Array


@dataclass(frozen=True)
class ControllerParams:
    """Resolved controller parameters (vectors as arrays)."""

    k1: Array
    k2: Array
    b1: Array
    b2: Array
    L1: Array
    L2: Array
    r1: float
    r2: float
    rho: float
    rho_w: float
    centres: Array
    width: float
    tau_min: Array
    tau_max: Array
    cross_term: str
    cross_eps: float
    compensation: str
    barrier_clip: float
    B_model: Array

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ControllerParams:
        """Build from the config dict (``model`` defaults to ``plant``)."""
        ctrl = config["controller"]
        model = config.get("model") or config["plant"]

        def vec(key: str) -> Array:
            return np.asarray(ctrl[key], dtype=float).reshape(3)

        return cls(
            k1=vec("k1"),
            k2=vec("k2"),
            b1=vec("b1"),
            b2=vec("b2"),
            L1=vec("L1"),
            L2=vec("L2"),
            r1=float(ctrl["r1"]),
            r2=float(ctrl["r2"]),
            rho=float(ctrl["rho"]),
            rho_w=float(ctrl["rho_w"]),
            centres=rbf_centres(ctrl),
            width=float(ctrl["rbf_width"]),
            tau_min=vec("tau_min"),
            tau_max=vec("tau_max"),
            cross_term=str(ctrl.get("cross_term", "nonsingular")),
            cross_eps=float(ctrl.get("cross_eps", 1e-6)),
            compensation=str(ctrl.get("compensation", "eq7")),
            barrier_clip=float(ctrl.get("barrier_clip", 1e-3)),
            B_model=plant_coefficients(model).B,
        )


def virtual_control(
    q: Array, q_r: Array, q_r_dot: Array, beta1: Array, p: ControllerParams
) -> dict[str, Array]:
    """Position error (11), its barrier gradient (16) and virtual control (18).

    Returns
    -------
    dict
        ``e1``, ``lambda1`` and ``alpha`` (all shape (3,)), plus ``S``.
    """
    S = rotation(q[2])
    e1 = q - q_r - beta1  # (11)
    e1_b = clip_to_set(e1, p.b1, p.barrier_clip)
    lambda1 = barrier_lambda(e1_b, p.b1)  # (16)
    alpha = S.T @ (-p.k1 * barrier_h(e1_b, p.b1) + q_r_dot - p.L1 * beta1)  # (18)
    return {"S": S, "e1": e1, "lambda1": lambda1, "alpha": alpha}


def cross_term(lambda1: Array, lambda2: Array, e2: Array, S: Array, p: ControllerParams) -> Array:
    """Term ``X`` of eq. (25) cancelling ``sum_i lambda1_i (S e2)_i``.

    ``"nonsingular"``: ``X = cos^2(pi e2^2 / (2 b2^2)) * (S^T lambda1)``.
    ``"paper"``: ``X = lambda1 * (S e2) / lambda2`` as printed, regularised as
    ``lambda1 * (S e2) * lambda2 / (lambda2^2 + cross_eps^2)`` to stay finite
    (it still amplifies ``S e2`` by up to ``1 / (2 cross_eps)`` near
    ``lambda2 = 0``, which is the failure this mode exists to show).
    """
    if p.cross_term == "nonsingular":
        e2_b = clip_to_set(e2, p.b2, p.barrier_clip)
        return np.cos(np.pi * e2_b**2 / (2 * p.b2**2)) ** 2 * (S.T @ lambda1)
    if p.cross_term == "paper":
        inv_lambda2 = lambda2 / (lambda2**2 + p.cross_eps**2)  # ~ 1 / lambda2
        return lambda1 * (S @ e2) * inv_lambda2  # (25), as printed
    raise ValueError(f"unknown cross_term {p.cross_term!r}")


def saturate(tau: Array, tau_min: Array, tau_max: Array) -> Array:
    """Input saturation (6): ``clamp(tau, tau_min, tau_max)`` per wheel."""
    return np.minimum(np.maximum(tau, tau_min), tau_max)  # (6), lower branch tau_min


def saturation_error(tau: Array, sat_tau: Array, convention: str) -> Array:
    """``dtau`` fed to the auxiliary system (10), per convention.

    ``"eq7"``: ``tau - sat(tau)``; ``"eq21"``: ``sat(tau) - tau``; ``"off"``: 0.
    """
    if convention == "eq7":
        return tau - sat_tau  # (7)
    if convention == "eq21":
        return sat_tau - tau  # (21)
    if convention == "off":
        return np.zeros(3)
    raise ValueError(f"unknown compensation {convention!r}")


def controller_output(
    q: Array,
    V: Array,
    q_r: Array,
    q_r_dot: Array,
    state: ControllerState,
    p: ControllerParams,
) -> dict[str, Array]:
    """All controller terms at one sampling instant.

    Parameters
    ----------
    q, V : ndarray, shape (3,)
        Measured pose and body-frame velocity.
    q_r, q_r_dot : ndarray, shape (3,)
        Reference pose and its derivative.
    state : ControllerState
        Controller states at this instant (not modified).
    p : ControllerParams
        Controller parameters.

    Returns
    -------
    dict
        ``S, e1, lambda1, alpha, e2, lambda2, xi1_dot, xi2_dot, phi, nn, X,
        tau_cmd, tau, dtau``.
    """
    out = virtual_control(q, q_r, q_r_dot, state.beta1, p)
    S, lambda1, alpha = out["S"], out["lambda1"], out["alpha"]
    e2 = V - alpha - state.beta2  # (12)
    e2_b = clip_to_set(e2, p.b2, p.barrier_clip)
    lambda2 = barrier_lambda(e2_b, p.b2)  # (16)
    s = np.sign(state.xi1 - alpha)  # sign(0) = 0
    xi1_dot = -p.r1 * np.sqrt(np.abs(state.xi1 - alpha)) * s + state.xi2  # (24)
    xi2_dot = -p.r2 * s  # (24)
    phi = rbf_basis(V, p.centres, p.width)  # (9), input x = V
    nn = state.W @ phi  # (9): nn_i = W_i^T phi
    X = cross_term(lambda1, lambda2, e2, S, p)  # (25)
    u = -p.k2 * barrier_h(e2_b, p.b2) - X - p.L2 * state.beta2 - nn + xi1_dot  # (25) tau_1 bracket
    u = u - 1.5 * lambda2  # (34) tau_2 bracket
    tau_cmd = np.linalg.solve(p.B_model, u)  # (25)(34): B^-1 [...]
    tau = saturate(tau_cmd, p.tau_min, p.tau_max)  # (6)
    dtau = saturation_error(tau_cmd, tau, p.compensation)  # (7) or (21)
    out.update(
        e2=e2,
        lambda2=lambda2,
        xi1_dot=xi1_dot,
        xi2_dot=xi2_dot,
        phi=phi,
        nn=nn,
        X=X,
        tau_cmd=tau_cmd,
        tau=tau,
        dtau=dtau,
        unmet=u - p.B_model @ tau,  # the demand the wheels did not deliver
    )
    return out


def controller_update(
    state: ControllerState,
    terms: dict[str, Array],
    dt: float,
    p: ControllerParams,
) -> ControllerState:
    """Forward-Euler step of the controller states, derivatives at ``t_k``.

    Parameters
    ----------
    state : ControllerState
        States at ``t_k``.
    terms : dict
        Output of :func:`controller_output` at ``t_k``.
    dt : float
        Control period (s).
    p : ControllerParams
        Controller parameters.

    Returns
    -------
    ControllerState
        States at ``t_k + dt``.
    """
    S, lambda2, phi = terms["S"], terms["lambda2"], terms["phi"]
    beta1_dot = -p.L1 * state.beta1 + S @ state.beta2  # (10)
    beta2_dot = -p.L2 * state.beta2 + p.B_model @ terms["dtau"]  # (10)
    W_dot = p.rho * (lambda2[:, None] * phi[None, :] - p.rho_w * state.W)  # (35)
    return ControllerState(
        beta1=state.beta1 + dt * beta1_dot,
        beta2=state.beta2 + dt * beta2_dot,
        xi1=state.xi1 + dt * terms["xi1_dot"],
        xi2=state.xi2 + dt * terms["xi2_dot"],
        W=state.W + dt * W_dot,
    )


# --------------------------------------------------------------------------
# Sampled-data simulation
# --------------------------------------------------------------------------


def paper_config() -> dict[str, Any]:
    """Configuration of the paper's simulation (the ``paper`` scenario).

    Returns
    -------
    dict
        A fresh config dict in the native core's format.
    """
    plant = {"m": 9.0, "L": 0.4, "r": 0.05, "Iv": 11.0, "Iw": 0.05, "c": 0.02, "n": 1.0}
    return {
        "plant": dict(plant),
        "model": dict(plant),
        "controller": {
            "k1": [0.5, 0.5, 0.5],
            "k2": [0.1, 0.1, 0.1],
            "b1": [0.5, 0.5, 0.5],
            "b2": [0.5, 0.5, 0.5],
            "L1": [20.0, 20.0, 20.0],
            "L2": [20.0, 20.0, 20.0],
            "r1": 1.1,
            "r2": 1.1,
            "rho": 2.0,
            "rho_w": 2.0,
            "rbf_nodes": 11,
            "rbf_centres": None,
            "rbf_centre_range": [-1.0, 1.0],
            "rbf_width": 2.0,
            "tau_min": [-300.0, -300.0, -300.0],
            "tau_max": [300.0, 300.0, 300.0],
            "cross_term": "nonsingular",
            "cross_eps": 1e-6,
            "compensation": "eq7",
            "barrier_clip": 1e-3,
        },
        "reference": {
            "type": "sinusoid",
            "amplitude": [1.5, 1.0, 1.0],
            "omega": [0.1, 0.2, 0.1],
            "phase": [0.0, 0.0, 0.0],
            "offset": [0.0, 0.0, 0.0],
        },
        "disturbance": {
            "amplitude": [0.01, 0.01, 0.01],
            "omega": [1.0, 2.0, 3.0],
            "phase": [0.0, 0.0, 0.0],
            "bias": [0.0, 0.0, 0.0],
        },
        "initial": {
            "q": [0.4, -0.4, 0.3],
            "V": [0.1, 0.1, 0.1],
            "beta1": [0.0, 0.0, 0.0],
            "beta2": [0.0, 0.0, 0.0],
        },
        "sim": {"duration": 60.0, "dt": 1e-3, "substeps": 1},
    }


def _row(
    t: float,
    q: Array,
    V: Array,
    q_r: Array,
    q_r_dot: Array,
    state: ControllerState,
    terms: dict[str, Array],
    d: Array,
    p: ControllerParams,
) -> list[float]:
    """One output row, in the order of :data:`COLUMNS`."""
    e1, e2 = terms["e1"], terms["e2"]
    vr = terms["S"].T @ q_r_dot
    margin1 = p.b1 - np.abs(e1)
    margin2 = p.b2 - np.abs(e2)
    saturated = (terms["tau_cmd"] > p.tau_max) | (terms["tau_cmd"] < p.tau_min)
    constraint_ok = bool(np.all(margin1 > 0) and np.all(margin2 > 0))
    input_ok = bool(np.all(np.isfinite(q)) and np.all(np.isfinite(V)))
    parts = [
        [t],
        q,
        V,
        q_r,
        q_r_dot,
        vr,
        e1,
        e2,
        terms["alpha"],
        terms["xi1_dot"],
        terms["lambda1"],
        terms["lambda2"],
        terms["nn"],
        state.beta1,
        state.beta2,
        margin1,
        margin2,
        terms["tau_cmd"],
        terms["tau"],
        saturated.astype(float),
        d,
        [float(constraint_ok), float(input_ok)],
        terms["unmet"],
        # The paper's constant, symmetric bounds, never re-opened (docs/funnels.md).
        p.b1,
        p.b1,
        p.b2,
        p.b2,
        np.zeros(6),
        [1.0],
    ]
    return [float(v) for part in parts for v in part]


def simulate(config: dict[str, Any], *, duration: float | None = None) -> dict[str, Array]:
    """Run the sampled-data closed loop.

    Parameters
    ----------
    config : dict
        Config dict in the native core's format (see :func:`paper_config`).
    duration : float, optional
        Overrides ``config["sim"]["duration"]`` (s).

    Returns
    -------
    dict of str to ndarray
        One array of length ``n_steps + 1`` per name in :data:`COLUMNS`; row
        ``k`` holds the plant state at ``t_k = k dt``, the controller's terms
        at ``t_k`` and the torque applied over ``[t_k, t_k + dt)``.
    """
    config = copy.deepcopy(config)
    sim = config["sim"]
    dt = float(sim["dt"])
    T = float(sim["duration"] if duration is None else duration)
    n_steps = round(T / dt)
    substeps = int(sim["substeps"])
    h = dt / substeps

    p = ControllerParams.from_config(config)
    plant_coeffs = plant_coefficients(config["plant"])
    B_plant = plant_coeffs.B
    ref, dist, init = config["reference"], config["disturbance"], config["initial"]

    x = np.concatenate([np.asarray(init["q"], dtype=float), np.asarray(init["V"], dtype=float)])
    beta1 = np.asarray(init["beta1"], dtype=float)
    beta2 = np.asarray(init["beta2"], dtype=float)
    q_r0, q_r_dot0 = reference(0.0, ref)
    alpha0 = virtual_control(x[:3], q_r0, q_r_dot0, beta1, p)["alpha"]
    state = ControllerState(
        beta1=beta1.copy(),
        beta2=beta2.copy(),
        xi1=alpha0.copy(),  # xi1(0) = alpha(0)
        xi2=np.zeros(3),  # xi2(0) = 0
        W=np.zeros((3, len(p.centres))),  # W(0) = 0
    )

    rows: list[list[float]] = []
    for k in range(n_steps + 1):
        t_k = k * dt
        q, V = x[:3].copy(), x[3:].copy()
        q_r, q_r_dot = reference(t_k, ref)
        terms = controller_output(q, V, q_r, q_r_dot, state, p)
        rows.append(_row(t_k, q, V, q_r, q_r_dot, state, terms, disturbance(t_k, dist), p))
        if k == n_steps:
            break
        state = controller_update(state, terms, dt, p)
        for j in range(substeps):
            x = rk4_step(t_k + j * h, x, h, terms["tau"], plant_coeffs, B_plant, dist)

    table = np.array(rows)
    return {name: table[:, i].copy() for i, name in enumerate(COLUMNS)}


def robot_model(
    wheels: list[Any], m: float, Iv: float, Iw: float, c: float, n: float
) -> dict[str, Array]:
    """Rigid-body model of N wheels, by Lagrange with the rollers' inertia neglected.

    ``wheels``: items with ``position (px, py)``, ``direction (dx, dy)``,
    ``radius`` and ``roller_angle`` gamma. Returns ``J`` (N x 3, w = J V),
    ``M`` (3 x 3), ``B = n M^-1 J^T`` (3 x N) and ``A = -c M^-1 J^T J``.
    """
    rows = []
    for w in wheels:
        (px, py), (dx, dy) = w.position, w.direction
        ax, ay = -dy, dx  # a = z x d
        ex = dx + math.tan(w.roller_angle) * ax  # e = d + tan(gamma) a
        ey = dy + math.tan(w.roller_angle) * ay
        rows.append([ex / w.radius, ey / w.radius, (px * ey - py * ex) / w.radius])
    J = np.array(rows)
    M = np.diag([m, m, Iv]) + Iw * J.T @ J  # kinetic energy: V^T M V / 2
    return {"J": J, "M": M, "B": n * np.linalg.solve(M, J.T), "A": -c * np.linalg.solve(M, J.T @ J)}
