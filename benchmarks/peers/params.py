"""Flat numeric parameters of the paper's closed loop, from a core config dict.

The peers take the loop's parameters as plain arrays (what a jitted function
can take), built here from the config dict the native core takes
(``omnictrl.load_scenario("paper").to_config()``). Only the features the
``paper`` scenario uses are supported: the sinusoidal reference and
disturbance, the paper's controller with the non-singular cross term, the
eq. (7) compensation and the Levant differentiator; anything else raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

SQRT3 = math.sqrt(3.0)


def plant_terms(params: dict[str, Any]) -> tuple[float, float, float, Array]:
    """``a1, a2, a3`` and the (corrected) input matrix ``B`` of eq. (5).

    Parameters
    ----------
    params : dict
        Keys ``m, L, r, Iv, Iw, c, n``.

    Returns
    -------
    a1, a2, a3 : float
        Drift coefficients (``a1, a3 < 0``).
    B : ndarray, shape (3, 3)
        Input matrix, second row ``(sqrt3 b1, -sqrt3 b1, 0)``.
    """
    m, L, r = float(params["m"]), float(params["L"]), float(params["r"])
    Iv, Iw, c, n = float(params["Iv"]), float(params["Iw"]), float(params["c"]), float(params["n"])
    D1 = 3.0 * Iw + 2.0 * m * r**2
    D2 = 3.0 * Iw * L**2 + Iv * r**2
    a1, a2, a3 = -3.0 * c / D1, 2.0 * m * r**2 / D1, -3.0 * c * L**2 / D2
    b1, b2 = n * r / D1, n * r * L / D2
    B = np.array([[-b1, -b1, 2.0 * b1], [SQRT3 * b1, -SQRT3 * b1, 0.0], [b2, b2, b2]])
    return a1, a2, a3, B


def _vec(section: dict[str, Any], key: str) -> Array:
    return np.asarray(section[key], dtype=np.float64).reshape(3)


def _require(value: Any, expected: Any, name: str) -> None:
    if value is not None and value != expected:
        msg = f"the peers implement {name} = {expected!r} only, got {value!r}"
        raise ValueError(msg)


@dataclass(frozen=True)
class LoopParams:
    """Every number of the closed loop, as float64 arrays and scalars.

    Attributes mirror the config dict: the true plant (``a1 a2 a3 B``), the
    controller's model (``B_inv``: the inverse of the model's input matrix,
    ``B_model``), the gains and bounds, the RBF network, the reference and
    disturbance sinusoids, the initial state and the time step.
    """

    a1: float
    a2: float
    a3: float
    B: Array
    B_model: Array
    B_inv: Array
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
    clip: float
    ref_amp: Array
    ref_omega: Array
    ref_phase: Array
    ref_offset: Array
    dist_amp: Array
    dist_omega: Array
    dist_phase: Array
    dist_bias: Array
    q0: Array
    V0: Array
    beta10: Array
    beta20: Array
    dt: float
    substeps: int
    n_steps: int

    def as_tuple(self) -> tuple[Any, ...]:
        """The fields in declaration order (the positional arguments of the peers)."""
        return tuple(getattr(self, f.name) for f in fields(self))


def rbf_centres(ctrl: dict[str, Any]) -> Array:
    """Centres of the RBF network, shape ``(N, 3)`` (explicit or on a line)."""
    n_nodes = int(ctrl["rbf_nodes"])
    explicit = ctrl.get("rbf_centres")
    if explicit is not None:
        return np.asarray(explicit, dtype=np.float64).reshape(n_nodes, 3)
    lo, hi = ctrl.get("rbf_centre_range", [-1.0, 1.0])
    if n_nodes == 1:
        return np.full((1, 3), (lo + hi) / 2.0)
    return np.repeat(np.linspace(lo, hi, n_nodes)[:, None], 3, axis=1)


def loop_params(config: dict[str, Any], *, duration: float | None = None) -> LoopParams:
    """Flatten a core config dict into :class:`LoopParams`.

    Parameters
    ----------
    config : dict
        The config dict of the native core (``Scenario.to_config()``).
    duration : float, optional
        Overrides ``config["sim"]["duration"]`` (s).

    Returns
    -------
    LoopParams

    Raises
    ------
    ValueError
        If the config uses a feature the peers do not implement.
    """
    ctrl, sim = config["controller"], config["sim"]
    ref, dist, init = config["reference"], config["disturbance"], config["initial"]
    _require(ctrl.get("law"), "blf-dsc", "controller.law")
    _require(ctrl.get("cross_term"), "nonsingular", "controller.cross_term")
    _require(ctrl.get("compensation"), "eq7", "controller.compensation")
    _require(ctrl.get("surface"), "levant", "controller.surface")
    _require(ctrl.get("lyapunov"), "barrier", "controller.lyapunov")
    _require(ctrl.get("rbf"), True, "controller.rbf")
    _require(ctrl.get("precision"), "f64", "controller.precision")
    _require(ref.get("type"), "sinusoid", "reference.type")
    if any(float(v) != 0.0 for v in ref.get("rate", [0.0, 0.0, 0.0])):
        raise ValueError("the peers implement reference.rate = 0 only")
    a1, a2, a3, B = plant_terms(config["plant"])
    B_model = plant_terms(config.get("model") or config["plant"])[3]
    dt = float(sim["dt"])
    T = float(sim["duration"] if duration is None else duration)
    return LoopParams(
        a1=a1,
        a2=a2,
        a3=a3,
        B=B,
        B_model=B_model,
        B_inv=np.linalg.inv(B_model),
        k1=_vec(ctrl, "k1"),
        k2=_vec(ctrl, "k2"),
        b1=_vec(ctrl, "b1"),
        b2=_vec(ctrl, "b2"),
        L1=_vec(ctrl, "L1"),
        L2=_vec(ctrl, "L2"),
        r1=float(ctrl["r1"]),
        r2=float(ctrl["r2"]),
        rho=float(ctrl["rho"]),
        rho_w=float(ctrl["rho_w"]),
        centres=rbf_centres(ctrl),
        width=float(ctrl["rbf_width"]),
        tau_min=_vec(ctrl, "tau_min"),
        tau_max=_vec(ctrl, "tau_max"),
        clip=float(ctrl.get("barrier_clip", 1e-3)),
        ref_amp=_vec(ref, "amplitude"),
        ref_omega=_vec(ref, "omega"),
        ref_phase=_vec(ref, "phase"),
        ref_offset=_vec(ref, "offset"),
        dist_amp=_vec(dist, "amplitude"),
        dist_omega=_vec(dist, "omega"),
        dist_phase=_vec(dist, "phase"),
        dist_bias=_vec(dist, "bias"),
        q0=_vec(init, "q"),
        V0=_vec(init, "V"),
        beta10=_vec(init, "beta1"),
        beta20=_vec(init, "beta2"),
        dt=dt,
        substeps=int(sim.get("substeps", 1)),
        n_steps=round(T / dt),
    )
