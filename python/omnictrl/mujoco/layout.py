"""Wheel layouts of omnidirectional robots, and the rigid-body model they imply.

A robot is a sequence of :class:`Wheel`: position ``p_i`` (body frame, from
the centre of mass), unit drive direction ``d_i`` (a positive wheel speed
moves the chassis along ``+d_i``), radius ``r_i`` and roller angle
``gamma_i``, the angle from ``d_i`` to the axle ``u_i = cos(gamma) d_i +
sin(gamma) a_i`` of the roller in contact, with ``a_i = z x d_i`` (``d_i``
turned by +90 degrees, the wheel's axle). With ``e_i = d_i + tan(gamma_i)
a_i`` the wheels roll without slip when

    ``r_i w_i = e_ix vx + e_iy vy + (p_ix e_iy - p_iy e_ix) omega``,

i.e. ``w = J V`` (:func:`wheel_matrix`). Lagrange's equations with the
rollers' own inertia neglected give (:func:`rigid_body_model`)

    ``M V' = n J^T tau - c J^T J V + m omega (vy, -vx, 0)``,
    ``M = diag(m, m, Iv) + Iw J^T J``.

:func:`wheel_layout` gives the presets ``"kiwi"`` (three omni wheels at 30,
150 and 270 degrees), ``"omni4"`` (four omni wheels at 45, 135, 225 and 315
degrees) and ``"mecanum4"`` (four mecanum wheels in the X layout);
:func:`config_wheels` gives the wheels the native core derives for a
config's robot (its ``robot`` section), which is what the closed loop on
MuJoCo builds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DRIVE_DIRECTIONS",
    "PRESETS",
    "Wheel",
    "config_wheels",
    "rigid_body_model",
    "wheel_layout",
    "wheel_matrix",
    "wheels_from_model",
]

SQRT3 = math.sqrt(3.0)

#: Drive directions d_i of the kiwi's wheels in the chassis frame (paper's corrected model).
DRIVE_DIRECTIONS: tuple[tuple[float, float], ...] = (
    (-0.5, SQRT3 / 2.0),
    (-0.5, -SQRT3 / 2.0),
    (1.0, 0.0),
)

#: Names :func:`wheel_layout` knows.
PRESETS: tuple[str, ...] = ("kiwi", "omni4", "mecanum4")


@dataclass(frozen=True)
class Wheel:
    """One wheel of the robot, in the chassis frame.

    Attributes
    ----------
    position : tuple of float
        Centre ``(px, py)`` of the wheel's contact patch, m, from the centre
        of mass.
    direction : tuple of float
        Unit drive direction ``(dx, dy)``: a positive wheel speed moves the
        chassis along it.
    radius : float
        Wheel radius, m.
    roller_angle : float
        Angle ``gamma`` from ``direction`` to the axle of the roller in
        contact, rad: 0 for an omni wheel, +-pi/4 for a mecanum wheel;
        ``|gamma| < pi/2``.
    """

    position: tuple[float, float]
    direction: tuple[float, float]
    radius: float
    roller_angle: float = 0.0

    def __post_init__(self) -> None:
        dx, dy = (float(v) for v in self.direction)
        if abs(math.hypot(dx, dy) - 1.0) > 1e-9:
            raise ValueError(f"direction {self.direction}: must be a unit vector")
        if not (self.radius > 0.0 and math.isfinite(self.radius)):
            raise ValueError(f"radius = {self.radius}: allowed range: > 0 and finite")
        if not abs(self.roller_angle) < 0.5 * math.pi - 1e-6:
            raise ValueError(f"roller_angle = {self.roller_angle}: allowed range: |angle| < pi/2")

    @property
    def axle(self) -> tuple[float, float]:
        """The wheel axle ``a = z x d = (-dy, dx)``."""
        return (-self.direction[1], self.direction[0])

    @property
    def rolling_direction(self) -> tuple[float, float]:
        """``e = d + tan(gamma) a``: ``r w = e . v_p`` for the contact point's velocity ``v_p``."""
        t = math.tan(self.roller_angle)
        (dx, dy), (ax, ay) = self.direction, self.axle
        return (dx + t * ax, dy + t * ay)


def wheel_layout(preset: str, L: float, r: float) -> tuple[Wheel, ...]:
    """The wheels of a preset robot.

    Parameters
    ----------
    preset : {"kiwi", "omni4", "mecanum4"}
        ``"kiwi"``: omni wheels at ``phi = 30, 150, 270`` degrees,
        ``p = L (cos phi, sin phi)``, ``d = (-sin phi, cos phi)`` (the
        paper's ``d1 = (-1/2, sqrt3/2)``, ``d2 = (-1/2, -sqrt3/2)``,
        ``d3 = (1, 0)``). ``"omni4"``: the same at ``phi = 45, 135, 225,
        315`` degrees. ``"mecanum4"``: X layout, wheels at ``(+-lx, +-ly)``
        with ``lx = ly = L / sqrt2``, front-left, front-right, rear-left,
        rear-right, all driving along ``(1, 0)``, roller angles ``-45, +45,
        +45, -45`` degrees.
    L : float
        Distance of the wheels from the centre, m.
    r : float
        Wheel radius, m.

    Returns
    -------
    tuple of Wheel

    Raises
    ------
    ValueError
        For an unknown preset.
    """
    ell, rad = float(L), float(r)
    if preset == "kiwi":
        # the paper's constants, so that the model is the one the core uses bit for bit
        return tuple(
            Wheel((ell * dy, -ell * dx), (dx, dy), rad, 0.0) for dx, dy in DRIVE_DIRECTIONS
        )
    if preset == "omni4":
        wheels = []
        for k in range(4):
            phi = 0.25 * math.pi + 0.5 * math.pi * k
            c, s = math.cos(phi), math.sin(phi)
            wheels.append(Wheel((ell * c, ell * s), (-s, c), rad, 0.0))
        return tuple(wheels)
    if preset == "mecanum4":
        lx = ly = ell / math.sqrt(2.0)
        q = 0.25 * math.pi
        corners = ((lx, ly, -q), (lx, -ly, q), (-lx, ly, q), (-lx, -ly, -q))
        return tuple(Wheel((x, y), (1.0, 0.0), rad, g) for x, y, g in corners)
    raise ValueError(f"preset = {preset!r}: allowed values: {', '.join(PRESETS)}")


def wheels_from_model(model: Mapping[str, Any]) -> tuple[Wheel, ...]:
    """The wheels of a robot model of the native core, as :class:`Wheel`.

    Parameters
    ----------
    model : Mapping
        What ``omnictrl._core.robot_model`` returns: its ``wheels``, each a
        mapping with ``position`` (2,) m, ``direction`` (2,) unit,
        ``radius`` m and ``roller_angle`` rad.

    Returns
    -------
    tuple of Wheel
        In the core's wheel order (wheel ``i`` is the core's ``i + 1``).
    """
    return tuple(
        Wheel(
            (float(w["position"][0]), float(w["position"][1])),
            (float(w["direction"][0]), float(w["direction"][1])),
            float(w["radius"]),
            float(w["roller_angle"]),
        )
        for w in model["wheels"]
    )


def config_wheels(config: Mapping[str, Any], *, section: str = "plant") -> tuple[Wheel, ...]:
    """The wheels of a config's robot, as the native core derives them.

    Parameters
    ----------
    config : Mapping
        A resolved core configuration; its ``robot`` section (a preset or
        the wheels one by one; none: the paper's kiwi) and its ``section``
        (``L`` and ``r`` of the presets).
    section : {"plant", "model"}
        The parameter section the presets are sized from.

    Returns
    -------
    tuple of Wheel
        The 3 to 8 wheels of ``omnictrl._core.robot_model(config)``.

    Raises
    ------
    ConfigError
        If the core refuses the robot (its field named).
    ImportError
        If the native core is not built.
    """
    from .. import _native

    core = _native.core()
    try:
        model = core.robot_model(dict(config), section=section)
    except _native.core_error_type(core) as exc:
        raise _native.convert_error(exc) from None
    return wheels_from_model(model)


#: Plant parameters for what depends on the wheels alone (``J``): any positive values do.
_ANY_PLANT: dict[str, float] = dict.fromkeys(("m", "L", "r", "Iv", "Iw", "c", "n"), 1.0)


def _core_model(wheels: Sequence[Wheel], plant: Mapping[str, float] | Any) -> dict[str, Any]:
    """The native core's model of these wheels on this plant (``_core.robot_model``)."""
    from .. import _native

    def get(key: str) -> float:
        return float(plant[key] if isinstance(plant, Mapping) else getattr(plant, key))

    config = {
        "plant": {k: get(k) for k in ("m", "L", "r", "Iv", "Iw", "c", "n")},
        "robot": {
            "wheels": [
                {
                    "position": list(w.position),
                    "direction": list(w.direction),
                    "radius": w.radius,
                    "roller_angle_deg": math.degrees(w.roller_angle),
                }
                for w in wheels
            ]
        },
    }
    return dict(_native.call("robot_model", config))


def wheel_matrix(wheels: Sequence[Wheel]) -> NDArray[np.float64]:
    """The wheel Jacobian ``J``: wheel speeds ``w = J V``, as the native core derives it.

    Parameters
    ----------
    wheels : sequence of Wheel
        The N wheels.

    Returns
    -------
    ndarray, shape (N, 3)
        Row i: ``(e_ix, e_iy, px e_iy - py e_ix) / r_i``, (1/m, 1/m, 1).
    """
    return np.asarray(_core_model(wheels, _ANY_PLANT)["J"], dtype=np.float64)


def rigid_body_model(wheels: Sequence[Wheel], plant: Mapping[str, float] | Any) -> dict[str, Any]:
    """The robot's velocity dynamics ``V' = A V + C (omega vy, -omega vx) + B tau``, from the core.

    Parameters
    ----------
    wheels : sequence of Wheel
        The N wheels.
    plant : Mapping or object
        ``m, L, r, Iv, Iw, c, n`` (kg, m, m, kg m^2, kg m^2, N m s, -), as keys
        or attributes (``L`` and ``r`` are not used: the wheels carry theirs).

    Returns
    -------
    dict
        ``J`` (N x 3, :func:`wheel_matrix`), ``M`` (3 x 3, ``diag(m, m, Iv)
        + Iw J^T J``, kg and kg m^2), ``B = n M^-1 J^T`` (3 x N),
        ``A = -c M^-1 J^T J`` (3 x 3, 1/s) and ``C = m M^-1[:, :2]`` (3 x 2,
        the Coriolis coefficients: ``V'`` gets ``C @ (omega vy, -omega vx)``),
        as the native core derives them (``omnictrl._core.robot_model``).
    """
    model = _core_model(wheels, plant)
    return {
        "J": np.asarray(model["J"], dtype=np.float64),
        "M": np.asarray(model["M"], dtype=np.float64),
        "B": np.asarray(model["B"], dtype=np.float64),
        "A": np.asarray(model["A"], dtype=np.float64),
        "C": np.asarray(model["K"], dtype=np.float64)[:, :2],
    }
