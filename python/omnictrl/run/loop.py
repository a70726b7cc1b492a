"""The sampled-data closed loop around any plant stepper, logged in the core's columns.

:func:`closed_loop` runs the package's controller (``omnictrl._core.Controller``)
at the controller period ``dt`` against a plant given as a
:class:`PlantStepper`, holds each torque over its period and fills the same
columns as ``omnictrl._core.simulate`` (``omnictrl._core.columns(N)`` for
the N wheels of the config's robot: 66 for the kiwi, 3 more per further
wheel), by name, so that the metrics, figures and report work on the
result unchanged. Row ``k`` holds the plant state at
``t_k``, the controller's terms at ``t_k`` and the torque applied over
``[t_k, t_k + dt)``. The measurement noise added to what the controller
sees comes from :func:`measurement_noise`.

:class:`IdealStepper` is the ideal plant (paper eq. 5), stepped by the
native core's RK4, used to check the loop against the native simulator;
the MuJoCo robot (:mod:`omnictrl.mujoco`) is another stepper of the same
loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .. import _native, noise, signals

__all__ = [
    "IdealStepper",
    "LoopLog",
    "PlantStepper",
    "closed_loop",
    "columns",
    "measurement_noise",
]

FloatArray = NDArray[np.float64]


def _block(col: Mapping[str, int], names: Sequence[str]) -> int:
    """The first index of ``names``, which the core's layout keeps adjacent and in order."""
    first = col[names[0]]
    if [col[n] for n in names] != list(range(first, first + len(names))):
        raise RuntimeError(f"the core's columns do not hold {', '.join(names)} side by side")
    return first


#: Columns :func:`closed_loop` fills from the plant, the reference and the disturbance.
_STATE_COLUMNS: frozenset[str] = frozenset(
    {"t", "x", "y", "theta", "vx", "vy", "omega", "constraint_ok", "input_ok"}
    | {f"{a}_ref" for a in ("x", "y", "theta")}
    | {f"d{a}_ref" for a in ("x", "y", "theta")}
    | {f"{p}_{a}" for p in ("vr", "d") for a in ("x", "y", "theta")}
)

#: Flags of ``Controller.step`` logged as one column each, under their own name.
_FLAG_COLUMNS: tuple[str, ...] = ("bounds_nominal",)

#: Terms of ``Controller.step`` logged under another column prefix.
_TERM_PREFIX: dict[str, str] = {"saturated": "sat"}

_AXES: tuple[str, ...] = ("x", "y", "theta")


def _report_layout(names: Sequence[str], n_wheels: int) -> tuple[tuple[str, ...], NDArray[np.intp]]:
    """The terms of ``Controller.step`` behind the report columns, and where they go.

    Every column that is not the plant's state, the reference or the
    disturbance is the entry of a term of the step's output: ``key_x,
    key_y, key_theta`` for a term per axis (``e1``, ..., ``unmet``) or
    ``key_1 .. key_N`` for a term per wheel (``tau_cmd``, ``tau``; ``sat_i``
    is the term ``saturated``), wherever the core's layout
    (``omnictrl._core.columns(n_wheels)``) puts them.

    Parameters
    ----------
    names : sequence of str
        The core's column names.
    n_wheels : int
        Number of wheels N.

    Returns
    -------
    keys : tuple of str
        The step's terms, in the order their values are concatenated.
    index : ndarray of intp, shape (n_values,)
        Column of each concatenated value: 3 per axis term, N per wheel term.

    Raises
    ------
    RuntimeError
        If a report column is neither an axis nor a wheel entry of a term.
    """
    col = {name: i for i, name in enumerate(names)}
    prefixes: dict[str, None] = {}
    for name in names:
        if name not in _STATE_COLUMNS and name not in _FLAG_COLUMNS:
            prefixes.setdefault(name.rsplit("_", 1)[0], None)
    wheel_suffixes = tuple(str(i + 1) for i in range(n_wheels))
    keys: list[str] = []
    index: list[int] = []
    covered: set[str] = set()
    term_of = {prefix: key for key, prefix in _TERM_PREFIX.items()}
    for prefix in prefixes:
        for suffixes in (_AXES, wheel_suffixes):
            cells = [f"{prefix}_{s}" for s in suffixes]
            if all(c in col for c in cells):
                keys.append(term_of.get(prefix, prefix))
                index.extend(col[c] for c in cells)
                covered.update(cells)
                break
    stray = [
        n for n in names if n not in _STATE_COLUMNS and n not in _FLAG_COLUMNS and n not in covered
    ]
    if stray:
        raise RuntimeError(f"the core's columns {', '.join(stray)} belong to no term of the step")
    return tuple(keys), np.asarray(index, dtype=np.intp)


def columns(n_wheels: int = 3) -> list[str]:
    """The trajectory columns of the native core for a robot of ``n_wheels`` wheels, in order."""
    from .._native import core

    _core = core()

    names: list[str] = list(_core.columns(int(n_wheels)))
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
        # the robot's wheels and a failing wheel, as the core's simulator has them
        keys = ("robot", "faults")
        self.robot = {k: config[k] for k in keys if config.get(k)} or None
        self.plant = dict(config["plant"])
        dist = config.get("disturbance")
        self.disturbance = {"disturbance": dist} if dist else None  # None: d = 0
        # the core's disturbance noise, sample k at t_k = k dt (None without any)
        has_noise = bool(dist and dist.get("noise"))
        self.noise = noise.signals(config)["disturbance_noise"] if has_noise else None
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
        segment = None
        if self.noise is not None:  # its samples at t and t + dt, which the core interpolates
            last = self.noise.shape[0] - 1
            k = min(round(t / dt), last)
            segment = (self.noise[k].tolist(), self.noise[min(k + 1, last)].tolist())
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
                robot=self.robot,
                noise=segment,
            )
        except self._error as exc:
            raise _native.convert_error(exc) from None


class LoopLog:
    """The outcome of :func:`closed_loop`.

    Attributes
    ----------
    data : ndarray, shape (n_rows, n_columns)
        The trajectory in the core's columns (``omnictrl._core.columns(N)``).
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


def measurement_noise(config: Mapping[str, Any], n_rows: int) -> tuple[FloatArray, FloatArray]:
    """The noise added to the measured pose and velocity at each row of the loop.

    The one place :func:`closed_loop` reads measurement noise from: the
    core's, generated from the config's ``measurement_noise`` parameters
    (the same samples the core's own loop adds), zero without any.

    Parameters
    ----------
    config : Mapping
        Resolved scenario configuration (``Scenario.to_config()``).
    n_rows : int
        Rows of the loop, ``n_steps + 1``.

    Returns
    -------
    noise_q : ndarray, shape (n_rows, 3)
        Added to the measured pose, m, m, rad.
    noise_v : ndarray, shape (n_rows, 3)
        Added to the measured body velocity, m/s, m/s, rad/s.
    """
    if not config.get("measurement_noise"):
        return np.zeros((n_rows, 3)), np.zeros((n_rows, 3))
    generated = noise.signals(config)
    return generated["measurement_noise_q"][:n_rows], generated["measurement_noise_V"][:n_rows]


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
    controller = _core.Controller(dict(config))
    n_wheels = int(controller.wheels)
    names = columns(n_wheels)
    col = {name: i for i, name in enumerate(names)}
    t_grid = np.arange(n_rows, dtype=np.float64) * dt
    q_ref, dq_ref, ddq_ref = signals.reference_with_acceleration(config, t_grid)
    d_grid = signals.disturbance(config, t_grid)
    noise_q, noise_v = measurement_noise(config, n_rows)
    has_noise = bool(np.any(noise_q) or np.any(noise_v))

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
    keys, i_report = _report_layout(names, n_wheels)
    i_ok = col["constraint_ok"]
    i_in = col["input_ok"]
    i_vr = _block(col, ("vr_x", "vr_y", "vr_theta"))
    i_flags = [(col[name], name) for name in _FLAG_COLUMNS if name in col]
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
        row[i_report] = concat([out[key] for key in keys])
        ok = bool(out["constraint_ok"])
        row[i_ok] = 1.0 if ok else 0.0
        finite = bool(out["input_ok"])
        row[i_in] = 1.0 if finite else 0.0
        for i, name in i_flags:
            row[i] = 1.0 if out[name] else 0.0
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
