"""The MuJoCo robot as a stepped plant: the faults it takes, what it refuses, its runs.

:func:`simulate_mujoco` closes a core configuration on the roller-level
MuJoCo robot (:class:`~omnictrl.mujoco.plant.MujocoRobot`), through the
package's stepped closed loop (:func:`omnictrl.run.loop.closed_loop`) with
the robot as its stepper; :func:`check_runnable` refuses, before anything
runs, what that loop cannot run. The loop takes a failing wheel and the
floor's slip (:data:`LOOP_FAULTS`); the other faults run on the core's
rigid-body plant.

:class:`MujocoPlant` is the same robot as a
:class:`~omnictrl.run.plants.Plant` of the studies, with its model options.
:func:`omnictrl.mujoco.run.run_mujoco` is the richer single run of
``omnictrl run --plant mujoco`` (the ideal twin, diagnostics, pictures).

Examples
--------
>>> from omnictrl.mujoco import MujocoPlant
>>> plant = MujocoPlant()
>>> plant.name, plant.takes_fault("slip"), plant.takes_fault("delay")
('mujoco', True, False)
>>> import omnictrl
>>> result = omnictrl.compare("paper", ["blf-dsc"], plant=plant)  # doctest: +SKIP
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from .. import _native, signals
from ..errors import ConfigError
from ..run.loop import closed_loop
from ..run.plants import Plant
from ..scenario.faults import TABLE_KEYS
from .layout import config_wheels
from .model import ModelOptions

if TYPE_CHECKING:
    from ..run.simulate import SimResult
    from ..scenario import Scenario

__all__ = [
    "LOOP_FAULTS",
    "MujocoPlant",
    "check_runnable",
    "rigid_body_faults",
    "simulate_mujoco",
    "slip",
    "wheel_fault",
]

FloatArray = NDArray[np.float64]

#: The faults the MuJoCo loop takes (their ``[faults]`` tables, and their
#: names in :data:`omnictrl.scenario.faults.FAULT_KINDS`): a failing wheel
#: and the floor's slip; the others are injected by the core's simulator.
LOOP_FAULTS: tuple[str, ...] = ("wheel", "slip")


def wheel_fault(config: Mapping[str, Any], n_wheels: int) -> tuple[int, float, float] | None:
    """The failing wheel of a config (``faults.wheel``), checked against the robot.

    Parameters
    ----------
    config : Mapping
        Resolved core configuration.
    n_wheels : int
        Number of wheels N of its robot.

    Returns
    -------
    tuple of (int, float, float) or None
        ``(i, lambda, start)``: the wheel (0-based), the fraction of its
        torque it delivers (0: dead, 1: intact) and the time from which it
        does, s; ``None`` without a fault.

    Raises
    ------
    ConfigError
        For a wheel outside ``1..N``, ``lambda`` outside ``[0, 1]`` or a
        start that is not finite (the core's messages and fields).
    """
    faults = config.get("faults") or {}
    fault = faults.get("wheel") if isinstance(faults, Mapping) else None
    if not fault:
        return None
    wheel = fault.get("wheel")
    if isinstance(wheel, bool) or not isinstance(wheel, int) or not 1 <= wheel <= n_wheels:
        raise ConfigError(
            f"faults.wheel.wheel = {wheel}: allowed range: a wheel of the robot, "
            f"from 1 to its number of wheels ({n_wheels})",
            "faults.wheel.wheel",
        )
    lam = float(fault.get("effectiveness", math.nan))
    if not 0.0 <= lam <= 1.0:
        raise ConfigError(
            f"faults.wheel.effectiveness = {lam}: allowed range: from 0 to 1",
            "faults.wheel.effectiveness",
        )
    start = float(fault.get("start", math.nan))
    if not math.isfinite(start):
        raise ConfigError(
            f"faults.wheel.start = {start}: allowed range: finite", "faults.wheel.start"
        )
    return wheel - 1, lam, start


def slip(config: Mapping[str, Any]) -> tuple[float, float, float] | None:
    """The floor's slip of a config (``faults.slip``), if any.

    Parameters
    ----------
    config : Mapping
        Resolved core configuration.

    Returns
    -------
    tuple of (float, float, float) or None
        ``(fraction, start, duration)``: the fraction of the contacts'
        sliding friction left, and its window, s.
    """
    faults = config.get("faults") or {}
    table = faults.get("slip") if isinstance(faults, Mapping) else None
    if not table:
        return None
    return float(table["friction"]), float(table["start"]), float(table["duration"])


def rigid_body_faults(config: Mapping[str, Any]) -> list[str]:
    """The faults of a config the MuJoCo loop does not take (their scenario keys).

    It takes the failing wheel and the slip; the sensor, timing, robot and
    task faults are injected by the core's simulator only.

    Parameters
    ----------
    config : Mapping
        Resolved core configuration.

    Returns
    -------
    list of str
        ``faults.<key>`` of each, in the order of the section.
    """
    faults = config.get("faults") or {}
    if not isinstance(faults, Mapping):
        return []
    return [
        f"faults.{key}"
        for table, key in TABLE_KEYS.items()
        if table in faults and table not in LOOP_FAULTS
    ]


class _Stepper:
    """:class:`~omnictrl.run.loop.PlantStepper` over a :class:`MujocoRobot`.

    A wheel fault ``(i, lambda, start)`` scales the torque of wheel ``i``
    by ``lambda`` over every controller period that starts at or after
    ``start``, as the core's simulator does. A slip ``(fraction, start,
    duration)`` scales the sliding friction of every geom (MuJoCo takes the
    larger of a contact's two, so the floor's alone would not do) over the
    periods that start in its window.
    """

    def __init__(
        self,
        robot: Any,
        config: Mapping[str, Any],
        n_steps: int,
        dt: float,
        *,
        fault: tuple[int, float, float] | None = None,
        slip: tuple[float, float, float] | None = None,
    ) -> None:
        self.robot = robot
        self.n_wheels = int(robot.n_wheels)
        self.fault = fault
        self.floor_slip = slip
        self.friction = np.array(robot.model.geom_friction[:, 0])  # as built
        self.friction_scale = 1.0
        self.substeps = round(dt / robot.model.opt.timestep)
        if self.substeps < 1 or abs(self.substeps * robot.model.opt.timestep - dt) > 1e-9 * dt:
            raise ValueError(
                f"sim.dt = {dt} is not a whole multiple of the MuJoCo time step "
                f"{robot.model.opt.timestep}"
            )
        h = dt / self.substeps
        # disturbance at the middle of every MuJoCo step
        k = np.arange(n_steps * self.substeps, dtype=np.float64)
        self.d_mid = signals.disturbance(config, (k + 0.5) * h).tolist()
        self.has_d = bool(np.any(np.asarray(self.d_mid)))
        self.index = 0
        # diagnostics every `every` rows
        self.every = max(1, round(0.01 / dt))
        self.height: list[float] = []
        self.tilt: list[float] = []
        self.contacts: list[list[int]] = []
        self.slip: list[FloatArray] = []

    def state(self) -> tuple[list[float], list[float]]:
        return self.robot.state()

    def delivered(self, t: float, tau: Sequence[float]) -> list[float]:
        """The torques the motors deliver over the period from ``t`` for the applied ``tau``."""
        out = [float(x) for x in tau]
        if self.fault is not None:
            wheel, lam, start = self.fault
            if t >= start:
                out[wheel] *= lam
        return out

    def _friction_at(self, t: float) -> None:
        """Set the contacts' friction for the period from ``t``."""
        scale = 1.0
        if self.floor_slip is not None:
            fraction, start, duration = self.floor_slip
            if start <= t and t - start < duration:
                scale = fraction
        if scale != self.friction_scale:
            self.robot.model.geom_friction[:, 0] = self.friction * scale
            self.friction_scale = scale

    def advance(self, t: float, dt: float, tau: Sequence[float]) -> None:
        robot = self.robot
        step = robot.step
        self._friction_at(t)
        if self.index % (self.every * self.substeps) == 0:
            self.height.append(robot.height())
            self.tilt.append(robot.tilt())
            self.contacts.append(robot.wheel_contacts())
            self.slip.append(robot.wheel_slip())
        tau = self.delivered(t, tau)
        robot.data.ctrl[: self.n_wheels] = tau
        if not self.has_d:
            self.index += self.substeps
            step(self.substeps)
            return
        for _ in range(self.substeps):
            robot.apply(tau, self.d_mid[self.index], robot._yaw)
            self.index += 1
            step(1)


def _robot(config: Mapping[str, Any], options: ModelOptions) -> Any:
    """The config's robot in MuJoCo: the core's wheels, the controller's torque limits."""
    from .plant import MujocoRobot

    ctl = config["controller"]
    return MujocoRobot(
        config["plant"],
        options=options,
        tau_min=ctl["tau_min"],
        tau_max=ctl["tau_max"],
        wheels=config_wheels(config),
    )


def check_runnable(config: Mapping[str, Any], options: ModelOptions) -> None:
    """Refuse, before anything runs, a scenario the MuJoCo loop cannot run.

    Parameters
    ----------
    config : Mapping
        Resolved scenario configuration.
    options : ModelOptions
        The MuJoCo model options.

    Raises
    ------
    ConfigError
        For initial RBF weights, a controller period that is not a whole
        multiple of the MuJoCo time step, a robot or controller the core
        refuses (e.g. torque limits that are not one per wheel) or a wheel
        fault that is not one of the robot's wheels.
    """
    core = _native.core()
    error = _native.core_error_type(core)
    try:
        n_wheels = int(core.robot_model(dict(config))["n_wheels"])
    except error as exc:
        raise _native.convert_error(exc) from None
    ctl = config["controller"]
    for key in ("tau_min", "tau_max"):  # the motors' ranges, one per wheel
        count = len(ctl[key])
        if count != n_wheels:
            raise ConfigError(
                f"controller.{key}: {count} limits given for the robot's {n_wheels} wheels",
                f"controller.{key}",
            )
    try:
        core.Controller(dict(config))  # the rest of the controller for this robot
    except error as exc:
        raise _native.convert_error(exc) from None
    wheel_fault(config, n_wheels)
    others = rigid_body_faults(config)
    if others:
        raise ConfigError(
            f"{others[0]}: the MuJoCo loop takes the failing wheel (faults.wheel*) and the"
            " slip (faults.slip_*) only; the other faults run on the rigid-body plant",
            others[0],
        )
    if config["initial"].get("W") is not None:
        raise ConfigError("initial.W: the MuJoCo loop starts the RBF weights at zero", "initial.W")
    dt = float(config["sim"]["dt"])
    substeps = round(dt / options.timestep)
    if substeps < 1 or abs(substeps * options.timestep - dt) > 1e-9 * dt:
        raise ConfigError(
            f"sim.dt = {dt}: must be a whole multiple of the MuJoCo time step {options.timestep} s",
            "sim.dt",
        )


def simulate_mujoco(
    config: Mapping[str, Any],
    *,
    options: ModelOptions | None = None,
    settle_time: float = 0.3,
) -> tuple[FloatArray, list[str], dict[str, Any]]:
    """A core configuration closed on the MuJoCo robot, shaped like ``_core.simulate``.

    Parameters
    ----------
    config : Mapping
        A resolved core configuration (``Scenario.to_config()``, possibly
        with a controller edited, as ``omnictrl compare`` does).
    options : ModelOptions, optional
        MuJoCo model options (defaults: :class:`ModelOptions()`).
    settle_time : float
        Time the robot settles on its wheels before the run, s.

    Returns
    -------
    data : ndarray, shape (n_rows, n_columns)
        The trajectory in the core's columns for the robot's N wheels.
    columns : list of str
        Their names, ``omnictrl._core.columns(N)``.
    info : dict
        ``n_steps``, ``dt``, ``wheels`` (N), ``first_violation_t``,
        ``first_invalid_t`` and ``wall_time_s``.

    Raises
    ------
    ConfigError
        What :func:`check_runnable` refuses (initial RBF weights, a period
        that is not a whole number of MuJoCo steps, torque limits that are
        not one per wheel, a fault on a wheel the robot does not have).
    """
    opts = options if options is not None else ModelOptions()
    check_runnable(config, opts)
    robot = _robot(config, opts)
    dt = float(config["sim"]["dt"])
    n_steps = round(float(config["sim"]["duration"]) / dt)
    fault = wheel_fault(config, robot.n_wheels)
    robot.place(config["initial"]["q"], config["initial"]["V"], settle_time=settle_time)
    start = time.perf_counter()
    log = closed_loop(config, _Stepper(robot, config, n_steps, dt, fault=fault, slip=slip(config)))
    info = {
        "n_steps": n_steps,
        "dt": dt,
        "wheels": robot.n_wheels,
        "first_violation_t": log.first_violation_t,
        "first_invalid_t": log.first_invalid_t,
        "wall_time_s": time.perf_counter() - start,
    }
    return log.data, list(log.columns), info


@dataclass(frozen=True)
class MujocoPlant(Plant):
    """The roller-level MuJoCo robot of each scenario (needs the ``mujoco`` extra).

    Parameters
    ----------
    options : ModelOptions, optional
        The MuJoCo model's options (default :class:`ModelOptions()`).
    settle_time : float, optional
        Time the robot settles on its wheels before each run, s.
    """

    name: ClassVar[str] = "mujoco"
    description: ClassVar[str] = "the MuJoCo robot"
    faults: ClassVar[frozenset[str]] = frozenset(LOOP_FAULTS)

    options: ModelOptions = field(default_factory=ModelOptions)
    settle_time: float = 0.3

    def check(self, scenario: Scenario) -> None:
        """Refuse what the MuJoCo loop cannot run (:func:`check_runnable`).

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.

        Raises
        ------
        ConfigError
            For initial RBF weights, a period that is not a whole number of
            MuJoCo steps, torque limits that are not one per wheel, or a
            fault the loop does not take.
        """
        check_runnable(scenario.to_config(), self.options)

    def run(self, scenario: Scenario, *, repeat: int = 1) -> tuple[SimResult, float]:
        """The scenario closed on the MuJoCo robot, once (the physics is in the timing).

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.
        repeat : int, optional
            Ignored: one run, whose wall time includes MuJoCo's steps.

        Returns
        -------
        result : SimResult
            The trajectory in the core's columns; its ``info`` has
            ``n_steps``, ``dt``, ``wheels``, ``first_violation_t``,
            ``first_invalid_t`` and ``wall_time_s``.
        wall_s : float
            Wall time of the run, s.

        Raises
        ------
        ConfigError
            What :meth:`check` refuses.
        ImportError
            If MuJoCo is not installed.
        """
        from ..run.simulate import SimResult

        config = scenario.to_config()
        start = time.perf_counter()
        data, columns, info = simulate_mujoco(
            config, options=self.options, settle_time=self.settle_time
        )
        wall = time.perf_counter() - start
        result = SimResult(
            data=np.asarray(data, dtype=np.float64),
            columns=tuple(columns),
            params=config,
            name=scenario.name,
            info=dict(info),
        )
        return result, wall

    def fault_refusal(self, name: str) -> str:
        """Why the MuJoCo plant does not take the fault ``name``."""
        return "the MuJoCo plant takes the wheel and slip faults only"
