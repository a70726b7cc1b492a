"""The paper's claims, checked on one run, each with the number it was decided on.

Two kinds of bound claims are checked side by side, because they can
disagree:

* ``e1_bound`` / ``e2_bound``: the barrier's own guarantee on the shifted
  errors ``e1 = q - q_r - beta1`` and ``e2 = V - alpha - beta2``;
* ``q_bound`` / ``v_bound``: the true errors a user cares about,
  ``|q - q_r| < b1`` and ``|V - V_r| < b2``.

Under long saturation the auxiliary state ``beta1`` can grow until the robot
is far from its reference while ``e1`` still sits inside its bound; the true
claims then fail while the shifted ones pass. :func:`outcome` turns the same
facts into the one status word every command uses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..format import format_number, labelled
from .metrics import MetricValue, ResultLike, controller_limits

__all__ = [
    "CLAIM_STATEMENTS",
    "DEFAULT_SETTLE_TOL",
    "STATUSES",
    "STATUS_DOCS",
    "Claim",
    "check_claims",
    "outcome",
]

#: Default settling band: RMS of q_i - q_r,i over the trailing window (m, m, rad).
DEFAULT_SETTLE_TOL = 0.05

_AXIS_LABELS = ("x", "y", "θ")


def _wheel_labels(n: int) -> tuple[str, ...]:
    """``("1", ..., "n")``: the wheels' labels."""
    return tuple(str(w) for w in range(1, n + 1))


#: claim name -> the statement it checks.
CLAIM_STATEMENTS: dict[str, str] = {
    "e1_bound": "|e1_i| < b1_i on every axis for all t (position barrier, e1 = q - q_r - β1).",
    "e2_bound": "|e2_i| < b2_i on every axis for all t (velocity barrier, e2 = V - α - β2).",
    "q_bound": "|q_i - q_r,i| < b1_i on every axis for all t (true position error).",
    "v_bound": "|V_i - V_r,i| < b2_i on every axis for all t (true velocity error).",
    "torque_limits": "tau_min_i ≤ sat(tau_i) ≤ tau_max_i on every wheel for all t.",
    "settling": (
        "The true error q - q_r settles into a small band near zero: its RMS "
        "over the trailing window is below the tolerance on every axis."
    ),
}

#: Outcome of a run, from best to worst, shared by run, compare, Monte Carlo and sweep.
STATUSES: tuple[str, ...] = (
    "held",
    "bounds exceeded",
    "violated",
    "non-finite",
    "invalid",
    "error",
)

#: status -> what it means.
STATUS_DOCS: dict[str, str] = {
    "held": "ran; the true errors and the controller's own errors stayed inside b1, b2",
    "bounds exceeded": (
        "ran; the controller's own constraint flag held but a true error |q - q_r| or "
        "|V - V_r| reached its bound"
    ),
    "violated": "ran; the controller left its own constraint set (constraint_ok dropped)",
    "non-finite": "ran; a logged value became NaN or infinite",
    "invalid": "refused before running: the scenario or its variant is not valid",
    "error": "the run raised an error; there is no trajectory",
}


@dataclass(frozen=True)
class Claim:
    """The outcome of one checked claim.

    Attributes
    ----------
    name : str
        Short identifier (a key of :data:`CLAIM_STATEMENTS`).
    passed : bool
        Whether the claim holds on the run.
    detail : str
        The measured numbers the decision rests on.
    """

    name: str
    passed: bool
    detail: str


def _as_floats(value: MetricValue, *, name: str) -> list[float]:
    """A per-axis metric as a list of floats (``None`` -> NaN)."""
    if not isinstance(value, list):
        msg = f"metric {name!r} must be a list of 3 values, got {value!r}"
        raise TypeError(msg)
    return [math.nan if v is None else float(v) for v in value]


def _bound_claim(
    *,
    name: str,
    peaks: list[float],
    bound: np.ndarray,
    symbol: str,
    bound_symbol: str,
    unit: str,
    first_violation: MetricValue,
) -> Claim:
    """Decide ``max|x_i| < b_i`` on every axis."""
    ok = [math.isfinite(p) and p < b for p, b in zip(peaks, bound, strict=True)]
    ratio = [p / b if b > 0.0 else math.nan for p, b in zip(peaks, bound, strict=True)]
    detail = (
        f"max |{symbol}| = ({labelled(peaks, _AXIS_LABELS)}) {unit} "
        f"vs {bound_symbol} = ({labelled(bound, _AXIS_LABELS)}); "
        f"peak / bound = ({labelled(ratio, _AXIS_LABELS)})"
    )
    if not all(ok):
        axes = ", ".join(lab for lab, good in zip(_AXIS_LABELS, ok, strict=True) if not good)
        detail += f"; bound crossed on {axes}"
        if isinstance(first_violation, float):
            detail += f"; first crossing at t = {first_violation:.4g} s"
    return Claim(name=name, passed=all(ok), detail=detail)


def check_claims(
    result: ResultLike,
    metrics: Mapping[str, MetricValue],
    *,
    settle_tol: float | Sequence[float] = DEFAULT_SETTLE_TOL,
) -> list[Claim]:
    """Check the paper's claims on one run.

    Parameters
    ----------
    result : ResultLike
        The simulation result; supplies the bounds ``b1``, ``b2`` and the
        torque limits of ``params["controller"]``.
    metrics : Mapping
        Its metrics, as returned by :func:`omnictrl.analysis.metrics.compute`.
    settle_tol : float or sequence of 3 floats, optional
        Settling band (m, m, rad): the claim holds when the RMS of
        ``q_i - q_r,i`` over the trailing window (``rms_error_last``) is
        strictly below it on every axis. Default 0.05.

    Returns
    -------
    list of Claim
        ``e1_bound``, ``e2_bound`` (the barrier's shifted errors),
        ``q_bound``, ``v_bound`` (the true errors), ``torque_limits`` and
        ``settling``, in that order.
    """
    lim = controller_limits(result)
    tol = np.broadcast_to(np.asarray(settle_tol, dtype=np.float64), (3,))
    first_own = metrics.get("first_violation_t")
    first_true = metrics.get("first_true_violation_t")
    bounds = (
        ("e1_bound", "e1_max_abs", "e1", "b1", "m, m, rad", first_own),
        ("e2_bound", "e2_max_abs", "e2", "b2", "m/s, m/s, rad/s", first_own),
        ("q_bound", "tracking_error_max_abs", "q - q_r", "b1", "m, m, rad", first_true),
        ("v_bound", "velocity_error_max_abs", "V - V_r", "b2", "m/s, m/s, rad/s", first_true),
    )
    claims = [
        _bound_claim(
            name=name,
            peaks=_as_floats(metrics[key], name=key),
            bound=lim[b],
            symbol=symbol,
            bound_symbol=b,
            unit=unit,
            first_violation=first,
        )
        for name, key, symbol, b, unit, first in bounds
    ]

    lo = _as_floats(metrics["tau_min_observed"], name="tau_min_observed")
    hi = _as_floats(metrics["tau_max_observed"], name="tau_max_observed")
    ok = [
        math.isfinite(a) and math.isfinite(b) and a >= tmin and b <= tmax
        for a, b, tmin, tmax in zip(lo, hi, lim["tau_min"], lim["tau_max"], strict=True)
    ]
    n = format_number
    detail = (
        "sat(tau) range per wheel: "
        + "; ".join(
            f"{w}: [{n(a)}, {n(b)}] {'within' if good else 'OUTSIDE'} [{n(tmin)}, {n(tmax)}]"
            for w, a, b, tmin, tmax, good in zip(
                _wheel_labels(len(lo)), lo, hi, lim["tau_min"], lim["tau_max"], ok, strict=True
            )
        )
        + " N·m"
    )
    sat = metrics.get("sat_fraction")
    if isinstance(sat, float):
        detail += f"; saturated {100.0 * sat:.3g} % of the time"
    claims.append(Claim(name="torque_limits", passed=all(ok), detail=detail))

    rms = _as_floats(metrics["rms_error_last"], name="rms_error_last")
    window = metrics.get("rms_window_s")
    good = [math.isfinite(r) and r < tl for r, tl in zip(rms, tol, strict=True)]
    win = f"last {n(window)} s" if isinstance(window, float) else "trailing window"
    detail = (
        f"RMS of q - q_r over the {win} = ({labelled(rms, _AXIS_LABELS)}) m, m, rad "
        f"vs tolerance ({labelled(tol, _AXIS_LABELS)})"
    )
    claims.append(Claim(name="settling", passed=all(good), detail=detail))
    return claims


def outcome(metrics: Mapping[str, MetricValue]) -> str:
    """The status word of a completed run (see :data:`STATUSES`).

    Parameters
    ----------
    metrics : Mapping
        The run's metrics (:func:`omnictrl.analysis.metrics.compute`).

    Returns
    -------
    str
        ``"non-finite"``, ``"violated"`` (own flag dropped), ``"bounds
        exceeded"`` (a true error reached its bound) or ``"held"``.
    """
    if not metrics["finite"]:
        return "non-finite"
    if not metrics["own_constraint_held"]:
        return "violated"
    if not metrics["true_bounds_held"]:
        return "bounds exceeded"
    return "held"
