"""The sections of a scenario other than ``[reference]``: pydantic models.

Every model is frozen and forbids unknown keys. Defaults are the paper's
values; ranges, units and one-line descriptions are part of each field's
declaration (see :mod:`.fields`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar, Literal

import annotated_types as at
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, model_validator
from pydantic_core import PydanticUndefined

from .. import _native
from ..errors import ConfigError
from .fields import (
    CORE,
    MAX_DT,
    MAX_RBF_NODES,
    MAX_SEED,
    MAX_STEPS,
    MAX_SUBSTEPS,
    Centres,
    Flag,
    Integer,
    Interval,
    NonNegativeReal,
    NonNegativeVec3,
    NonNegativeWheelValues,
    PositiveInt,
    PositiveReal,
    PositiveVec3,
    PositiveWheelValues,
    RealVec3,
    Rows,
    Vec3,
    WeightsField,
    WheelValues,
    core_default,
    num,
    shown,
    spec,
)

__all__ = [
    "ControllerParams",
    "Disturbance",
    "InitialState",
    "MeasurementNoise",
    "ModelCoefficients",
    "PlantParams",
    "Section",
    "SimSettings",
    "sine_rows",
]


class Section(BaseModel):
    """Base of every section: frozen, and no unknown keys.

    A field declared with the default :data:`~.fields.CORE` takes the native
    core's default for the key of the same name in the core's section
    :attr:`core_section` (``omnictrl._core.defaults()``), read when a
    section is built.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    #: The section of the core's defaults this model's ``CORE`` fields read.
    core_section: ClassVar[str] = ""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        fields = {k: f for k, f in cls.model_fields.items() if f.default is CORE}
        for key, info in fields.items():
            info.default = PydanticUndefined
            info.default_factory = functools.partial(core_default, cls.core_section, key)
        if fields:
            cls.model_rebuild(force=True)


def _problem(message: str, field: str) -> ConfigError:
    """A broken rule between fields of one section (the error mapping keeps the message)."""
    return ConfigError(message, field)


# --------------------------------------------------------------------------
# [plant] and [model]
# --------------------------------------------------------------------------


class PlantParams(Section):
    """Physical parameters of the robot (``[plant]`` and ``[model]``).

    Defaults are the core's (the paper's robot); every value must be > 0
    and finite. Each field's unit and meaning are declared with it.
    """

    core_section = "plant"
    m: PositiveReal = spec(CORE, "robot mass", "kg")
    L: PositiveReal = spec(CORE, "distance from the centre of mass to each wheel", "m")
    r: PositiveReal = spec(CORE, "wheel radius", "m")
    Iv: PositiveReal = spec(CORE, "yaw moment of inertia of the robot", "kg m^2")
    Iw: PositiveReal = spec(CORE, "moment of inertia of one wheel about its axle", "kg m^2")
    c: PositiveReal = spec(CORE, "viscous friction coefficient of a wheel", "N m s/rad")
    n: PositiveReal = spec(CORE, "gear ratio from motor to wheel")

    def coefficients(self) -> ModelCoefficients:
        """The lumped coefficients of the dynamic model (5) and its input matrix, from the core.

        Returns
        -------
        ModelCoefficients
            ``a1, a2, a3, b1, b2`` with ``D1 = 3 Iw + 2 m r^2`` and
            ``D2 = 3 Iw L^2 + Iv r^2``: ``a1 = -3 c / D1``, ``a2 = 2 m r^2 / D1``,
            ``a3 = -3 c L^2 / D2``, ``b1 = n r / D1``, ``b2 = n r L / D2``, as
            the native core computes them (``omnictrl._core.model_coefficients``,
            ``input_matrix``).

        Raises
        ------
        ConfigError
            If the core refuses a parameter (not > 0 and finite).
        ImportError
            If the native core is not built.
        """
        return ModelCoefficients.of(self.model_dump())


@dataclass(frozen=True)
class ModelCoefficients:
    """Lumped coefficients of the dynamic model ``V' = A1 V + F(V) + B tau + d`` (5).

    Every value is the native core's (:meth:`of`); equality compares the
    five coefficients.

    Attributes
    ----------
    a1, a3 : float
        Viscous damping of the translation and of the rotation, 1/s (< 0).
    a2 : float
        Coefficient of the Coriolis term ``F(V) = (a2 w vy, -a2 w vx, 0)``.
    b1, b2 : float
        Input gains, 1/(kg m) and 1/(kg m^2).
    B : ndarray, shape (3, 3)
        The input matrix of (5); its second row is ``sqrt3 b1 (1, -1, 0)``.
    B_inv : ndarray, shape (3, 3), or None
        Its inverse, ``None`` when B is singular.
    det : float
        ``det(B)``.
    invertible : bool
        Whether the core counts B invertible (the test that makes it refuse
        a singular model).
    plant : dict of str to float
        The plant parameters ``m, L, r, Iv, Iw, c, n`` they come from.
    """

    a1: float
    a2: float
    a3: float
    b1: float
    b2: float
    B: NDArray[np.float64] = field(repr=False, compare=False)
    B_inv: NDArray[np.float64] | None = field(repr=False, compare=False)
    det: float = field(repr=False, compare=False)
    invertible: bool = field(repr=False, compare=False)
    plant: Mapping[str, float] = field(repr=False, compare=False)

    @classmethod
    def of(cls, plant: Mapping[str, float]) -> ModelCoefficients:
        """The coefficients of a plant section, as the native core computes them.

        Parameters
        ----------
        plant : Mapping
            ``m, L, r, Iv, Iw, c, n`` (SI units).

        Returns
        -------
        ModelCoefficients

        Raises
        ------
        ConfigError
            If the core refuses a parameter (field ``plant.m`` ...).
        ImportError
            If the native core is not built.
        """
        values = {k: float(v) for k, v in plant.items()}
        k = _native.call("model_coefficients", values)
        b = _native.call("input_matrix", values)
        return cls(
            a1=float(k["a1"]),
            a2=float(k["a2"]),
            a3=float(k["a3"]),
            b1=float(k["b1"]),
            b2=float(k["b2"]),
            B=np.asarray(b["B"], dtype=np.float64),
            B_inv=None if b["B_inv"] is None else np.asarray(b["B_inv"], dtype=np.float64),
            det=float(b["det"]),
            invertible=bool(b["invertible"]),
            plant=values,
        )

    @property
    def A1(self) -> NDArray[np.float64]:
        """``diag(a1, a1, a3)``, shape (3, 3), 1/s."""
        return np.diag([self.a1, self.a1, self.a3])

    def drift(self, V: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A1 V + F(V)`` for body velocities ``V`` (``omnictrl._core.drift``).

        Parameters
        ----------
        V : ndarray, shape (n, 3) or (3,)
            Body velocities (vx, vy, w), (m/s, m/s, rad/s).

        Returns
        -------
        ndarray, same shape as ``V``
            (m/s^2, m/s^2, rad/s^2).
        """
        out: NDArray[np.float64] = _native.call(
            "drift", self.plant, np.asarray(V, dtype=np.float64)
        )
        return out

    def is_invertible(self) -> tuple[bool, float]:
        """Whether B is numerically invertible, as the core decides it.

        Returns
        -------
        invertible : bool
            The core's test (``omnictrl._core.input_matrix``).
        det : float
            ``det(B)``.
        """
        return self.invertible, self.det


# --------------------------------------------------------------------------
# [controller]: one flat table; each key tagged with the control law that reads it
# --------------------------------------------------------------------------

ControlLaw = Literal["blf-dsc", "computed-torque", "sliding-mode", "cascade-pi"]

#: The groups of ``[controller]`` keys, by the control law that reads them:
#: (group, title). ``"all"``: every law; ``"blf-dsc"``: the paper's law and
#: its ablations; then one group per baseline.
CONTROLLER_GROUPS: tuple[tuple[str, str], ...] = (
    ("all", "every law"),
    ("blf-dsc", 'the paper\'s law (law = "blf-dsc") and its ablations'),
    ("computed-torque", 'the computed-torque baseline (law = "computed-torque")'),
    ("sliding-mode", 'the sliding-mode baseline (law = "sliding-mode")'),
    ("cascade-pi", 'the cascade PI baseline (law = "cascade-pi")'),
)

_ALL = {"law": "all"}
_PAPER = {"law": "blf-dsc"}
_CT = {"law": "computed-torque"}
_SMC = {"law": "sliding-mode"}
_PI = {"law": "cascade-pi"}


class ControllerParams(Section):
    """Gains, bounds and options of the controller (``[controller]``).

    One flat table, every key an attribute (``controller.k1``). Each key
    belongs to the group of the control law that reads it
    (:data:`CONTROLLER_GROUPS`, :meth:`keys_of`, :meth:`group_of`): the
    settings every law uses (``law``, ``b1``, ``b2``, ``tau_min``,
    ``tau_max``), the paper's law with its ablations, and the gains of each
    baseline (``ct_*``, ``smc_*``, ``cascade_*``). Vectors are per axis
    (x, y, theta) except the per-wheel keys (one value per wheel of the
    robot). Defaults are the core's (the paper's values).
    """

    core_section = "controller"
    k1: PositiveVec3 = spec(CORE, "gain of the virtual control (18)", "1/s", **_PAPER)
    k2: PositiveVec3 = spec(CORE, "gain of the torque law (25)", "1/s", **_PAPER)
    b1: PositiveVec3 = spec(CORE, "bound on |e1|, the position error (11)", "m, m, rad", **_ALL)
    b2: PositiveVec3 = spec(
        CORE, "bound on |e2|, the velocity error (12)", "m/s, m/s, rad/s", **_ALL
    )
    L1: PositiveVec3 = spec(
        CORE,
        "diagonal gain of beta1 in the auxiliary system (10)",
        "1/s",
        **_PAPER,
    )
    L2: PositiveVec3 = spec(
        CORE,
        "diagonal gain of beta2 in the auxiliary system (10)",
        "1/s",
        **_PAPER,
    )
    r1: PositiveReal = spec(CORE, "Levant differentiator gain r1 (24)", **_PAPER)
    r2: PositiveReal = spec(CORE, "Levant differentiator gain r2 (24)", **_PAPER)
    rho: PositiveReal = spec(CORE, "RBF learning rate (35)", **_PAPER)
    rho_w: NonNegativeReal = spec(CORE, "RBF leakage (sigma modification) of (35)", **_PAPER)
    rbf_nodes: Annotated[PositiveInt, at.Le(MAX_RBF_NODES)] = spec(
        CORE, "number of RBF nodes", **_PAPER
    )
    rbf_centres: Centres = spec(
        CORE,
        '"uniform" or one [vx, vy, w] centre per node',
        "m/s, m/s, rad/s",
        **_PAPER,
    )
    rbf_centre_range: Interval = spec(
        CORE, "[lo, hi] of the uniform centres", "m/s, m/s, rad/s", **_PAPER
    )
    rbf_width: PositiveReal = spec(CORE, "width sigma of the Gaussian nodes", "m/s", **_PAPER)
    tau_min: WheelValues = spec(
        CORE,
        "lower torque limit of each wheel (6)",
        "N m",
        note="tau_min <= tau_max",
        **_ALL,
    )
    tau_max: WheelValues = spec(CORE, "upper torque limit of each wheel (6)", "N m", **_ALL)
    allocation: Literal["clip", "optimal"] = spec(
        CORE,
        'how the demand becomes wheel torques: "clip" (B^-1 or B^+, then each wheel'
        ' clipped: the paper\'s) or "optimal" (least squares within the limits)',
        **_ALL,
    )
    allocation_regularisation: PositiveReal = spec(
        CORE,
        '"optimal" allocation: weight of |tau|² against the unmet demand, relative to B',
        when=("allocation", "optimal"),
        **_ALL,
    )
    allocation_max_iterations: Annotated[PositiveInt, at.Le(1000)] = spec(
        CORE,
        '"optimal" allocation: most active-set iterations per step',
        when=("allocation", "optimal"),
        **_ALL,
    )
    cross_term: Literal["nonsingular", "paper"] = spec(
        CORE, "form of the cross-term cancellation X in (25)", **_PAPER
    )
    cross_eps: PositiveReal = spec(
        CORE, 'regularisation of the "paper" form of X', when=("cross_term", "paper"), **_PAPER
    )
    compensation: Literal["eq7", "eq21", "off", "limited"] = spec(
        CORE, "saturation compensation fed to the auxiliary system (10)", **_PAPER
    )
    barrier_clip: Annotated[PositiveReal, at.Lt(1.0)] = spec(
        CORE, "relative clip of |e| outside the constraint set", **_PAPER
    )
    law: ControlLaw = spec(CORE, "control law: the paper's controller or a baseline", **_ALL)
    precision: Literal["f64", "f32"] = spec(
        CORE,
        'float type the controller computes in ("f32": as on a microcontroller)',
        note='"f32" with law = "blf-dsc" only',
        **_PAPER,
    )
    surface: Literal["levant", "first-order", "exact"] = spec(
        CORE, "derivative of the virtual control (dynamic surface)", **_PAPER
    )
    tau_f: PositiveReal = spec(
        CORE,
        'time constant of the "first-order" surface filter',
        "s",
        when=("surface", "first-order"),
        **_PAPER,
    )
    lyapunov: Literal["barrier", "quadratic"] = spec(
        CORE, "Lyapunov terms: tan-type barrier or plain quadratic", **_PAPER
    )
    rbf: Flag = spec(CORE, "use the RBF network (false: its output is zero)", **_PAPER)
    frontend_gate: Flag = spec(
        CORE,
        "measurement front end: replace a pose far from the model's one-step prediction"
        " (or repeated while the model moved) by the prediction (docs/frontend.md)",
        **_PAPER,
    )
    frontend_gate_bound: PositiveVec3 = spec(
        CORE,
        "front end: largest |measured - predicted| pose per axis (with frontend_gate)",
        "m, m, rad",
        **_PAPER,
    )
    frontend_gate_periods: PositiveInt = spec(
        CORE,
        "front end: most periods in a row a pose is replaced; past that it is accepted",
        "periods",
        **_PAPER,
    )
    frontend_observer: Flag = spec(
        CORE,
        "measurement front end: the velocity from wheel encoder angles by a model-based"
        " observer instead of the counts over one period (docs/frontend.md)",
        **_PAPER,
    )
    frontend_observer_bandwidth: PositiveReal = spec(
        CORE,
        "front end: bandwidth of the wheel-speed observer (with frontend_observer)",
        "rad/s",
        **_PAPER,
    )
    dtau_max: PositiveWheelValues = spec(
        CORE,
        '"limited" compensation: limit of dtau per wheel',
        "N m",
        when=("compensation", "limited"),
        **_PAPER,
    )
    beta2_max: PositiveVec3 = spec(
        CORE,
        '"limited" compensation: box of beta2',
        "m/s, m/s, rad/s",
        when=("compensation", "limited"),
        **_PAPER,
    )
    ct_kp: PositiveVec3 = spec(CORE, "computed torque: gain on q - q_r", "1/s^2", **_CT)
    ct_kd: PositiveVec3 = spec(CORE, "computed torque: gain on q' - q_r'", "1/s", **_CT)
    smc_lambda: PositiveVec3 = spec(CORE, "sliding mode: surface slope", "1/s", **_SMC)
    smc_k: PositiveVec3 = spec(
        CORE, "sliding mode: switching gain", "m/s^2, m/s^2, rad/s^2", **_SMC
    )
    smc_phi: PositiveVec3 = spec(
        CORE, "sliding mode: boundary-layer width", "m/s, m/s, rad/s", **_SMC
    )
    cascade_kp_pose: PositiveVec3 = spec(CORE, "cascade PI: pose (outer) loop gain", "1/s", **_PI)
    cascade_kp: PositiveWheelValues = spec(
        CORE,
        "cascade PI: wheel velocity loop proportional gain",
        "N m s/rad",
        **_PI,
    )
    cascade_ki: NonNegativeWheelValues = spec(
        CORE, "cascade PI: wheel velocity loop integral gain", "N m/rad", **_PI
    )

    @classmethod
    def group_of(cls, key: str) -> str:
        """The group of a key: ``"all"`` or the control law that reads it.

        Parameters
        ----------
        key : str
            A ``[controller]`` key.

        Returns
        -------
        str
            One of the groups of :data:`CONTROLLER_GROUPS`.
        """
        extra = cls.model_fields[key].json_schema_extra
        assert isinstance(extra, dict)
        return str(extra["law"])

    @classmethod
    def option_of(cls, key: str) -> tuple[str, str] | None:
        """The option setting under which the paper's law reads a key, if any.

        Parameters
        ----------
        key : str
            A ``[controller]`` key.

        Returns
        -------
        (str, str) or None
            E.g. ``("surface", "first-order")`` for ``tau_f``; ``None`` for a
            key read whatever the options.
        """
        extra = cls.model_fields[key].json_schema_extra
        assert isinstance(extra, dict)
        when = extra.get("when")
        if not isinstance(when, list):
            return None
        return (str(when[0]), str(when[1]))

    @classmethod
    def own_keys(cls, settings: Mapping[str, object]) -> tuple[str, ...]:
        """The keys a controller reads beyond the paper's law with its options.

        Parameters
        ----------
        settings : Mapping
            ``[controller]`` settings: a baseline's ``law``, or the paper's
            options (``surface``, ``compensation``, ...).

        Returns
        -------
        tuple of str
            A baseline's gains (its group), or the keys of the paper's law
            read only under one of the options set (``tau_f`` for
            ``surface = "first-order"``); in declaration order.
        """
        law = settings.get("law", "blf-dsc")
        if law != "blf-dsc":
            return tuple(k for k in cls.model_fields if cls.group_of(k) == law)
        chosen = {(str(k), str(v)) for k, v in settings.items() if isinstance(v, str)}
        return tuple(k for k in cls.model_fields if cls.option_of(k) in chosen)

    @classmethod
    def keys_of(cls, law: str) -> tuple[str, ...]:
        """The keys a control law reads: those of every law and its own.

        Parameters
        ----------
        law : str
            ``"blf-dsc"``, ``"computed-torque"``, ``"sliding-mode"`` or
            ``"cascade-pi"``.

        Returns
        -------
        tuple of str
            In declaration order.
        """
        return tuple(k for k in cls.model_fields if cls.group_of(k) in ("all", law))

    @model_validator(mode="after")
    def _consistent(self) -> ControllerParams:
        problems: list[ConfigError] = []
        if self.precision == "f32" and self.law != "blf-dsc":
            problems.append(
                _problem(
                    'controller.precision = "f32": allowed only with controller.law = "blf-dsc"'
                    f' (the law is "{self.law}")',
                    "controller.precision",
                )
            )
        for i, (lo, hi) in enumerate(zip(self.tau_min, self.tau_max, strict=False)):
            if lo > hi:
                problems.append(
                    _problem(
                        f"controller.tau_min[{i}] = {num(lo)} > controller.tau_max[{i}] ="
                        f" {num(hi)}: allowed range: tau_min <= tau_max (tau_min ="
                        f" {shown(list(self.tau_min))}, tau_max = {shown(list(self.tau_max))})",
                        "controller.tau_min",
                    )
                )
                break
        if self.rbf_centres is not None and len(self.rbf_centres) != self.rbf_nodes:
            problems.append(
                _problem(
                    f"controller.rbf_centres: {len(self.rbf_centres)} centres for"
                    f" controller.rbf_nodes = {self.rbf_nodes}: allowed: exactly rbf_nodes"
                    ' centres, or "uniform"',
                    "controller.rbf_centres",
                )
            )
        _raise_all(problems)
        return self


def _raise_all(problems: list[ConfigError]) -> None:
    if problems:
        raise ConfigError.combine(problems)


# --------------------------------------------------------------------------
# [disturbance], [noise], [initial], [sim]
# --------------------------------------------------------------------------


def sine_rows(value: Vec3 | tuple[Vec3, ...]) -> tuple[Vec3, ...]:
    """The rows of a ``rows`` value: one 3-vector is one row.

    Parameters
    ----------
    value : Vec3 or tuple of Vec3
        E.g. ``Disturbance.amplitude``.

    Returns
    -------
    tuple of Vec3
    """
    if value and isinstance(value[0], tuple):
        return value  # type: ignore[return-value]
    return (value,)  # type: ignore[return-value]


class Disturbance(Section):
    """Additive disturbance: a sum of sinusoids, a bias and seeded band-limited noise.

    ``d(t) = sum_k amplitude_k * sin(omega_k t + phase_k) + bias + n(t)``,
    element-wise over (x, y, theta); it enters the body acceleration (8).
    ``amplitude``, ``omega`` and ``phase`` are one row of three numbers (one
    sinusoid per axis) or as many rows as there are sinusoids (up to
    ``MAX_SINES``, the same number for all three). ``n(t)`` is Gaussian
    noise low-pass filtered to ``noise_bandwidth`` with the stationary
    standard deviation ``noise_std`` (see :mod:`omnictrl.noise`). Defaults are
    the paper's ``d = 0.01 (sin t, sin 2t, sin 3t)`` with no noise.
    """

    core_section = "disturbance"
    amplitude: Rows = spec(CORE, "amplitude, a row per sinusoid", "m/s^2, m/s^2, rad/s^2")
    omega: Rows = spec(
        CORE,
        "angular frequency, a row per sinusoid",
        "rad/s",
        note="as many rows as amplitude",
    )
    phase: Rows = spec(CORE, "phase, a row per sinusoid", "rad", note="as many rows as amplitude")
    bias: RealVec3 = spec(CORE, "constant part", "m/s^2, m/s^2, rad/s^2")
    noise_std: NonNegativeVec3 = spec(
        (0.0, 0.0, 0.0),
        "stationary standard deviation of the noise n(t)",
        "m/s^2, m/s^2, rad/s^2",
    )
    noise_bandwidth: PositiveReal = spec(
        2.0, "cut-off frequency of the noise", "Hz", note="< 1 / (2 sim.dt)"
    )

    def sinusoids(self) -> tuple[tuple[Vec3, Vec3, Vec3], ...]:
        """The sinusoids as ``(amplitude, omega, phase)`` rows, one per term."""
        rows = (sine_rows(v) for v in (self.amplitude, self.omega, self.phase))
        return tuple(zip(*rows, strict=True))

    @model_validator(mode="after")
    def _same_rows(self) -> Disturbance:
        n_sines = len(sine_rows(self.amplitude))
        problems: list[ConfigError] = []
        for key in ("omega", "phase"):
            n = len(sine_rows(getattr(self, key)))
            if n != n_sines:
                problems.append(
                    _problem(
                        f"disturbance.{key}: {n} row(s) for the {n_sines} row(s) of"
                        " disturbance.amplitude: allowed: one row per sinusoid in amplitude,"
                        " omega and phase alike",
                        f"disturbance.{key}",
                    )
                )
        _raise_all(problems)
        return self


class MeasurementNoise(Section):
    """Seeded white measurement noise on what the controller reads (``[noise]``).

    At every controller period the controller reads ``q + n_q`` and
    ``V + n_V`` with independent Gaussian ``n_q``, ``n_V``; the trajectory
    keeps the true state.
    """

    q_std: NonNegativeVec3 = spec(
        (0.0, 0.0, 0.0), "standard deviation of the noise on the measured pose", "m, m, rad"
    )
    V_std: NonNegativeVec3 = spec(
        (0.0, 0.0, 0.0),
        "standard deviation of the noise on the measured velocity",
        "m/s, m/s, rad/s",
    )


class InitialState(Section):
    """Initial state of the plant, the auxiliary system and the network (``[initial]``).

    ``W`` holds the initial RBF weights, 3 rows (axes) of ``rbf_nodes``
    values, in the units of the network output (m/s^2, m/s^2, rad/s^2);
    ``None`` for zeros. In a file: ``"zeros"``, the name of a ``.npy`` /
    ``.csv`` file of shape (3, rbf_nodes) relative to the scenario file, or
    the values.
    """

    core_section = "initial"
    q: RealVec3 = spec(CORE, "initial pose (x, y, theta)", "m, m, rad", note="|e1(0)| < b1")
    V: RealVec3 = spec(
        CORE,
        "initial body-frame velocity (vx, vy, w)",
        "m/s, m/s, rad/s",
        note="|e2(0)| < b2",
    )
    beta1: RealVec3 = spec(CORE, "initial auxiliary state beta1 (10)", "m, m, rad")
    beta2: RealVec3 = spec(CORE, "initial auxiliary state beta2 (10)", "m/s, m/s, rad/s")
    W: WeightsField = spec(None, "initial RBF weights W(0) of (35)", "m/s^2, m/s^2, rad/s^2")


def round_half_away(x: float) -> int:
    """Round half away from zero, as the core does (Python's round() is half-even)."""
    return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)


class SimSettings(Section):
    """Simulation settings (``[sim]``).

    A run has ``round(duration / dt)`` controller periods, 1..``MAX_STEPS``.
    """

    core_section = "sim"
    duration: PositiveReal = spec(CORE, "simulated time", "s", note=f"1..{MAX_STEPS} periods of dt")
    dt: Annotated[PositiveReal, at.Le(MAX_DT)] = spec(CORE, "controller period", "s")
    substeps: Annotated[PositiveInt, at.Le(MAX_SUBSTEPS)] = spec(
        CORE, "RK4 steps of the plant per controller period"
    )
    seed: Annotated[Integer, at.Ge(0), at.Le(MAX_SEED)] = spec(
        0, "seed of the disturbance noise, the measurement noise and the random faults"
    )

    @model_validator(mode="after")
    def _periods(self) -> SimSettings:
        ratio = self.duration / self.dt  # inf when it overflows: too many periods
        steps = round_half_away(ratio) if math.isfinite(ratio) else None
        if steps is None or not 1 <= steps <= MAX_STEPS:
            raise _problem(
                f"sim.duration = {num(self.duration)}: with sim.dt = {num(self.dt)} that is"
                f" {steps if steps is not None else ratio} controller periods: allowed range:"
                f" 1..{MAX_STEPS} periods (round(duration / dt))",
                "sim.duration",
            )
        return self
