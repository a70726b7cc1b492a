"""The controller for a loop of your own: a robot, another simulator, a test bench.

:class:`Controller` is built from a scenario (its ``[controller]`` section,
whose ``law`` selects the paper's controller or a baseline, and its nominal
model, ``[model]`` or ``[plant]``) and wraps the native core's step, which
never allocates, never raises on bad measurements and never returns a
non-finite torque. The reference comes from the scenario's
``[reference]`` unless a step is given one.

Example
-------
>>> import omnictrl
>>> ctrl = omnictrl.Controller("paper")
>>> q, v = [0.4, -0.4, 0.3], [0.1, 0.1, 0.1]
>>> state = ctrl.init_state(q, v)
>>> out = ctrl.step(state, 0.0, q, v)
>>> out["constraint_ok"], len(out["tau"])
(True, 3)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..scenario import Scenario, load_scenario
from ..signals import reference_with_acceleration

__all__ = ["Controller"]

FloatArray = NDArray[np.float64]


class Controller:
    """The controller a scenario selects (``controller.law``), f64, native.

    The paper's barrier-Lyapunov dynamic-surface law by default; a baseline
    (computed torque, sliding mode, cascade PI) when the scenario sets one.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A loaded scenario, a built-in name or a TOML file. Its ``[controller]``
        and nominal model define the controller; its ``[reference]`` is the
        default reference, and ``sim.dt`` the default period.
    overrides : sequence of str, optional
        ``section.key=value`` overrides, e.g. ``["controller.k1=[1,1,1]"]``.

    Raises
    ------
    ConfigError
        If the scenario is invalid.
    ImportError
        If the native core is not built.

    Notes
    -----
    The controller itself never changes; everything that evolves (auxiliary
    states, differentiator, network weights) is in the state object that
    :meth:`init_state` returns and :meth:`step` advances. Several states can
    be driven by one controller.
    """

    def __init__(
        self, scenario: Scenario | str | Path = "paper", *, overrides: Sequence[str] = ()
    ) -> None:
        from .._native import core

        _core = core()

        if isinstance(scenario, Scenario):
            resolved = (
                scenario.with_overrides(list(overrides)) if overrides else scenario.validate()
            )
        else:
            resolved = load_scenario(scenario, overrides=list(overrides))
        self._scenario = resolved
        self._config = resolved.to_config()
        try:
            self._core = _core.Controller(self._config)
        except _core.ConfigError as exc:
            from ..scenario import convert_core_error

            raise convert_core_error(exc) from None

    @property
    def scenario(self) -> Scenario:
        """The scenario the controller was built from."""
        return self._scenario

    @property
    def law(self) -> str:
        """The control law: ``"blf-dsc"`` or a baseline's name."""
        law: str = self._core.law
        return law

    @property
    def dt(self) -> float:
        """The scenario's controller period ``sim.dt``, s."""
        return self._scenario.sim.dt

    def reference(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The scenario's reference at ``t``.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        q_r, q_r_dot, q_r_ddot : ndarray, shape (3,)
            Pose (m, m, rad), its rate (m/s, m/s, rad/s) and acceleration
            (m/s², m/s², rad/s²), as the core's simulator evaluates them.
        """
        q, dq, ddq = reference_with_acceleration(self._config, np.array([float(t)]))
        return q[0], dq[0], ddq[0]

    def init_state(
        self,
        q: Sequence[float],
        v: Sequence[float],
        *,
        t: float = 0.0,
        beta1: Sequence[float] | None = None,
        beta2: Sequence[float] | None = None,
    ) -> Any:
        """The controller's state at the start of a run.

        Parameters
        ----------
        q : sequence of 3 float
            Pose (x, y, theta), m, m, rad.
        v : sequence of 3 float
            Body-frame velocity (vx, vy, omega), m/s, m/s, rad/s.
        t : float
            Start time, s (where the reference is read).
        beta1, beta2 : sequence of 3 float, optional
            Initial auxiliary states; default: the scenario's ``[initial]``.

        Returns
        -------
        omnictrl._core.ControllerState
            Opaque; pass it to :meth:`step`. ``xi1(0) = alpha(0)``,
            ``xi2(0) = 0``, ``W(0) = 0``.
        """
        qr, qr_dot, _ = self.reference(t)
        init = self._scenario.initial
        return self._core.init_state(
            list(q),
            list(v),
            qr.tolist(),
            qr_dot.tolist(),
            list(init.beta1 if beta1 is None else beta1),
            list(init.beta2 if beta2 is None else beta2),
        )

    def step(
        self,
        state: Any,
        t: float,
        q: Sequence[float],
        v: Sequence[float],
        *,
        dt: float | None = None,
        reference: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None,
    ) -> dict[str, Any]:
        """One control period: the torque to hold over ``[t, t + dt)``.

        Parameters
        ----------
        state : omnictrl._core.ControllerState
            From :meth:`init_state`; advanced in place.
        t : float
            Time of the measurement, s.
        q : sequence of 3 float
            Measured pose, m, m, rad.
        v : sequence of 3 float
            Measured body-frame velocity, m/s, m/s, rad/s.
        dt : float, optional
            Period, s; default :attr:`dt`.
        reference : (q_r, q_r_dot, q_r_ddot), optional
            The reference at ``t``; default: the scenario's (:meth:`reference`).

        Returns
        -------
        dict
            ``tau`` (saturated wheel torques, N m, what to apply), ``tau_cmd``
            (before saturation) and the report: ``e1``, ``e2``, ``alpha``,
            ``alpha_dot``, ``lambda1``, ``lambda2``, ``nn``, ``beta1``,
            ``beta2``, ``margin1``, ``margin2``, ``constraint_ok``,
            ``input_ok``, ``finite_ok``, ``saturated``. A NaN measurement or
            ``dt <= 0`` gives zero torque with ``input_ok = False``; a state
            outside the constraint set a bounded torque with
            ``constraint_ok = False``.
        """
        if reference is None:
            qr, qr_dot, qr_ddot = self.reference(t)
        else:
            qr, qr_dot, qr_ddot = (np.asarray(x, dtype=np.float64) for x in reference)
        out: dict[str, Any] = self._core.step(
            state,
            float(t),
            list(q),
            list(v),
            list(qr),
            list(qr_dot),
            self.dt if dt is None else float(dt),
            list(qr_ddot),
        )
        return out
