"""The sampled-data closed loop around any plant stepper, logged in the core's columns.

:func:`closed_loop` runs the package's controller (``omnictrl._core.Controller``)
at the controller period ``dt`` against a plant given as a
:class:`PlantStepper`, holds each torque over its period and fills the same
63 columns as ``omnictrl._core.simulate``, so that the metrics, figures and
report work on the result unchanged. Row ``k`` holds the plant state at
``t_k``, the controller's terms at ``t_k`` and the torque applied over
``[t_k, t_k + dt)``.

:class:`IdealStepper` is the ideal plant (paper eq. 5), stepped by the
native core's RK4, used to check the loop against the native simulator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .. import _native, signals

__all__ = ["IdealStepper", "LoopLog", "PlantStepper", "closed_loop", "columns"]

FloatArray = NDArray[np.float64]


def _block(col: Mapping[str, int], names: Sequence[str]) -> int:
    """The first index of ``names``, which the core's layout keeps adjacent and in order."""
    first = col[names[0]]
    if [col[n] for n in names] != list(range(first, first + len(names))):
        raise RuntimeError(f"the core's columns do not hold {', '.join(names)} side by side")
    return first


def _report_keys(names: Sequence[str]) -> tuple[str, ...]:
    """The report terms of ``Controller.step`` logged from ``e1_x`` to ``tau_3``, in column order.

    Each is three columns, ``key_x, key_y, key_theta`` or ``key_1, key_2,
    key_3`` (``tau_cmd_1`` is the term ``tau_cmd``), as ``omnictrl._core.columns()``
    lays them out.
    """
    span = names[names.index("e1_x") : names.index("tau_3") + 1]
    keys = tuple(dict.fromkeys(name.rsplit("_", 1)[0] for name in span))
    if len(span) != 3 * len(keys):
        raise RuntimeError("the core's report columns are not three per term")
    return keys


def columns() -> list[str]:
    """The trajectory columns of the native core, in order."""
    from .._native import core

    _core = core()

    names: list[str] = list(_core.columns())
    return names


class PlantStepper(Protocol):
    """What :func:`closed_loop` needs from a plant."""

    def state(self) -> tuple[Sequence[float], Sequence[float]]:
        """``(q, V)`` now: pose (world) and body-frame velocity."""
        ...

    def advance(self, t: float, dt: float, tau: Sequence[float]) -> None:
        """Advance from ``t`` to ``t + dt`` with ``tau`` held (applying the disturbance)."""
        ...


class IdealStepper:
    """The ideal plant ``q' = S V``, ``V' = A1 V + F(V) + B tau + d``, stepped by the core.

    Each controller period is ``substeps`` RK4 steps of the native core's
    plant (``omnictrl._core.plant_step``) with the torque held and the
    scenario's disturbance at the stage times, as ``omnictrl.simulate``
    steps it.

    Parameters
    ----------
    config : Mapping
        Resolved scenario configuration (its ``plant``, ``disturbance``,
        ``initial`` and ``sim`` sections).
    substeps : int, optional
        RK4 steps per controller period (default the scenario's).

    Raises
    ------
    ImportError
        If the native core is not built.
    """

    def __init__(self, config: Mapping[str, Any], *, substeps: int | None = None) -> None:
        core = _native.core()
        self._step = core.plant_step
        self._error = _native.core_error_type(core)
        self.plant = dict(config["plant"])
        dist = config.get("disturbance")
        self.disturbance = {"disturbance": dist} if dist else None  # None: d = 0
        self.substeps = int(substeps if substeps is not None else config["sim"].get("substeps", 1))
        self.q = np.asarray(config["initial"]["q"], dtype=np.float64).copy()
        self.v = np.asarray(config["initial"]["V"], dtype=np.float64).copy()

    def state(self) -> tuple[list[float], list[float]]:
        """``(q, V)`` now: pose (m, m, rad) and body velocity (m/s, m/s, rad/s)."""
        return self.q.tolist(), self.v.tolist()

    def advance(self, t: float, dt: float, tau: Sequence[float]) -> None:
        """RK4 over ``[t, t + dt]`` (s) with ``tau`` (N m) held and ``d`` at the stage times.

        Raises
        ------
        ConfigError
            If the core refuses the plant, the disturbance or the step.
        """
        try:
            self.q, self.v = self._step(
                self.plant,
                self.q,
                self.v,
                list(tau),
                dt / self.substeps,
                n=self.substeps,
                t=t,
                disturbance=self.disturbance,
            )
        except self._error as exc:
            raise _native.convert_error(exc) from None


class LoopLog:
    """The outcome of :func:`closed_loop`.

    Attributes
    ----------
    data : ndarray, shape (n_rows, 63)
        The trajectory in the core's columns.
    columns : list of str
        Column names.
    first_violation_t, first_invalid_t : float
        Time of the first row outside the constraint set / with a non-finite
        measurement, NaN if none.
    """

    def __init__(
        self,
        data: FloatArray,
        columns: list[str],
        first_violation_t: float,
        first_invalid_t: float,
    ) -> None:
        self.data = data
        self.columns = columns
        self.first_violation_t = first_violation_t
        self.first_invalid_t = first_invalid_t


def closed_loop(
    config: Mapping[str, Any],
    plant: PlantStepper,
    *,
    on_row: Callable[[int, float], None] | None = None,
) -> LoopLog:
    """Run the controller against ``plant`` for the scenario's duration.

    Parameters
    ----------
    config : Mapping
        Resolved scenario configuration (``Scenario.to_config()``).
    plant : PlantStepper
        The plant, already at the initial state.
    on_row : callable, optional
        Called as ``on_row(k, t_k)`` after row ``k`` is logged and before
        the plant advances (e.g. to record frames).

    Returns
    -------
    LoopLog

    Raises
    ------
    ValueError
        If the configuration sets initial RBF weights (``initial.W``), which
        the step-by-step controller cannot take.
    """
    from .._native import core

    _core = core()

    init = config["initial"]
    if init.get("W") is not None:
        raise ValueError("initial.W: initial RBF weights are not supported in a stepped loop")
    sim = config["sim"]
    dt = float(sim["dt"])
    n_steps = round(float(sim["duration"]) / dt)
    n_rows = n_steps + 1
    names = columns()
    col = {name: i for i, name in enumerate(names)}
    t_grid = np.arange(n_rows, dtype=np.float64) * dt
    q_ref, dq_ref, ddq_ref = signals.reference_with_acceleration(config, t_grid)
    d_grid = signals.disturbance(config, t_grid)
    noise = config.get("measurement_noise") or {}
    noise_q = np.zeros((n_rows, 3))
    noise_v = np.zeros((n_rows, 3))
    if noise:
        for key, target in (("q", noise_q), ("V", noise_v)):
            if noise.get(key) is not None:
                table = np.asarray(noise[key], dtype=np.float64).reshape(-1, 3)
                rows = min(n_rows, table.shape[0])
                target[:rows] = table[:rows]
    has_noise = bool(np.any(noise_q) or np.any(noise_v))

    controller = _core.Controller(dict(config))
    q, v = plant.state()
    # like the native simulator: the initial state from the true q(0), V(0)
    state = controller.init_state(
        list(q),
        list(v),
        q_ref[0].tolist(),
        dq_ref[0].tolist(),
        list(init.get("beta1", (0.0, 0.0, 0.0))),
        list(init.get("beta2", (0.0, 0.0, 0.0))),
    )
    data = np.zeros((n_rows, len(names)), dtype=np.float64)
    data[:, col["t"]] = t_grid
    for block, values in (
        (("x_ref", "y_ref", "theta_ref"), q_ref),
        (("dx_ref", "dy_ref", "dtheta_ref"), dq_ref),
        (("d_x", "d_y", "d_theta"), d_grid),
    ):
        first = _block(col, block)
        data[:, first : first + 3] = values
    i_q = _block(col, ("x", "y", "theta", "vx", "vy", "omega"))
    keys = _report_keys(names)
    i_report = col["e1_x"]
    i_report_end = col["tau_3"] + 1
    i_sat = _block(col, ("sat_1", "sat_2", "sat_3"))
    i_ok = col["constraint_ok"]
    i_in = col["input_ok"]
    i_vr = _block(col, ("vr_x", "vr_y", "vr_theta"))
    i_unmet = _block(col, ("unmet_x", "unmet_y", "unmet_theta"))
    qr_list = q_ref.tolist()
    dqr_list = dq_ref.tolist()
    ddqr_list = ddq_ref.tolist()
    step = controller.step
    concat = np.concatenate
    first_violation = math.nan
    first_invalid = math.nan
    for k in range(n_rows):
        t = k * dt
        q, v = plant.state()
        if has_noise:
            qm = [q[i] + noise_q[k, i] for i in range(3)]
            vm = [v[i] + noise_v[k, i] for i in range(3)]
        else:
            qm, vm = q, v
        out = step(state, t, qm, vm, qr_list[k], dqr_list[k], dt, ddqr_list[k])
        row = data[k]
        row[i_q : i_q + 3] = q
        row[i_q + 3 : i_q + 6] = v
        c, s = math.cos(q[2]), math.sin(q[2])
        dqr = dqr_list[k]
        row[i_vr] = c * dqr[0] + s * dqr[1]
        row[i_vr + 1] = -s * dqr[0] + c * dqr[1]
        row[i_vr + 2] = dqr[2]
        row[i_report:i_report_end] = concat([out[key] for key in keys])
        row[i_sat : i_sat + 3] = out["saturated"]
        row[i_unmet : i_unmet + 3] = out["unmet"]
        ok = bool(out["constraint_ok"])
        row[i_ok] = 1.0 if ok else 0.0
        finite = bool(out["input_ok"])
        row[i_in] = 1.0 if finite else 0.0
        if not ok and math.isnan(first_violation):
            first_violation = t
        if not finite and math.isnan(first_invalid):
            first_invalid = t
        if on_row is not None:
            on_row(k, t)
        if k == n_steps:
            break
        plant.advance(t, dt, out["tau"])
    return LoopLog(data, names, first_violation, first_invalid)
