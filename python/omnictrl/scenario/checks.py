"""The checks that need more than the schema: between sections, on the model, in the core.

* :func:`cross_section_errors`: rules between sections (the shape of the
  initial RBF weights against ``controller.rbf_nodes``, the noise bandwidth
  against the sampling rate); run by pydantic whenever a scenario is built.
* :func:`model_errors`: an invertible input matrix B, of ``[plant]`` and of
  ``[model]``, and an initial state inside the barrier bounds, evaluated by
  the native core (its input matrix, reference, virtual control (18) and
  barrier terms), when the core is built.
* :func:`core_validate`: the native core's own check of the complete
  configuration (``omnictrl._core.validate``), when the core is built.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .. import _native
from ..errors import ConfigError
from .fields import num

if TYPE_CHECKING:
    from .sections import ControllerParams, Disturbance, InitialState, PlantParams, SimSettings


class ScenarioLike(Protocol):
    """What the model checks read of a scenario (the checks sit below the Scenario class)."""

    @property
    def plant(self) -> PlantParams: ...
    @property
    def model(self) -> PlantParams | None: ...
    @property
    def controller(self) -> ControllerParams: ...
    @property
    def initial(self) -> InitialState: ...
    def base_config(self) -> dict[str, Any]: ...


__all__ = [
    "convert_core_error",
    "core_error_type",
    "core_validate",
    "cross_section_errors",
    "initial_errors",
    "load_core",
    "model_errors",
    "vec_text",
]


def vec_text(v: Sequence[float] | NDArray[np.float64]) -> str:
    """``[a, b, c]`` with 6 significant digits; rounding noise below 1e-12 shows as 0."""
    return "[" + ", ".join(f"{(float(x) if abs(x) > 1e-12 else 0.0):.6g}" for x in v) + "]"


def cross_section_errors(
    *,
    controller: ControllerParams,
    disturbance: Disturbance,
    initial: InitialState,
    sim: SimSettings,
) -> list[ConfigError]:
    """The rules between sections, broken.

    Returns
    -------
    list of ConfigError
        Empty when they all hold.
    """
    out: list[ConfigError] = []
    W = initial.W
    if W is not None and len(W[0]) != controller.rbf_nodes:
        out.append(
            ConfigError(
                f"initial.W: shape (3, {len(W[0])}): allowed: shape (3, controller.rbf_nodes)"
                f" = (3, {controller.rbf_nodes})",
                "initial.W",
            )
        )
    nyquist = 0.5 / sim.dt
    if not disturbance.noise_bandwidth < nyquist:
        out.append(
            ConfigError(
                f"disturbance.noise_bandwidth = {num(disturbance.noise_bandwidth)}: allowed"
                f" range: > 0 and < 1 / (2 sim.dt) = {num(nyquist)} Hz (the Nyquist frequency"
                f" of sim.dt = {num(sim.dt)})",
                "disturbance.noise_bandwidth",
            )
        )
    elif any(x > 0.0 for x in disturbance.noise_std):
        refused = _filter_refusal(disturbance.noise_bandwidth, sim.dt)
        if refused is not None:
            out.append(refused)
    return out


def _filter_refusal(bandwidth: float, dt: float) -> ConfigError | None:
    """The core's refusal of the disturbance noise's filter at ``dt``, if it refuses it."""
    from .. import noise

    try:
        noise.filter_gain(bandwidth, dt)
    except ConfigError as exc:
        return exc
    return None


def initial_errors(s: ScenarioLike) -> tuple[NDArray[np.float64], ...]:
    """The initial errors of (11), (12) and the virtual control (18), from the core.

    Parameters
    ----------
    s : Scenario

    Returns
    -------
    e1, e2, alpha, q_r0 : ndarray, shape (3,)
        ``e1(0)`` (m, m, rad), ``e2(0)`` (m/s, m/s, rad/s), ``alpha(0)``
        (m/s, m/s, rad/s) and ``q_r(0)`` (m, m, rad): ``q_r`` from
        ``omnictrl._core.eval_reference``, ``e1`` and ``alpha`` from
        ``omnictrl._core.virtual_control`` (which takes the barrier term at
        ``e1`` clipped into the bound where it lies outside).

    Raises
    ------
    ConfigError
        If the core refuses the configuration (a singular nominal model, say).
    ImportError
        If the native core is not built.
    """
    config = s.base_config()
    i = s.initial
    ref = _native.call("eval_reference", config, 0.0)
    vc = _native.call(
        "virtual_control", config, list(i.q), ref["q"], ref["dq"], beta1=list(i.beta1)
    )
    e1 = np.asarray(vc["e1"], dtype=np.float64)
    alpha = np.asarray(vc["alpha"], dtype=np.float64)
    e2 = np.asarray(i.V, dtype=np.float64) - alpha - np.asarray(i.beta2, dtype=np.float64)
    return e1, e2, alpha, np.asarray(ref["q"], dtype=np.float64)


def model_errors(s: ScenarioLike) -> list[ConfigError]:
    """The checks that need the model: an invertible B, an initial state inside the bounds.

    Parameters
    ----------
    s : Scenario
        A scenario valid for its schema.

    Returns
    -------
    list of ConfigError
        Empty when the checks pass, and when the native core, which
        computes B, the reference and the virtual control (18), is not built
        (as for :func:`core_validate`).
    """
    out: list[ConfigError] = []
    if load_core() is None:
        return out
    for section, params in (("plant", s.plant), ("model", s.model)):
        if params is None:
            continue
        ok, det = params.coefficients().is_invertible()
        if not ok:
            out.append(
                ConfigError(
                    f"{section}: the input matrix B is singular (det = {det:.3e}); m, Iv, Iw,"
                    " r, L and n must give an invertible B",
                    section,
                )
            )
    try:
        e1, e2, alpha, q_r0 = initial_errors(s)
    except ConfigError:
        if out:  # the controller of a singular nominal model cannot be built
            return out
        raise
    for n, key, e, bound, formula in (
        (1, "q", e1, s.controller.b1, f"q - q_r(0) - beta1, q_r(0) = {vec_text(q_r0)}"),
        (2, "V", e2, s.controller.b2, f"V - alpha(0) - beta2, alpha(0) = {vec_text(alpha)}"),
    ):
        margin = _native.call("barrier_terms", e, list(bound))["margin"]
        k = next((k for k in range(3) if not margin[k] > 0.0), None)
        if k is not None:
            # (e2(0) depends on alpha(0), defined with e1(0) inside the bound: checked after)
            out.append(
                ConfigError(
                    f"initial.{key}[{k}]: initial e{n}[{k}] = {num(float(e[k]))} lies outside the"
                    f" barrier bound (allowed range: |e{n}| < {num(bound[k])}); the barrier"
                    f" function is undefined there (e{n} = {formula})",
                    f"initial.{key}",
                    location=f"initial.{key}[{k}]",
                )
            )
            return out
    return out


# --------------------------------------------------------------------------
# The native core
# --------------------------------------------------------------------------


load_core = _native.load_core
convert_core_error = _native.convert_error
core_error_type = _native.core_error_type


def core_validate(config: dict[str, Any]) -> bool:
    """Check a configuration in the native core.

    Parameters
    ----------
    config : dict
        The core's configuration, without the noise tables (they are
        generated, finite and of the run's length by construction, and
        generating them for a long run would make validation as slow as the
        noise generation itself).

    Returns
    -------
    bool
        ``True`` if the core checked it, ``False`` if the core is not built.

    Raises
    ------
    ConfigError
        If the core refuses the configuration.
    """
    core = load_core()
    if core is None:
        return False
    try:
        core.validate(config)
    except core_error_type(core) as exc:
        raise convert_core_error(exc) from None
    return True
