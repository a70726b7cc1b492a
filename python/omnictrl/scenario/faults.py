"""``[faults]``: what a robot meets that the paper's model leaves out.

Each fault has a size (at its "off" value by default), a ``*_start`` time
and a ``*_duration`` (``inf``: to the end of the run). The random ones
(missed periods, dropouts, outliers, jitter) draw from ``sim.seed``: a run
is the same every time. The core injects them (see ``docs/failure-modes.md``);
``slip_*`` acts on the MuJoCo plant only, which has a floor to slip on.

:data:`FAULT_KINDS` lists them for studies: each kind's size key, unit and
what it does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import annotated_types as at
from pydantic import AllowInfNan, Strict

from ..errors import ConfigError
from .fields import MAX_WHEELS, Flag, Integer, NonNegativeReal, RealVec3, Vec3, num, spec
from .sections import Section

__all__ = [
    "FAULT_KINDS",
    "MAX_DELAY_PERIODS",
    "TABLE_KEYS",
    "FaultKind",
    "Faults",
    "core_faults",
]

#: The longest measurement delay the core's delay line holds, periods.
MAX_DELAY_PERIODS = 64

#: A duration: >= 0, ``inf`` to the end of the run.
Duration = Annotated[float, Strict(), AllowInfNan(True), at.Ge(0.0)]
Fraction = Annotated[NonNegativeReal, at.Le(1.0)]
_INF = math.inf


def _start(what: str) -> Any:
    return spec(0.0, f"time {what} starts", "s")


def _duration(what: str, default: float = _INF) -> Any:
    return spec(default, f"how long {what} lasts (inf: to the end)", "s")


class Faults(Section):
    """``[faults]``: a failing wheel, and faults of the sensors, the timing,
    the robot and the task, each over its own window."""

    wheel: Annotated[Integer, at.Ge(0), at.Le(MAX_WHEELS)] = spec(
        0, "failing wheel, from 1 (0: none)"
    )
    wheel_effectiveness: Fraction = spec(
        1.0, "fraction of its torque the failing wheel delivers (0: dead)"
    )
    wheel_start: NonNegativeReal = spec(0.0, "time from which it fails", "s")
    wheel_known: Flag = spec(
        False, "whether the controller's allocation is told of the failing wheel"
    )
    delay_periods: Annotated[Integer, at.Ge(0), at.Le(MAX_DELAY_PERIODS)] = spec(
        0, "pose and velocity reach the controller this many periods late (0: none)"
    )
    delay_start: NonNegativeReal = _start("the delay")
    delay_duration: Duration = _duration("the delay")
    missed_rate: Fraction = spec(
        0.0, "probability that the controller misses a period (the last torque is held)"
    )
    missed_start: NonNegativeReal = _start("missing periods")
    missed_duration: Duration = _duration("missing periods")
    jitter: NonNegativeReal = spec(
        0.0,
        "largest lateness of a new torque within its period (uniform; 0: none)",
        "s",
        note="below sim.dt",
    )
    jitter_start: NonNegativeReal = _start("the jitter")
    jitter_duration: Duration = _duration("the jitter")
    encoder_cpr: Annotated[Integer, at.Ge(0)] = spec(
        0, "wheel encoder counts per revolution; V estimated from the counts (0: exact V)"
    )
    encoder_start: NonNegativeReal = _start("the quantisation")
    encoder_duration: Duration = _duration("the quantisation")
    dropout_rate: Fraction = spec(
        0.0, "probability that a period's pose is lost (the last one held; 1: lost for good)"
    )
    dropout_start: NonNegativeReal = _start("the dropouts")
    dropout_duration: Duration = _duration("the dropouts")
    outlier_size: NonNegativeReal = spec(
        0.0, "length of a spike on the measured position, random direction (0: none)", "m"
    )
    outlier_rate: Fraction = spec(0.01, "probability of a spike per period")
    outlier_start: NonNegativeReal = _start("the outliers")
    outlier_duration: Duration = _duration("the outliers")
    stuck: Literal["none", "pose", "velocity", "both"] = spec(
        "none", "a sensor that stops updating (its value at the start held)"
    )
    stuck_start: NonNegativeReal = _start("the stuck sensor")
    stuck_duration: Duration = _duration("the stuck sensor")
    bias_q: RealVec3 = spec((0.0, 0.0, 0.0), "offset on the measured pose", "m, m, rad")
    bias_V: RealVec3 = spec(
        (0.0, 0.0, 0.0), "offset on the measured body velocity", "m/s, m/s, rad/s"
    )
    bias_start: NonNegativeReal = _start("the bias")
    bias_duration: Duration = _duration("the bias")
    torque_limit_scale: Annotated[Fraction, at.Gt(0.0)] = spec(
        1.0, "fraction of controller.tau_min/tau_max the drives deliver (not told; 1: none)"
    )
    torque_limit_start: NonNegativeReal = _start("the torque-limit drop")
    torque_limit_duration: Duration = _duration("the torque-limit drop")
    payload_mass: Annotated[float, Strict(), AllowInfNan(False)] = spec(
        0.0, "mass added to plant.m (negative: a load dropped)", "kg"
    )
    payload_inertia: Annotated[float, Strict(), AllowInfNan(False)] = spec(
        0.0, "yaw inertia added to plant.Iv", "kg m^2"
    )
    payload_start: NonNegativeReal = _start("the payload")
    payload_duration: Duration = _duration("the payload")
    pulse: RealVec3 = spec(
        (0.0, 0.0, 0.0), "push added to the disturbance d (body frame)", "m/s^2, m/s^2, rad/s^2"
    )
    pulse_start: NonNegativeReal = _start("the push")
    pulse_duration: Duration = _duration("the push", 0.2)
    reference_jump: RealVec3 = spec((0.0, 0.0, 0.0), "step added to q_r", "m, m, rad")
    reference_jump_start: NonNegativeReal = _start("the jump")
    reference_jump_duration: Duration = _duration("the jump")
    slip_friction: Annotated[Fraction, at.Gt(0.0)] = spec(
        1.0, "MuJoCo only: fraction of the floor's friction left (1: none)"
    )
    slip_start: NonNegativeReal = _start("the slip")
    slip_duration: Duration = _duration("the slip")


@dataclass(frozen=True)
class FaultKind:
    """One kind of fault, for a study over its sizes.

    Attributes
    ----------
    name : str
        Its name (``"delay"``, ...).
    key : str
        The ``[faults]`` key its size sets (for a stuck sensor: its duration).
    unit : str
        The size's unit.
    doc : str
        What it does, in a few words.
    sizes : tuple of float
        The sizes a study takes when it names none: from one the paper's
        controller shrugs off to one that breaks it (on ``paper``).
    window : str
        The prefix of its ``*_start`` and ``*_duration`` keys (default: its name).
    vector : bool
        The key is a 3-vector: the size is its x component.
    integer : bool
        The size is a whole number.
    fixed : tuple of (str, Any)
        Other ``[faults]`` keys it sets (which wheel fails, which sensor sticks).
    mujoco : bool
        It acts on the MuJoCo plant only.
    duration : float or None
        Its own duration, s, whatever the study's (a push lasts 0.2 s);
        ``0`` for a fault that has no duration key (a failing wheel stays failed).
    """

    name: str
    key: str
    unit: str
    doc: str
    sizes: tuple[float, ...]
    window: str = ""
    vector: bool = False
    integer: bool = False
    fixed: tuple[tuple[str, Any], ...] = ()
    mujoco: bool = False
    duration: float | None = None

    def __post_init__(self) -> None:
        if not self.window:
            object.__setattr__(self, "window", self.name)

    def changes(self, size: float, *, start: float, duration: float) -> dict[str, Any]:
        """The ``faults.*`` changes that give this fault of ``size`` over a window.

        Parameters
        ----------
        size : float
            Its size, in :attr:`unit`.
        start, duration : float
            Its window, s (a key that is the duration itself overrides ``duration``).

        Returns
        -------
        dict of str to Any
        """
        value: Any = int(size) if self.integer else float(size)
        if self.vector:
            value = (value, 0.0, 0.0)
        out: dict[str, Any] = {f"faults.{self.window}_start": start}
        if self.duration != 0:
            lasting = duration if self.duration is None else self.duration
            out[f"faults.{self.window}_duration"] = lasting
        out.update({f"faults.{k}": v for k, v in self.fixed})
        out[f"faults.{self.key}"] = value
        return out


_KINDS = (
    FaultKind(
        "delay", "delay_periods", "periods", "pose and V k periods late", (10, 30, 64), integer=True
    ),
    FaultKind("missed", "missed_rate", "", "share of periods missed", (0.5, 0.9, 1.0)),
    FaultKind("jitter", "jitter", "s", "torques late within the period", (5e-4, 9e-4)),
    FaultKind(
        "encoders",
        "encoder_cpr",
        "counts/rev",
        "V from quantised encoders",
        (4096, 2048, 1024),
        window="encoder",
        integer=True,
    ),
    FaultKind("dropout", "dropout_rate", "", "share of poses lost", (0.9, 0.99, 1.0)),
    FaultKind(
        "outliers",
        "outlier_size",
        "m",
        "spikes on the position (1 %)",
        (0.2, 0.45, 1.0),
        window="outlier",
    ),
    FaultKind("bias", "bias_q", "m", "offset on the measured x", (0.05, 0.2, 0.45), vector=True),
    FaultKind(
        "stuck",
        "stuck_duration",
        "s",
        "pose sensor frozen",
        (1.0, 3.0, 10.0),
        fixed=(("stuck", "pose"),),
    ),
    FaultKind(
        "torque_limit",
        "torque_limit_scale",
        "",
        "share of the limits delivered",
        (1e-3, 3e-4, 1e-4),
    ),
    FaultKind("payload", "payload_mass", "kg", "mass added", (9.0, 27.0, 81.0)),
    FaultKind(
        "pulse",
        "pulse",
        "m/s^2",
        "a push along x for 0.2 s",
        (10.0, 30.0, 50.0),
        vector=True,
        duration=0.2,
    ),
    FaultKind(
        "reference_jump", "reference_jump", "m", "q_r steps in x", (0.2, 0.45, 0.6), vector=True
    ),
    FaultKind(
        "wheel",
        "wheel_effectiveness",
        "",
        "share of torque wheel 1 delivers",
        (0.5, 0.2, 0.0),
        fixed=(("wheel", 1),),
        duration=0,
    ),
    FaultKind(
        "slip",
        "slip_friction",
        "",
        "share of the floor's friction left",
        (0.1, 0.01, 0.001),
        mujoco=True,
    ),
)
#: Every fault, for studies (``omnictrl faults``).
FAULT_KINDS: dict[str, FaultKind] = {k.name: k for k in _KINDS}

#: The ``[faults]`` key of the size of each table of the core's ``faults`` section.
TABLE_KEYS: dict[str, str] = {
    "wheel": "wheel",
    "delay": "delay_periods",
    "missed": "missed_rate",
    "jitter": "jitter",
    "encoders": "encoder_cpr",
    "dropout": "dropout_rate",
    "outliers": "outlier_size",
    "stuck": "stuck",
    "bias": "bias_q",
    "torque_limit": "torque_limit_scale",
    "payload": "payload_mass",
    "pulse": "pulse",
    "reference_jump": "reference_jump",
    "slip": "slip_friction",
}


def check_rigid_body(faults: Faults) -> None:
    """Refuse a slip for a run on the rigid-body plant (it has no floor to slip on).

    Parameters
    ----------
    faults : Faults

    Raises
    ------
    ConfigError
        Naming ``faults.slip_friction`` when it is below 1.
    """
    if faults.slip_friction != 1.0:
        raise ConfigError(
            f"faults.slip_friction = {num(faults.slip_friction)}: the rigid-body plant has no"
            " floor to slip on: allowed: 1 (none), or run on MuJoCo (--plant mujoco)",
            "faults.slip_friction",
        )


def _window(faults: Faults, prefix: str) -> dict[str, float]:
    return {
        "start": getattr(faults, f"{prefix}_start"),
        "duration": getattr(faults, f"{prefix}_duration"),
    }


def _vec(v: Vec3 | tuple[float, ...]) -> list[float]:
    return [float(x) for x in v]


def core_faults(
    faults: Faults,
    *,
    seed: int,
    tau_min: tuple[float, ...],
    tau_max: tuple[float, ...],
) -> dict[str, Any] | None:
    """The core's ``faults`` section (``None`` when no fault is set).

    Parameters
    ----------
    faults : Faults
    seed : int
        The run's seed (``sim.seed``): the random faults draw from it.
    tau_min, tau_max : tuple of float, shape (N,)
        The controller's torque limits, N m: a torque-limit drop scales them.

    Returns
    -------
    dict or None
        One table per fault set (``wheel``, ``delay``, ``missed``, ...),
        each with its size and its ``start`` and ``duration`` (s), and the
        ``seed``.
    """
    f = faults
    out: dict[str, Any] = {}
    if f.wheel != 0:
        out["wheel"] = {
            "wheel": f.wheel,
            "effectiveness": f.wheel_effectiveness,
            "start": f.wheel_start,
            "known": f.wheel_known,
        }
    if f.delay_periods:
        out["delay"] = {"periods": f.delay_periods, **_window(f, "delay")}
    if f.missed_rate:
        out["missed"] = {"rate": f.missed_rate, **_window(f, "missed")}
    if f.jitter:
        out["jitter"] = {"max": f.jitter, **_window(f, "jitter")}
    if f.encoder_cpr:
        out["encoders"] = {"counts_per_rev": float(f.encoder_cpr), **_window(f, "encoder")}
    if f.dropout_rate:
        out["dropout"] = {"rate": f.dropout_rate, **_window(f, "dropout")}
    if f.outlier_size:
        out["outliers"] = {
            "size": f.outlier_size,
            "rate": f.outlier_rate,
            **_window(f, "outlier"),
        }
    if f.stuck != "none":
        out["stuck"] = {"sensor": f.stuck, **_window(f, "stuck")}
    if any(f.bias_q) or any(f.bias_V):
        out["bias"] = {"q": _vec(f.bias_q), "V": _vec(f.bias_V), **_window(f, "bias")}
    if f.torque_limit_scale != 1.0:
        s = f.torque_limit_scale
        out["torque_limit"] = {
            "min": [s * x for x in tau_min],
            "max": [s * x for x in tau_max],
            **_window(f, "torque_limit"),
        }
    if f.payload_mass or f.payload_inertia:
        out["payload"] = {
            "mass": f.payload_mass,
            "inertia": f.payload_inertia,
            **_window(f, "payload"),
        }
    if any(f.pulse):
        out["pulse"] = {"value": _vec(f.pulse), **_window(f, "pulse")}
    if any(f.reference_jump):
        out["reference_jump"] = {"value": _vec(f.reference_jump), **_window(f, "reference_jump")}
    if f.slip_friction != 1.0:
        out["slip"] = {"friction": f.slip_friction, **_window(f, "slip")}
    if not out:
        return None
    out["seed"] = seed
    return out
