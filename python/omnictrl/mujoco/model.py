"""MJCF model of an omnidirectional robot, down to its rollers.

:func:`build_model` turns the plant parameters of a scenario
(``m, L, r, Iv, Iw, c, n``) and a wheel layout (default the paper's
three-wheeled "kiwi" robot; see :mod:`omnictrl.mujoco.layout`) into MJCF
text. The model follows the plant of the controller:

* a chassis (free joint) whose mass and yaw inertia make the whole robot,
  wheels and rollers included, weigh ``m`` and have the yaw inertia ``Iv``;
* N wheels (3 to 8) at their positions ``p_i``, each wheel frame's x axis
  along the drive direction ``d_i`` and its axle along ``z x d_i``; for the
  kiwi ``p_i = L (d_iy, -d_ix)`` with ``d1 = (-1/2, sqrt3/2)``,
  ``d2 = (-1/2, -sqrt3/2)``, ``d3 = (1, 0)``, so that
  ``r w_i = d_i . v + L omega``;
* per wheel a ring of passive rollers on hinge joints, shaped so that the
  distance from the axle to the floor stays ``r`` as the wheel turns; a
  wheel with roller angle ``gamma != 0`` (mecanum) has its rollers turned
  by ``gamma`` about their radial line (see :mod:`omnictrl.mujoco.rollers`);
* the axle inertia ``Iw`` (the joint armature tops up what the wheel
  assembly carries itself), viscous friction ``c`` on the wheel joints and
  motors with gear ``n`` whose control range is the torque limits.

:func:`model_geometry` gives the numbers the MJCF is built from (masses,
inertias, roller sizes, the rolling-radius ripple) without building it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _native
from ..scenario.sections import ModelCoefficients
from .layout import DRIVE_DIRECTIONS, PRESETS, Wheel, wheel_layout
from .options import ROLLER_SHAPES, ModelOptions
from .rollers import RollerDesign, roller_design, rolling_radius

__all__ = [
    "DRIVE_DIRECTIONS",
    "MAX_WHEELS",
    "MIN_WHEELS",
    "ROLLER_SHAPES",
    "ModelGeometry",
    "ModelOptions",
    "RollerDesign",
    "WheelParts",
    "build_model",
    "input_pattern",
    "layout_name",
    "model_geometry",
    "plant_coefficients",
    "plant_values",
    "resolve_wheels",
    "roller_design",
    "rolling_radius",
]

#: Fewest and most wheels a model may have (the core's capacity).
MIN_WHEELS, MAX_WHEELS = 3, 8

_GRAVITY = 9.81  # m/s^2, as the MJCF's option


_PLANT_KEYS: tuple[str, ...] = ("m", "L", "r", "Iv", "Iw", "c", "n")


def plant_values(plant: Any) -> dict[str, float]:
    """The plant parameters ``m, L, r, Iv, Iw, c, n`` as floats.

    Parameters
    ----------
    plant : Mapping or object
        A mapping with those keys (a scenario's ``plant`` section, e.g.
        ``config["plant"]``) or an object with those attributes
        (:class:`omnictrl.scenario.PlantParams`).

    Returns
    -------
    dict of str to float

    Raises
    ------
    ValueError
        If a parameter is missing or not > 0.
    """
    values: dict[str, float] = {}
    for key in _PLANT_KEYS:
        raw = plant.get(key) if isinstance(plant, Mapping) else getattr(plant, key, None)
        if raw is None:
            raise ValueError(f"plant.{key}: missing")
        value = float(raw)
        if not (value > 0.0 and math.isfinite(value)):
            raise ValueError(f"plant.{key} = {value}: allowed range: > 0 and finite")
        values[key] = value
    return values


def plant_coefficients(plant: Any) -> dict[str, Any]:
    """The corrected model's coefficients ``a1, a2, a3, b1, b2`` and ``B``, from the core.

    ``D1 = 3 Iw + 2 m r^2``, ``D2 = 3 Iw L^2 + Iv r^2``,
    ``a1 = -3 c / D1``, ``a2 = 2 m r^2 / D1``, ``a3 = -3 c L^2 / D2``,
    ``b1 = n r / D1``, ``b2 = n r L / D2`` and
    ``B = [[-b1, -b1, 2 b1], [sqrt3 b1, -sqrt3 b1, 0], [b2, b2, b2]]``, as
    the native core computes them (``omnictrl._core.model_coefficients``,
    ``input_matrix``).

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters (see :func:`plant_values`).

    Returns
    -------
    dict
        ``a1, a2, a3, b1, b2`` (float), ``B`` (3x3 ndarray, 1/(kg m) and
        1/(kg m^2)), and the reduced inertias ``D1`` (kg m^2) and ``D2``
        (kg m^4) of (5).

    Raises
    ------
    ValueError
        If a parameter is missing or not > 0.
    ImportError
        If the native core is not built.
    """
    p = plant_values(plant)
    k = ModelCoefficients.of(p)
    m, ell, r, iv, iw = (p[key] for key in ("m", "L", "r", "Iv", "Iw"))
    return {
        "a1": k.a1,
        "a2": k.a2,
        "a3": k.a3,
        "b1": k.b1,
        "b2": k.b2,
        "B": k.B,
        "D1": 3.0 * iw + 2.0 * m * r * r,
        "D2": 3.0 * iw * ell * ell + iv * r * r,
    }


def input_pattern() -> NDArray[np.float64]:
    """The pattern of B's translational rows, ``B[:2] / b1``, from the core's B.

    Returns
    -------
    ndarray, shape (2, 3)
        ``[[-1, -1, 2], [sqrt3, -sqrt3, 0]]`` (dimensionless), computed from
        the input matrix the native core builds for the paper's plant.

    Raises
    ------
    ImportError
        If the native core is not built.
    """
    k = ModelCoefficients.of(_native.core().defaults()["plant"])
    return np.asarray(k.B[:2] / k.b1, dtype=np.float64)


def resolve_wheels(wheels: str | Sequence[Wheel] | None, plant: Any) -> tuple[Wheel, ...]:
    """The wheels of a model: a preset's for the plant's ``L`` and ``r``, or the given ones.

    Parameters
    ----------
    wheels : str, sequence of Wheel or None
        A preset name of :func:`omnictrl.mujoco.layout.wheel_layout`
        (``None`` = ``"kiwi"``) or the wheels themselves.
    plant : Mapping or object
        Plant parameters (see :func:`plant_values`).

    Returns
    -------
    tuple of Wheel

    Raises
    ------
    ValueError
        For an unknown preset or fewer than 3 or more than 8 wheels.
    """
    p = plant_values(plant)
    if wheels is None or isinstance(wheels, str):
        out = wheel_layout("kiwi" if wheels is None else wheels, p["L"], p["r"])
    else:
        out = tuple(wheels)
        if not all(isinstance(w, Wheel) for w in out):
            raise TypeError("wheels: expected a preset name or a sequence of Wheel")
    if not MIN_WHEELS <= len(out) <= MAX_WHEELS:
        raise ValueError(f"{len(out)} wheels: allowed range: {MIN_WHEELS} to {MAX_WHEELS}")
    return out


def layout_name(wheels: Sequence[Wheel], plant: Any) -> str:
    """The preset the wheels are (to rounding) for the plant's L and r, else ``"<N>-wheel"``."""
    p = plant_values(plant)
    given = tuple(wheels)
    for name in PRESETS:
        preset = wheel_layout(name, p["L"], p["r"])
        if len(preset) == len(given) and all(
            _same_wheel(a, b) for a, b in zip(given, preset, strict=True)
        ):
            return name
    return f"{len(wheels)}-wheel"


def _same_wheel(a: Wheel, b: Wheel) -> bool:
    """Whether two wheels agree to rounding (1e-12; the core's kiwi differs by an ulp)."""
    xs = (*a.position, *a.direction, a.radius, a.roller_angle)
    ys = (*b.position, *b.direction, b.radius, b.roller_angle)
    return all(abs(x - y) <= 1e-12 * max(1.0, abs(y)) for x, y in zip(xs, ys, strict=True))


@dataclass(frozen=True)
class WheelParts:
    """The bodies of one wheel: hub and rollers, and what they weigh.

    Attributes
    ----------
    rollers : RollerDesign
        Roller shape and placement.
    hub_radius, hub_half_width : float
        Size of the (visual) hub disc, m.
    hub_inertia : tuple of float
        Hub principal inertias ``(across, axle, across)``, kg m^2.
    assembly_mass : float
        Mass of the wheel with its rollers, kg.
    assembly_axle_inertia : float
        Axle inertia of the wheel with its rollers, kg m^2.
    assembly_yaw_inertia : float
        Inertia of the wheel with its rollers about the vertical through its
        centre, kg m^2.
    armature : float
        Wheel joint armature, ``Iw - assembly_axle_inertia``, kg m^2.
    radius_min, radius_max : float
        Extremes of the rolling radius over a roller pitch, m.
    """

    rollers: RollerDesign
    hub_radius: float
    hub_half_width: float
    hub_inertia: tuple[float, float, float]
    assembly_mass: float
    assembly_axle_inertia: float
    assembly_yaw_inertia: float
    armature: float
    radius_min: float
    radius_max: float


def _wheel_parts(wheel: Wheel, iw: float, opts: ModelOptions) -> WheelParts:
    r = wheel.radius
    gamma = wheel.roller_angle
    rollers = roller_design(r, opts, angle=gamma)
    n = rollers.n
    i_axis, i_across, _ = rollers.inertia
    hub_radius = max(0.25 * r, rollers.centre_radius - 0.15 * r)
    hub_half_width = 0.2 * r
    mh = float(opts.hub_mass)
    hub_axle = 0.5 * mh * hub_radius**2
    hub_across = mh * (3.0 * hub_radius**2 + (2.0 * hub_half_width) ** 2) / 12.0
    assembly_mass = mh + n * rollers.mass
    rc = rollers.centre_radius
    if gamma == 0.0:
        # about the axle: every roller's across inertia plus its offset
        assembly_axle = hub_axle + n * (i_across + rollers.mass * rc * rc)
        # about the vertical: sum over the ring of sin^2 = cos^2 = N / 2 (N >= 3)
        assembly_yaw = hub_across + 0.5 * n * (rollers.mass * rc * rc + i_axis + i_across)
    else:
        # roller axle u = cos(gamma) t + sin(gamma) a: (u . a)^2 = sin^2, and over
        # the ring the sum of (u . z)^2 = cos^2(gamma) N / 2
        c2, s2 = math.cos(gamma) ** 2, math.sin(gamma) ** 2
        assembly_axle = hub_axle + n * (i_axis * s2 + i_across * c2 + rollers.mass * rc * rc)
        assembly_yaw = hub_across + 0.5 * n * (
            rollers.mass * rc * rc + i_axis * c2 + i_across * (2.0 - c2)
        )
    armature = iw - assembly_axle
    if armature <= 0.0:
        raise ValueError(
            f"the wheel assembly's own axle inertia {assembly_axle:.3g} kg m^2 exceeds"
            f" Iw = {iw}: lighten the hub or the rollers"
        )
    _, radius = rolling_radius(rollers)
    return WheelParts(
        rollers=rollers,
        hub_radius=hub_radius,
        hub_half_width=hub_half_width,
        hub_inertia=(hub_across, hub_axle, hub_across),
        assembly_mass=assembly_mass,
        assembly_axle_inertia=assembly_axle,
        assembly_yaw_inertia=assembly_yaw,
        armature=armature,
        radius_min=float(radius.min()),
        radius_max=float(radius.max()),
    )


def _distance(wheel: Wheel, ell: float) -> float:
    """The wheel's distance from the centre: ``L`` itself for a wheel on the circle of radius L."""
    px, py = wheel.position
    dist = math.hypot(px, py)
    return ell if math.isclose(dist, ell, rel_tol=1e-12) else dist


@dataclass(frozen=True)
class ModelGeometry:
    """Every number :func:`build_model` writes, derived from the plant and the wheels.

    The scalar wheel attributes (``rollers`` to ``armature``,
    ``radius_min``, ``radius_max``) are those of wheel 1; ``parts`` has
    every wheel's.

    Attributes
    ----------
    plant : dict of str to float
        The plant parameters.
    options : ModelOptions
        The model options.
    rollers : RollerDesign
        Roller shape and placement.
    wheel_positions : ndarray, shape (N, 2)
        Wheel centres in the chassis frame, m (kiwi: ``L (d_iy, -d_ix)``).
    wheel_yaws : ndarray, shape (N,)
        Yaw of each wheel frame (its x axis along d_i), rad.
    hub_radius, hub_half_width : float
        Size of the (visual) hub disc, m.
    hub_inertia : tuple of float
        Hub principal inertias ``(across, axle, across)``, kg m^2.
    assembly_mass : float
        Mass of one wheel with its rollers, kg.
    assembly_axle_inertia : float
        Axle inertia of one wheel with its rollers, kg m^2.
    assembly_yaw_inertia : float
        Inertia of one wheel with its rollers about the vertical through its
        centre, kg m^2.
    armature : float
        Wheel joint armature, ``Iw - assembly_axle_inertia``, kg m^2.
    chassis_mass : float
        ``m`` less the wheel assemblies, kg.
    chassis_inertia : tuple of float
        Chassis principal inertias ``(Ixx, Iyy, Izz)`` about its centre of
        mass, kg m^2; ``Izz = Iv - sum_i (assembly_yaw_inertia_i +
        assembly_mass_i |p_i|^2)``.
    radius_min, radius_max : float
        Extremes of the rolling radius over a roller pitch, m.
    wheels : tuple of Wheel
        The wheels.
    parts : tuple of WheelParts
        Hub and rollers of each wheel.
    name : str
        ``"kiwi"``, ``"omni4"``, ``"mecanum4"`` or ``"<N>-wheel"``.
    suspension : tuple of float or None
        Each wheel's vertical spring: stiffness (N/m), damping (N s/m) and
        spring reference (m, the preload), or ``None`` for rigid mounts (see
        :class:`ModelOptions`).
    """

    plant: dict[str, float]
    options: ModelOptions
    rollers: RollerDesign
    wheel_positions: NDArray[np.float64]
    wheel_yaws: NDArray[np.float64]
    hub_radius: float
    hub_half_width: float
    hub_inertia: tuple[float, float, float]
    assembly_mass: float
    assembly_axle_inertia: float
    assembly_yaw_inertia: float
    armature: float
    chassis_mass: float
    chassis_inertia: tuple[float, float, float]
    radius_min: float
    radius_max: float
    extra: dict[str, Any] = field(default_factory=dict)
    wheels: tuple[Wheel, ...] = ()
    parts: tuple[WheelParts, ...] = ()
    name: str = "kiwi"
    suspension: tuple[float, float, float] | None = None

    @property
    def n_wheels(self) -> int:
        """Number of wheels N."""
        return len(self.wheels)

    @property
    def radius_ripple(self) -> float:
        """Largest relative peak-to-peak ripple of a wheel's rolling radius, ``(max - min) / r``."""
        return max(
            (part.radius_max - part.radius_min) / wheel.radius
            for wheel, part in zip(self.wheels, self.parts, strict=True)
        )


def model_geometry(
    plant: Any,
    options: ModelOptions | None = None,
    *,
    wheels: str | Sequence[Wheel] | None = None,
) -> ModelGeometry:
    """Masses, inertias and placements of the model of ``plant``.

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters (see :func:`plant_values`).
    options : ModelOptions, optional
        Model options.
    wheels : str or sequence of Wheel, optional
        Wheel layout: a preset name (``"kiwi"``, ``"omni4"``,
        ``"mecanum4"``, for the plant's ``L`` and ``r``) or 3 to 8 wheels;
        default the kiwi.

    Returns
    -------
    ModelGeometry

    Raises
    ------
    ValueError
        If the wheels and rollers would be heavier than the robot, carry
        more axle inertia than ``Iw`` or more yaw inertia than ``Iv``.
    """
    opts = options if options is not None else ModelOptions()
    p = plant_values(plant)
    m, ell = p["m"], p["L"]
    layout = resolve_wheels(wheels, p)
    parts = tuple(_wheel_parts(w, p["Iw"], opts) for w in layout)
    chassis_mass = m - sum(part.assembly_mass for part in parts)
    if chassis_mass <= 0.0:
        raise ValueError(
            f"{len(parts)} wheels of {parts[0].assembly_mass:.3g} kg outweigh the robot"
            f" (m = {m}): lighten the hub or the rollers"
        )
    wheel_yaw = 0.0
    for w, part in zip(layout, parts, strict=True):
        dist = _distance(w, ell)
        wheel_yaw += part.assembly_yaw_inertia + part.assembly_mass * dist * dist
    chassis_izz = p["Iv"] - wheel_yaw
    if chassis_izz <= 0.0:
        raise ValueError(f"the wheels alone have a yaw inertia above Iv = {p['Iv']}: lighten them")
    tilt = float(opts.chassis_tilt_ratio) * chassis_izz
    positions = np.array([w.position for w in layout], dtype=np.float64)
    yaws = np.array([math.atan2(w.direction[1], w.direction[0]) for w in layout])
    deflection = opts.suspension_deflection
    if deflection is None:
        deflection = 0.0 if len(layout) == MIN_WHEELS else 0.002
    suspension = None
    if deflection > 0.0:
        share = chassis_mass / len(layout)  # the chassis' weight each spring carries
        stiffness = share * _GRAVITY / deflection
        damping = 2.0 * float(opts.suspension_damping_ratio) * math.sqrt(stiffness * share)
        suspension = (stiffness, damping, -deflection)
    first = parts[0]
    return ModelGeometry(
        plant=p,
        options=opts,
        rollers=first.rollers,
        wheel_positions=positions,
        wheel_yaws=yaws,
        hub_radius=first.hub_radius,
        hub_half_width=first.hub_half_width,
        hub_inertia=first.hub_inertia,
        assembly_mass=first.assembly_mass,
        assembly_axle_inertia=first.assembly_axle_inertia,
        assembly_yaw_inertia=first.assembly_yaw_inertia,
        armature=first.armature,
        chassis_mass=chassis_mass,
        chassis_inertia=(tilt, tilt, chassis_izz),
        radius_min=first.radius_min,
        radius_max=first.radius_max,
        wheels=layout,
        parts=parts,
        name=layout_name(layout, p),
        suspension=suspension,
    )


def _f(x: float) -> str:
    """A number for MJCF (shortest round-trip repr)."""
    return repr(float(x))


def _fs(values: Sequence[float]) -> str:
    return " ".join(_f(v) for v in values)


def build_model(
    plant: Any,
    *,
    options: ModelOptions | None = None,
    tau_min: Sequence[float] | None = None,
    tau_max: Sequence[float] | None = None,
    wheels: str | Sequence[Wheel] | None = None,
    **changes: Any,
) -> str:
    """MJCF text of the robot described by ``plant`` and ``wheels``.

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters ``m, L, r, Iv, Iw, c, n`` (a scenario's ``plant``
        section or :class:`omnictrl.scenario.PlantParams`).
    options : ModelOptions, optional
        Model options; default :class:`ModelOptions()`.
    tau_min, tau_max : sequence of N float, optional
        Motor torque limits per wheel, N m (the actuators' ``ctrlrange``);
        they override the options' limits.
    wheels : str or sequence of Wheel, optional
        Wheel layout: ``"kiwi"`` (the default, the paper's robot),
        ``"omni4"``, ``"mecanum4"`` (for the plant's ``L`` and ``r``) or 3
        to 8 :class:`omnictrl.mujoco.layout.Wheel`.
    **changes
        Any :class:`ModelOptions` field, e.g. ``friction=0.8``,
        ``solref=(0.002, 1.0)``, ``n_rollers=12``, ``timestep=5e-4``.

    Returns
    -------
    str
        The MJCF document. Names: body ``chassis`` (free joint ``root``),
        bodies and joints ``wheel1..N``, roller bodies ``wheel{i}_roller{k}``
        with joints of the same name, actuators ``motor1..N``, site ``imu``,
        floor geom ``floor``; sensors ``pos``, ``quat``, ``linvel`` and
        ``gyro`` (chassis, body frame for the velocities) and
        ``wheel{i}_vel``.

    Examples
    --------
    >>> import mujoco  # doctest: +SKIP
    >>> xml = build_model({"m": 9, "L": 0.4, "r": 0.05, "Iv": 11, "Iw": 0.05,
    ...                    "c": 0.02, "n": 1}, friction=1.0)  # doctest: +SKIP
    >>> model = mujoco.MjModel.from_xml_string(xml)  # doctest: +SKIP
    """
    opts = options if options is not None else ModelOptions()
    if tau_min is not None:
        changes["tau_min"] = tuple(float(v) for v in tau_min)
    if tau_max is not None:
        changes["tau_max"] = tuple(float(v) for v in tau_max)
    if changes:
        opts = opts.with_(**changes)
    g = model_geometry(plant, opts, wheels=wheels)
    p = g.plant
    r, ell = p["r"], p["L"]
    n_wheels = g.n_wheels
    for name, limit in (("tau_min", opts.tau_min), ("tau_max", opts.tau_max)):
        if limit is not None and len(limit) != n_wheels:
            raise ValueError(f"{name}: {len(limit)} values for {n_wheels} wheels")
    contact = (
        f'condim="{opts.condim}" friction="{_f(opts.friction)} '
        f'{_f(opts.torsional_friction)} {_f(opts.rolling_friction)}" '
        f'solref="{_fs(opts.solref)}" solimp="{_fs(opts.solimp)}"'
    )
    lines: list[str] = []
    add = lines.append
    add(f'<mujoco model="omnictrl-{g.name}">')
    add('  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>')
    add(
        f'  <option timestep="{_f(opts.timestep)}" integrator="{opts.integrator}" '
        f'cone="{opts.cone}" impratio="{_f(opts.impratio)}" solver="{opts.solver}" '
        f'iterations="{int(opts.iterations)}" tolerance="{_f(opts.tolerance)}" '
        'gravity="0 0 -9.81"/>'
    )
    add('  <size memory="8M"/>')
    add('  <visual><global offwidth="1280" offheight="960"/><quality shadowsize="2048"/></visual>')
    add("  <default>")
    add('    <default class="visual"><geom contype="0" conaffinity="0" group="1"/></default>')
    add(
        '    <default class="roller">'
        f'<joint type="hinge" axis="1 0 0" damping="{_f(opts.roller_damping)}" '
        f'armature="{_f(opts.roller_armature)}"/>'
        f'<geom contype="1" conaffinity="0" group="2" rgba="0.15 0.15 0.15 1" {contact}/>'
        "</default>"
    )
    add("  </default>")
    add("  <asset>")
    add(
        '    <texture name="grid" type="2d" builtin="checker" width="512" height="512" '
        'rgb1="0.82 0.84 0.86" rgb2="0.70 0.72 0.75"/>'
    )
    add('    <material name="floor" texture="grid" texrepeat="10 10" reflectance="0"/>')
    add("  </asset>")
    add("  <worldbody>")
    add('    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" castshadow="true"/>')
    add(
        f'    <geom name="floor" type="plane" size="{_f(opts.floor_size)} '
        f'{_f(opts.floor_size)} 0.05" material="floor" contype="0" conaffinity="1" {contact}/>'
    )
    add(f'    <body name="chassis" pos="0 0 {_f(r)}">')
    add('      <freejoint name="root"/>')
    add(
        f'      <inertial pos="0 0 0" mass="{_f(g.chassis_mass)}" '
        f'diaginertia="{_fs(g.chassis_inertia)}"/>'
    )
    plate = 0.85 * ell
    add(
        f'      <geom name="plate" class="visual" type="cylinder" size="{_f(plate)} '
        f'{_f(0.1 * r)}" pos="0 0 {_f(0.9 * r)}" rgba="0.25 0.45 0.75 0.9"/>'
    )
    add(
        f'      <geom name="heading" class="visual" type="box" size="{_f(0.35 * ell)} '
        f'{_f(0.05 * ell)} {_f(0.02 * r)}" pos="{_f(0.4 * ell)} 0 {_f(1.02 * r)}" '
        'rgba="0.9 0.3 0.2 1"/>'
    )
    add('      <site name="imu" pos="0 0 0" size="0.01"/>')
    for i in range(n_wheels):
        wheel, part = g.wheels[i], g.parts[i]
        ro = part.rollers
        x, y = g.wheel_positions[i]
        yaw = g.wheel_yaws[i]
        rw = wheel.radius
        dist = _distance(wheel, ell)
        arm_len = 0.5 * (dist - part.hub_half_width - 0.1 * rw)
        # strut from the plate to the wheel, along the line to the centre
        (ax, ay) = wheel.axle
        strut_yaw = yaw if abs(ax * y - ay * x) <= 1e-9 * dist else math.atan2(-x, y)
        sx, sy = 0.5 * x * (1.0 - 0.15 * rw / dist), 0.5 * y * (1.0 - 0.15 * rw / dist)
        add(
            f'      <geom name="strut{i + 1}" class="visual" type="box" '
            f'size="{_f(0.04 * rw * 2)} {_f(arm_len)} {_f(0.1 * rw)}" '
            f'pos="{_f(sx)} {_f(sy)} {_f(0.5 * r)}" euler="0 0 {_f(strut_yaw)}" '
            'rgba="0.35 0.35 0.4 1"/>'
        )
        z = "0" if rw == r else _f(rw - r)  # every wheel touches the floor
        add(f'      <body name="wheel{i + 1}" pos="{_f(x)} {_f(y)} {z}" euler="0 0 {_f(yaw)}">')
        if g.suspension is not None:
            k_s, c_s, ref = g.suspension
            add(
                f'        <joint name="wheel{i + 1}_lift" type="slide" axis="0 0 1" '
                f'stiffness="{_f(k_s)}" springref="{_f(ref)}" damping="{_f(c_s)}"/>'
            )
        add(
            f'        <joint name="wheel{i + 1}" type="hinge" axis="0 1 0" '
            f'damping="{_f(p["c"])}" armature="{_f(part.armature)}"/>'
        )
        add(
            f'        <inertial pos="0 0 0" mass="{_f(opts.hub_mass)}" '
            f'diaginertia="{_fs(part.hub_inertia)}"/>'
        )
        add(
            f'        <geom name="hub{i + 1}" class="visual" type="cylinder" '
            f'size="{_f(part.hub_radius)} {_f(part.hub_half_width)}" zaxis="0 1 0" '
            'rgba="0.95 0.6 0.15 1"/>'
        )
        add(
            f'        <geom name="mark{i + 1}" class="visual" type="box" '
            f'size="{_f(0.45 * part.hub_radius)} {_f(1.05 * part.hub_half_width)} '
            f'{_f(0.08 * part.hub_radius)}" pos="{_f(0.5 * part.hub_radius)} 0 0" '
            'rgba="0.2 0.2 0.2 1"/>'
        )
        gamma = wheel.roller_angle
        for k in range(ro.n):
            psi = 2.0 * math.pi * k / ro.n
            cx = ro.centre_radius * math.sin(psi)
            cz = -ro.centre_radius * math.cos(psi)
            name = f"wheel{i + 1}_roller{k}"
            if gamma == 0.0:
                frame = f'axisangle="0 1 0 {_f(-psi)}"'
            else:
                # turn by -psi about the axle, then by gamma about the roller's radial line
                c1, s1 = math.cos(-0.5 * psi), math.sin(-0.5 * psi)
                c2, s2 = math.cos(0.5 * gamma), math.sin(0.5 * gamma)
                frame = f'quat="{_fs((c1 * c2, s1 * s2, s1 * c2, c1 * s2))}"'
            add(f'        <body name="{name}" pos="{_f(cx)} 0 {_f(cz)}" {frame}>')
            add(f'          <joint name="{name}" class="roller"/>')
            add(
                f'          <inertial pos="0 0 0" mass="{_f(ro.mass)}" '
                f'diaginertia="{_fs(ro.inertia)}"/>'
            )
            if ro.shape == "ellipsoid":
                geom = f'type="ellipsoid" size="{_fs(ro.size)}"'
            elif ro.shape == "capsule":
                rad, half = ro.size
                geom = f'type="capsule" size="{_f(rad)}" fromto="{_f(-half)} 0 0 {_f(half)} 0 0"'
            else:
                geom = f'type="sphere" size="{_f(ro.size[0])}"'
            add(f'          <geom name="{name}" class="roller" {geom}/>')
            add("        </body>")
        add("      </body>")
    add("    </body>")
    add("  </worldbody>")
    add("  <actuator>")
    for i in range(n_wheels):
        rng = ""
        if opts.tau_min is not None and opts.tau_max is not None:
            lo, hi = float(opts.tau_min[i]), float(opts.tau_max[i])
            rng = f' ctrllimited="true" ctrlrange="{_f(lo)} {_f(hi)}"'
        add(f'    <motor name="motor{i + 1}" joint="wheel{i + 1}" gear="{_f(p["n"])}"{rng}/>')
    add("  </actuator>")
    add("  <sensor>")
    add('    <framepos name="pos" objtype="site" objname="imu"/>')
    add('    <framequat name="quat" objtype="site" objname="imu"/>')
    add('    <velocimeter name="linvel" site="imu"/>')
    add('    <gyro name="gyro" site="imu"/>')
    for i in range(n_wheels):
        add(f'    <jointvel name="wheel{i + 1}_vel" joint="wheel{i + 1}"/>')
    add("  </sensor>")
    add("</mujoco>")
    return "\n".join(lines) + "\n"
