"""Feasibility: warnings (never errors) about a valid scenario likely to perform badly."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .. import _native
from .. import references as _references
from ..errors import ConfigError
from .checks import vec_text as _vec_text
from .fields import Vec3
from .fields import num as _num

if TYPE_CHECKING:
    from .model import Scenario
    from .sections import ControllerParams

__all__ = [
    "FEASIBILITY_SAMPLES",
    "H_PEAK",
    "MAX_DT_RATE",
    "NOISE_BOUND_FRACTION",
    "Feasibility",
    "feasibility",
    "feasibility_report",
]

#: ``max |h(e, b)| / b`` over ``|e| < b`` for the barrier term h of (18):
#: ``max_x sin(pi x^2) / (2 pi x)`` on (0, 1), reached at x = 0.6091.
H_PEAK: float = 0.24013068
#: Largest ``dt * rate`` accepted without a warning.
MAX_DT_RATE: float = 0.1
#: Largest number of time samples of the reference the feasibility check uses.
FEASIBILITY_SAMPLES: int = 100_001
#: A measurement noise of 3 std above this fraction of a bound gives a warning.
NOISE_BOUND_FRACTION: float = 0.2

_AXIS_NAMES = ("x", "y", "theta")


@dataclass(frozen=True)
class Feasibility:
    """Pre-run estimates of what a scenario asks of its controller.

    All maxima are over the run ``0 <= t <= n_steps dt`` (sampled at most
    :data:`FEASIBILITY_SAMPLES` times, and at every spline break).

    Attributes
    ----------
    p1 : Vec3
        ``max |q_r|`` per axis, (m, m, rad).
    p2 : Vec3
        ``max |V_r|`` per axis, ``V_r = S(theta_r)^T q_r'``, (m/s, m/s, rad/s).
    eta1, eta2 : Vec3
        Assumed bounds on ``|beta1|``, ``|beta2|``: their initial values (the
        auxiliary system (10) stays at rest while no wheel saturates).
    alpha_max : Vec3
        Bound on ``|alpha|`` of (18) inside the constraint set:
        ``k1 H_PEAK b1 + |q_r'| + L1 eta1`` per axis, the x and y components
        combined as a Euclidean norm (the rotation S^T mixes them).
    y1 : Vec3
        Implied bound on the pose, ``|q| < b1 + p1 + eta1``, (m, m, rad).
    y2 : Vec3
        Implied bound on the body velocity, ``|V| < b2 + alpha_max + eta2``.
    tau_ref_min, tau_ref_max : Vec3
        Extremes per wheel of the torque the reference needs on the nominal
        model, ``tau = B^-1 (V_r' - A1 V_r - F(V_r))``, N m.
    tau_ref_time : Vec3
        Time of the largest ``|tau|`` per wheel, s.
    rates : dict of str to float
        Rates of the closed loop linearised at zero error, 1/s.
    dt_rate : float
        ``sim.dt * max(rates)``.
    warnings : tuple of str
        The warnings, in the order bounds, torque, controller period, noise.
    """

    p1: Vec3
    p2: Vec3
    eta1: Vec3
    eta2: Vec3
    alpha_max: Vec3
    y1: Vec3
    y2: Vec3
    tau_ref_min: Vec3
    tau_ref_max: Vec3
    tau_ref_time: Vec3
    rates: dict[str, float]
    dt_rate: float
    warnings: tuple[str, ...]

    def summary(self) -> list[str]:
        """The estimates as text, one line each (what ``omnictrl validate -v`` prints).

        Returns
        -------
        list of str
        """
        fastest = max(self.rates, key=lambda k: self.rates[k])
        return [
            f"reference: p1 = max|q_r| = {_vec_text(self.p1)} (m, m, rad),"
            f" p2 = max|V_r| = {_vec_text(self.p2)} (m/s, m/s, rad/s)",
            f"implied state bounds: y1 = b1 + p1 + eta1 = {_vec_text(self.y1)},"
            f" y2 = b2 + max|alpha| + eta2 = {_vec_text(self.y2)}"
            f" (max|alpha| <= {_vec_text(self.alpha_max)}, eta1 = {_vec_text(self.eta1)},"
            f" eta2 = {_vec_text(self.eta2)})",
            f"reference torque on the nominal model: min {_vec_text(self.tau_ref_min)},"
            f" max {_vec_text(self.tau_ref_max)} N m",
            f"fastest closed-loop rate: {self.rates[fastest]:.4g} 1/s ({fastest});"
            f" dt * rate = {self.dt_rate:.3g} (warning above {MAX_DT_RATE})",
        ]


def feasibility(scenario: Scenario) -> list[str]:
    """Warnings about a valid scenario that is likely to perform badly.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.

    Returns
    -------
    list of str
        One message per finding, empty when there is nothing to report:

        * bound selection: the implied velocity bound ``y2 = b2 + max|alpha| +
          eta2`` reaches beyond the span of the RBF network (its centres
          widened by one width), where the network cannot represent G(V);
        * torque: following the reference on the nominal model needs a
          torque outside ``[tau_min, tau_max]``, so the wheels saturate even
          without tracking error and beta1, beta2 leave zero;
        * controller period: ``sim.dt`` times the fastest closed-loop rate
          exceeds :data:`MAX_DT_RATE`;
        * noise: 3 standard deviations of the measurement noise exceed
          :data:`NOISE_BOUND_FRACTION` of a bound b1 or b2;
        * bound rate: a bound's shape opens (``b' > 0``) faster than its
          gain can follow, ``k <= 2 b'/b`` somewhere along the run (the
          moving bounds of docs/funnels.md). The implied state bounds above
          take the largest set along the run.
    """
    return list(feasibility_report(scenario).warnings)


def feasibility_report(scenario: Scenario) -> Feasibility:
    """The estimates behind :func:`feasibility`, with its warnings.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.

    Returns
    -------
    Feasibility
        The reference, the model's drift and the inverse of B are the native
        core's (``eval_reference``, ``drift``, ``input_matrix``).

    Raises
    ------
    ImportError
        If the native core is not built.
    """
    s = scenario
    c = s.controller
    ref = s.reference.to_core()
    duration = s.n_steps * s.sim.dt
    t = np.linspace(0.0, duration, min(s.n_steps + 1, FEASIBILITY_SAMPLES))
    if ref["type"] == "spline":
        breaks = np.asarray(ref["breaks"], dtype=np.float64)
        t = np.union1d(t, breaks[(breaks > 0.0) & (breaks < duration)])
    q_r, dq_r, ddq_r = _references.evaluate_all(ref, t)
    V_r, dV_r = _references.body_velocity(q_r, dq_r, ddq_r)
    assert dV_r is not None

    # The bounds along the funnel (the core's shapes); the largest set bounds
    # the states, the fastest opening must be one the gains can follow.
    funnel = _native.call("nominal_bounds", s.to_config(), t)
    b1 = np.max(funnel["b1"], axis=0) * np.maximum(1.0, funnel["lower1"])
    b2 = np.max(funnel["b2"], axis=0) * np.maximum(1.0, funnel["lower2"])
    p1 = np.max(np.abs(q_r), axis=0)
    p2 = np.max(np.abs(V_r), axis=0)
    eta1 = np.abs(np.asarray(s.initial.beta1))
    eta2 = np.abs(np.asarray(s.initial.beta2))
    world = (
        np.asarray(c.k1) * H_PEAK * b1 + np.abs(dq_r) + np.asarray(c.L1) * eta1
    )  # (n, 3) bound of the bracket of (18)
    planar = float(np.max(np.hypot(world[:, 0], world[:, 1])))
    alpha_max = np.array([planar, planar, float(np.max(world[:, 2]))])
    y1 = b1 + p1 + eta1
    y2 = b2 + alpha_max + eta2

    coeffs = s.nominal_model.coefficients()
    if coeffs.B_inv is None:  # refused by validation; possible only without the model checks
        raise ConfigError(
            f"model: the input matrix B is singular (det = {coeffs.det:.3e})", "model"
        )
    needed = dV_r - coeffs.drift(V_r)
    tau = needed @ coeffs.B_inv.T  # (n, 3), per wheel
    tau_min, tau_max = tau.min(axis=0), tau.max(axis=0)
    peak_index = np.argmax(np.abs(tau), axis=0)
    tau_time = t[peak_index]

    rates = _closed_loop_rates(s)
    dt_rate = s.sim.dt * max(rates.values())

    warnings: list[str] = []
    bounds_text = f"y1 = {_vec_text(y1)}, y2 = {_vec_text(y2)}"
    span = _rbf_span(c)
    outside = [i for i in range(3) if not (span[0][i] <= -y2[i] and y2[i] <= span[1][i])]
    if outside:
        axes = ", ".join(
            f"{_AXIS_NAMES[i]}: |V| up to {y2[i]:.3g}, span [{span[0][i]:.3g}, {span[1][i]:.3g}]"
            for i in outside
        )
        warnings.append(
            "bound selection: the error bounds imply |q| < y1 = b1 + p1 + eta1 ="
            f" {_vec_text(y1)} and |V| < y2 = b2 + max|alpha| + eta2 = {_vec_text(y2)}"
            f" (p1 = max|q_r| = {_vec_text(p1)}, p2 = max|V_r| = {_vec_text(p2)});"
            f" the velocity may leave the span of the RBF network ({axes}: the centres"
            " widened by controller.rbf_width), where it cannot approximate G(V):"
            " widen controller.rbf_centre_range or controller.rbf_width, or slow the"
            " reference down"
        )
    lo, hi = np.asarray(c.tau_min), np.asarray(c.tau_max)
    over = [w for w in range(3) if tau_max[w] > hi[w] or tau_min[w] < lo[w]]
    if over:
        wheels = ", ".join(
            f"tau_{w + 1} = {tau[peak_index[w], w]:.3g} N m at t = {tau_time[w]:.4g} s"
            f" (limits [{_num(float(lo[w]))}, {_num(float(hi[w]))}])"
            for w in over
        )
        warnings.append(
            "reference torque: following the reference on the nominal model needs"
            f" {wheels}, beyond controller.tau_min/tau_max: the wheels saturate even"
            " without tracking error, so beta1 and beta2 leave zero and the implied"
            f" state bounds grow beyond {bounds_text} (which assume eta = |beta(0)|)"
        )
    for g, gains in ((1, c.k1), (2, c.k2)):
        opening = funnel[f"db{g}"] / funnel[f"b{g}"]  # (n, 3), b'/b
        worst = np.argmax(opening, axis=0)
        fast = [i for i in range(3) if not gains[i] > 2.0 * opening[worst[i], i]]
        if fast:
            axes = ", ".join(
                f"{_AXIS_NAMES[i]}: b{g}'/b{g} = {opening[worst[i], i]:.3g} 1/s at t ="
                f" {t[worst[i]]:.4g} s against k{g}[{i}] = {_num(float(gains[i]))}"
                for i in fast
            )
            warnings.append(
                f"bound rate: controller.b{g}_shape opens faster than the gains can follow"
                f" ({axes}): dV/dt <= -(k{g} - 2 b{g}'/b{g}) V needs k{g} > 2 b{g}'/b{g}"
                f" (docs/funnels.md); slow the shape or raise controller.k{g}"
            )
    if dt_rate > MAX_DT_RATE:
        name = max(rates, key=lambda k: rates[k])
        warnings.append(
            f"controller period: sim.dt = {_num(s.sim.dt)} s against the fastest"
            f" closed-loop rate {rates[name]:.4g} 1/s ({name}) gives dt * rate ="
            f" {dt_rate:.3g} > {MAX_DT_RATE}: the sampled, forward-Euler controller may be"
            f" inaccurate or unstable; use sim.dt <= {MAX_DT_RATE / rates[name]:.3g} s"
        )
    for key, std, bound, bname in (
        ("noise.q_std", s.noise.q_std, b1, "controller.b1"),
        ("noise.V_std", s.noise.V_std, b2, "controller.b2"),
    ):
        loud = [i for i in range(3) if 3.0 * std[i] > NOISE_BOUND_FRACTION * bound[i]]
        if loud:
            axes = ", ".join(
                f"{_AXIS_NAMES[i]}: 3 std = {3.0 * std[i]:.3g} vs {bname}[{i}] ="
                f" {_num(float(bound[i]))}"
                for i in loud
            )
            warnings.append(
                f"measurement noise: {key} = {_vec_text(std)} is large against the bounds"
                f" ({axes}; warning above {NOISE_BOUND_FRACTION:g} of the bound): the measured"
                " errors may cross the barrier, where the controller clips them"
            )

    def vec(a: NDArray[np.float64]) -> Vec3:
        return (float(a[0]), float(a[1]), float(a[2]))

    return Feasibility(
        p1=vec(p1),
        p2=vec(p2),
        eta1=vec(eta1),
        eta2=vec(eta2),
        alpha_max=vec(alpha_max),
        y1=vec(y1),
        y2=vec(y2),
        tau_ref_min=vec(tau_min),
        tau_ref_max=vec(tau_max),
        tau_ref_time=vec(tau_time),
        rates=rates,
        dt_rate=float(dt_rate),
        warnings=tuple(warnings),
    )


def _rbf_span(c: ControllerParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per axis ``(min centre - width, max centre + width)`` of the RBF network."""
    if c.rbf_centres is None:
        lo = np.full(3, c.rbf_centre_range[0])
        hi = np.full(3, c.rbf_centre_range[1])
        if c.rbf_nodes == 1:
            lo = hi = np.full(3, 0.5 * (c.rbf_centre_range[0] + c.rbf_centre_range[1]))
    else:
        centres = np.asarray(c.rbf_centres, dtype=np.float64)
        lo, hi = centres.min(axis=0), centres.max(axis=0)
    return lo - c.rbf_width, hi + c.rbf_width


def _closed_loop_rates(s: Scenario) -> dict[str, float]:
    """Rates (1/s) of the closed loop, linearised at zero error.

    Near zero error h(e, b) ~ e / 2 and lambda ~ e, so per axis the errors
    follow ``e1' = -(k1/2) e1 + e2``, ``e2' = -e1 - (k2/2 + 3/2) e2``; the
    auxiliary system decays at L1, L2; the network adapts at
    ``sqrt(rho N)`` and leaks at ``rho rho_w``; the plant damps at |a1|, |a3|.
    """
    c = s.controller
    loop = 0.0
    for k1, k2 in zip(c.k1, c.k2, strict=True):
        matrix = np.array([[-0.5 * k1, 1.0], [-1.0, -(0.5 * k2 + 1.5)]])
        loop = max(loop, float(np.max(np.abs(np.linalg.eigvals(matrix)))))
    damping = 0.0
    for params in (s.plant, s.nominal_model):
        k = params.coefficients()
        damping = max(damping, abs(k.a1), abs(k.a3))
    return {
        "auxiliary system L1": float(max(c.L1)),
        "auxiliary system L2": float(max(c.L2)),
        "error dynamics k1, k2": loop,
        "RBF adaptation sqrt(rho N)": math.sqrt(c.rho * c.rbf_nodes),
        "RBF leakage rho rho_w": c.rho * c.rho_w,
        "plant damping |a1|, |a3|": damping,
    }
