"""MJCF model of the three-wheeled omnidirectional robot, down to its rollers.

:func:`build_model` turns the plant parameters of a scenario
(``m, L, r, Iv, Iw, c, n``) into MJCF text. The model follows the plant of
the controller:

* a chassis (free joint) whose mass and yaw inertia make the whole robot,
  wheels and rollers included, weigh ``m`` and have the yaw inertia ``Iv``;
* three wheels at ``L (d_iy, -d_ix)`` with the drive directions
  ``d1 = (-1/2, sqrt3/2)``, ``d2 = (-1/2, -sqrt3/2)``, ``d3 = (1, 0)`` and
  the axles along ``z x d_i``, so that ``r w_i = d_i . v + L omega``;
* per wheel a ring of passive rollers on hinge joints, shaped so that the
  distance from the axle to the floor stays ``r`` as the wheel turns;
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
from .options import ROLLER_SHAPES, ModelOptions
from .rollers import RollerDesign, roller_design, rolling_radius

__all__ = [
    "DRIVE_DIRECTIONS",
    "ROLLER_SHAPES",
    "ModelGeometry",
    "ModelOptions",
    "RollerDesign",
    "build_model",
    "input_pattern",
    "model_geometry",
    "plant_coefficients",
    "plant_values",
    "roller_design",
    "rolling_radius",
]

SQRT3 = math.sqrt(3.0)

#: Drive directions d_i of the wheels in the chassis frame (paper's corrected model).
DRIVE_DIRECTIONS: tuple[tuple[float, float], ...] = (
    (-0.5, SQRT3 / 2.0),
    (-0.5, -SQRT3 / 2.0),
    (1.0, 0.0),
)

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


@dataclass(frozen=True)
class ModelGeometry:
    """Every number :func:`build_model` writes, derived from the plant.

    Attributes
    ----------
    plant : dict of str to float
        The plant parameters.
    options : ModelOptions
        The model options.
    rollers : RollerDesign
        Roller shape and placement.
    wheel_positions : ndarray, shape (3, 2)
        Wheel centres in the chassis frame, ``L (d_iy, -d_ix)``, m.
    wheel_yaws : ndarray, shape (3,)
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
        ``m - 3 assembly_mass``, kg.
    chassis_inertia : tuple of float
        Chassis principal inertias ``(Ixx, Iyy, Izz)`` about its centre of
        mass, kg m^2; ``Izz = Iv - 3 (assembly_yaw_inertia + assembly_mass L^2)``.
    radius_min, radius_max : float
        Extremes of the rolling radius over a roller pitch, m.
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

    @property
    def radius_ripple(self) -> float:
        """Relative peak-to-peak variation of the rolling radius, ``(max - min) / r``."""
        return (self.radius_max - self.radius_min) / self.plant["r"]


def model_geometry(plant: Any, options: ModelOptions | None = None) -> ModelGeometry:
    """Masses, inertias and placements of the model of ``plant``.

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters (see :func:`plant_values`).
    options : ModelOptions, optional
        Model options.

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
    m, ell, r = p["m"], p["L"], p["r"]
    rollers = roller_design(r, opts)
    n = rollers.n
    i_axis, i_across, _ = rollers.inertia
    hub_radius = max(0.25 * r, rollers.centre_radius - 0.15 * r)
    hub_half_width = 0.2 * r
    mh = float(opts.hub_mass)
    hub_axle = 0.5 * mh * hub_radius**2
    hub_across = mh * (3.0 * hub_radius**2 + (2.0 * hub_half_width) ** 2) / 12.0
    assembly_mass = mh + n * rollers.mass
    rc = rollers.centre_radius
    # about the axle: every roller's across inertia plus its offset (any roller angle)
    assembly_axle = hub_axle + n * (i_across + rollers.mass * rc * rc)
    # about the vertical: sum over the ring of sin^2 = cos^2 = N / 2 (N >= 3)
    assembly_yaw = hub_across + 0.5 * n * (rollers.mass * rc * rc + i_axis + i_across)
    armature = p["Iw"] - assembly_axle
    if armature <= 0.0:
        raise ValueError(
            f"the wheel assembly's own axle inertia {assembly_axle:.3g} kg m^2 exceeds"
            f" Iw = {p['Iw']}: lighten the hub or the rollers"
        )
    chassis_mass = m - 3.0 * assembly_mass
    if chassis_mass <= 0.0:
        raise ValueError(
            f"three wheels of {assembly_mass:.3g} kg outweigh the robot (m = {m}):"
            " lighten the hub or the rollers"
        )
    chassis_izz = p["Iv"] - 3.0 * (assembly_yaw + assembly_mass * ell * ell)
    if chassis_izz <= 0.0:
        raise ValueError(f"the wheels alone have a yaw inertia above Iv = {p['Iv']}: lighten them")
    tilt = float(opts.chassis_tilt_ratio) * chassis_izz
    positions = np.array([[ell * dy, -ell * dx] for dx, dy in DRIVE_DIRECTIONS])
    yaws = np.array([math.atan2(dy, dx) for dx, dy in DRIVE_DIRECTIONS])
    _, radius = rolling_radius(rollers)
    return ModelGeometry(
        plant=p,
        options=opts,
        rollers=rollers,
        wheel_positions=positions,
        wheel_yaws=yaws,
        hub_radius=hub_radius,
        hub_half_width=hub_half_width,
        hub_inertia=(hub_across, hub_axle, hub_across),
        assembly_mass=assembly_mass,
        assembly_axle_inertia=assembly_axle,
        assembly_yaw_inertia=assembly_yaw,
        armature=armature,
        chassis_mass=chassis_mass,
        chassis_inertia=(tilt, tilt, chassis_izz),
        radius_min=float(radius.min()),
        radius_max=float(radius.max()),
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
    **changes: Any,
) -> str:
    """MJCF text of the robot described by ``plant``.

    Parameters
    ----------
    plant : Mapping or object
        Plant parameters ``m, L, r, Iv, Iw, c, n`` (a scenario's ``plant``
        section or :class:`omnictrl.scenario.PlantParams`).
    options : ModelOptions, optional
        Model options; default :class:`ModelOptions()`.
    tau_min, tau_max : sequence of 3 float, optional
        Motor torque limits per wheel, N m (the actuators' ``ctrlrange``);
        they override the options' limits.
    **changes
        Any :class:`ModelOptions` field, e.g. ``friction=0.8``,
        ``solref=(0.002, 1.0)``, ``n_rollers=12``, ``timestep=5e-4``.

    Returns
    -------
    str
        The MJCF document. Names: body ``chassis`` (free joint ``root``),
        bodies and joints ``wheel1..3``, roller bodies ``wheel{i}_roller{k}``
        with joints of the same name, actuators ``motor1..3``, site ``imu``,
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
    g = model_geometry(plant, opts)
    p = g.plant
    r, ell = p["r"], p["L"]
    ro = g.rollers
    contact = (
        f'condim="{opts.condim}" friction="{_f(opts.friction)} '
        f'{_f(opts.torsional_friction)} {_f(opts.rolling_friction)}" '
        f'solref="{_fs(opts.solref)}" solimp="{_fs(opts.solimp)}"'
    )
    lines: list[str] = []
    add = lines.append
    add('<mujoco model="omnictrl-kiwi">')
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
    arm_len = 0.5 * (ell - g.hub_half_width - 0.1 * r)
    for i in range(3):
        x, y = g.wheel_positions[i]
        yaw = g.wheel_yaws[i]
        # strut from the plate to the wheel
        sx, sy = 0.5 * x * (1.0 - 0.15 * r / ell), 0.5 * y * (1.0 - 0.15 * r / ell)
        add(
            f'      <geom name="strut{i + 1}" class="visual" type="box" '
            f'size="{_f(0.04 * r * 2)} {_f(arm_len)} {_f(0.1 * r)}" '
            f'pos="{_f(sx)} {_f(sy)} {_f(0.5 * r)}" euler="0 0 {_f(yaw)}" '
            'rgba="0.35 0.35 0.4 1"/>'
        )
        add(f'      <body name="wheel{i + 1}" pos="{_f(x)} {_f(y)} 0" euler="0 0 {_f(yaw)}">')
        add(
            f'        <joint name="wheel{i + 1}" type="hinge" axis="0 1 0" '
            f'damping="{_f(p["c"])}" armature="{_f(g.armature)}"/>'
        )
        add(
            f'        <inertial pos="0 0 0" mass="{_f(opts.hub_mass)}" '
            f'diaginertia="{_fs(g.hub_inertia)}"/>'
        )
        add(
            f'        <geom name="hub{i + 1}" class="visual" type="cylinder" '
            f'size="{_f(g.hub_radius)} {_f(g.hub_half_width)}" zaxis="0 1 0" '
            'rgba="0.95 0.6 0.15 1"/>'
        )
        add(
            f'        <geom name="mark{i + 1}" class="visual" type="box" '
            f'size="{_f(0.45 * g.hub_radius)} {_f(1.05 * g.hub_half_width)} '
            f'{_f(0.08 * g.hub_radius)}" pos="{_f(0.5 * g.hub_radius)} 0 0" '
            'rgba="0.2 0.2 0.2 1"/>'
        )
        for k in range(ro.n):
            psi = 2.0 * math.pi * k / ro.n
            cx = ro.centre_radius * math.sin(psi)
            cz = -ro.centre_radius * math.cos(psi)
            name = f"wheel{i + 1}_roller{k}"
            add(
                f'        <body name="{name}" pos="{_f(cx)} 0 {_f(cz)}" '
                f'axisangle="0 1 0 {_f(-psi)}">'
            )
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
    for i in range(3):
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
    for i in range(3):
        add(f'    <jointvel name="wheel{i + 1}_vel" joint="wheel{i + 1}"/>')
    add("  </sensor>")
    add("</mujoco>")
    return "\n".join(lines) + "\n"
