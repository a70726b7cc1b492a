"""The checks that need more than the schema: between sections, on the model, in the core.

* :func:`cross_section_errors`: rules between sections (the shape of the
  initial RBF weights against ``controller.rbf_nodes``, the noise bandwidth
  against the sampling rate); run by pydantic whenever a scenario is built.
* :func:`model_errors`: an invertible input matrix B, of ``[plant]`` and of
  ``[model]``, and an initial state inside the barrier bounds.
* :func:`core_validate`: the native core's own check of the complete
  configuration (``omnictrl._core.validate``), when the core is built.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .. import references as _references
from ..errors import ConfigError
from .fields import num

if TYPE_CHECKING:
    from .model import Scenario
    from .sections import ControllerParams, Disturbance, InitialState, SimSettings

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
    return out


def _barrier_h(e: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``h(e, b) = b^2 sin(pi e^2 / b^2) / (2 pi e)``, regular at e = 0, of (18) and (25)."""
    u = np.pi * e**2 / b**2
    tiny = np.abs(u) < 1e-8
    sinc = np.where(tiny, 1.0, np.sin(np.where(tiny, 1.0, u)) / np.where(tiny, 1.0, u))
    return np.asarray(0.5 * e * sinc, dtype=np.float64)


def initial_errors(s: Scenario) -> tuple[NDArray[np.float64], ...]:
    """The initial errors of (11), (12) and (18).

    Parameters
    ----------
    s : Scenario

    Returns
    -------
    e1, e2, alpha, q_r0 : ndarray, shape (3,)
        ``e1(0)`` (m, m, rad), ``e2(0)`` (m/s, m/s, rad/s), ``alpha(0)``
        (m/s, m/s, rad/s) and ``q_r(0)`` (m, m, rad).
    """
    c, i = s.controller, s.initial
    q_r, q_r_dot = _references.evaluate(s.reference.to_core(), 0.0)
    q = np.asarray(i.q, dtype=np.float64)
    b1 = np.asarray(c.b1, dtype=np.float64)
    beta1 = np.asarray(i.beta1, dtype=np.float64)
    e1 = q - q_r[0] - beta1
    inside = np.abs(e1) < b1
    world = (
        -np.asarray(c.k1) * _barrier_h(np.where(inside, e1, 0.0), b1)
        + q_r_dot[0]
        - np.asarray(c.L1) * beta1
    )
    cos, sin = math.cos(q[2]), math.sin(q[2])
    alpha = np.array([cos * world[0] + sin * world[1], -sin * world[0] + cos * world[1], world[2]])
    e2 = np.asarray(i.V) - alpha - np.asarray(i.beta2)
    return e1, e2, alpha, q_r[0]


def model_errors(s: Scenario) -> list[ConfigError]:
    """The checks that need the model: an invertible B, an initial state inside the bounds.

    Parameters
    ----------
    s : Scenario
        A scenario valid for its schema.

    Returns
    -------
    list of ConfigError
        Empty when the checks pass.
    """
    out: list[ConfigError] = []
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
    e1, e2, alpha, q_r0 = initial_errors(s)
    for k in range(3):
        b = s.controller.b1[k]
        if not abs(e1[k]) < b:
            out.append(
                ConfigError(
                    f"initial.q[{k}]: initial e1[{k}] = {num(float(e1[k]))} lies outside the"
                    f" barrier bound (allowed range: |e1| < {num(b)}); the barrier function is"
                    f" undefined there (e1 = q - q_r(0) - beta1, q_r(0) = {vec_text(q_r0)})",
                    "initial.q",
                    location=f"initial.q[{k}]",
                )
            )
            return out  # e2(0) depends on alpha(0), defined with e1(0) inside the bound
    for k in range(3):
        b = s.controller.b2[k]
        if not abs(e2[k]) < b:
            out.append(
                ConfigError(
                    f"initial.V[{k}]: initial e2[{k}] = {num(float(e2[k]))} lies outside the"
                    f" barrier bound (allowed range: |e2| < {num(b)}); the barrier function is"
                    f" undefined there (e2 = V - alpha(0) - beta2, alpha(0) = {vec_text(alpha)})",
                    "initial.V",
                    location=f"initial.V[{k}]",
                )
            )
            break
    return out


# --------------------------------------------------------------------------
# The native core
# --------------------------------------------------------------------------


def load_core() -> ModuleType | None:
    """The native core module, or ``None`` if it is not built."""
    try:
        return importlib.import_module("omnictrl._core")
    except ImportError:
        return None


def convert_core_error(exc: BaseException) -> ConfigError:
    """Turn the core's ``ConfigError`` (args ``(message, field)``) into ours.

    Parameters
    ----------
    exc : BaseException
        An ``omnictrl._core.ConfigError``.

    Returns
    -------
    ConfigError
        With the same message and field.
    """
    args = exc.args
    message = str(args[0]) if args else str(exc)
    field_name = str(args[1]) if len(args) > 1 else ""
    return ConfigError(message, field_name)


def core_error_type(core: ModuleType) -> type[BaseException]:
    """The core's ``ConfigError`` class (``ValueError`` if it has none)."""
    error_type = getattr(core, "ConfigError", ValueError)
    return error_type if isinstance(error_type, type) else ValueError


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
