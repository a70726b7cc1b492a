"""``[robot]``: the robot's wheels.

A robot is a preset (``kiwi``, the paper's three omni wheels; ``omni4``;
``mecanum4``), sized by ``plant.L`` and ``plant.r``, or ``custom``: one value
per wheel in each of ``position_x``, ``position_y``, ``drive_angle_deg``,
``radius`` and ``roller_angle_deg``. The core derives the body-frame model
from them (``docs/robots.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import model_validator

from ..errors import ConfigError
from .faults import Faults
from .fields import (
    PositiveWheelValues,
    RollerAngles,
    WheelValues,
    per_wheel,
    shown,
    spec,
)
from .sections import ControllerParams, Section

__all__ = [
    "PER_WHEEL_KEYS",
    "PRESET_WHEELS",
    "Robot",
    "core_robot",
    "wheel_count_of",
]

#: Wheels of each preset.
PRESET_WHEELS: dict[str, int] = {"kiwi": 3, "omni4": 4, "mecanum4": 4}

#: The ``[controller]`` keys with one value per wheel (declared so by their types).
PER_WHEEL_KEYS: tuple[str, ...] = tuple(
    k for k, info in ControllerParams.model_fields.items() if per_wheel(info)
)

_SQRT3_2 = math.sqrt(3.0) / 2.0


class Robot(Section):
    """``[robot]``: a preset, or the wheels one by one (``preset = "custom"``).

    The custom arrays hold one value per wheel; their defaults are the
    paper's robot (wheels at 0.4 m, radius 0.05 m).
    """

    preset: Literal["kiwi", "omni4", "mecanum4", "custom"] = spec(
        "kiwi",
        'the wheels: a preset sized by plant.L and plant.r, or "custom" (the arrays below)',
    )
    position_x: WheelValues = spec(
        (0.4 * _SQRT3_2, -0.4 * _SQRT3_2, 0.0),
        "custom: x of each wheel's contact point from the centre of mass",
        "m",
    )
    position_y: WheelValues = spec((0.2, 0.2, -0.4), "custom: y of each wheel's contact point", "m")
    drive_angle_deg: WheelValues = spec(
        (120.0, 240.0, 0.0),
        "custom: direction a positive wheel speed drives the chassis, from the body x axis",
        "deg",
    )
    radius: PositiveWheelValues = spec((0.05, 0.05, 0.05), "custom: wheel radius", "m")
    roller_angle_deg: RollerAngles = spec(
        (0.0, 0.0, 0.0),
        "custom: angle of the rollers' axles from the drive direction (0 omni, ±45 mecanum)",
        "deg",
    )

    @property
    def n_wheels(self) -> int:
        """The number of wheels."""
        if self.preset == "custom":
            return len(self.position_x)
        return PRESET_WHEELS[self.preset]

    @model_validator(mode="after")
    def _same_count(self) -> Robot:
        if self.preset != "custom":
            return self
        n = len(self.position_x)
        for key in ("position_y", "drive_angle_deg", "radius", "roller_angle_deg"):
            values = getattr(self, key)
            if len(values) != n:
                raise ConfigError(
                    f"robot.{key} = {shown(list(values))}: {len(values)} values for"
                    f" {n} wheels (robot.position_x): allowed: one value per wheel",
                    f"robot.{key}",
                )
        return self


def wheel_count_of(raw: Any) -> int | None:
    """The wheel count a raw ``[robot]`` table asks for (``None`` if unreadable).

    Parameters
    ----------
    raw : Any
        The ``[robot]`` table of a parsed file (or ``None``).

    Returns
    -------
    int or None
    """
    if raw is None:
        return 3
    if not isinstance(raw, Mapping):
        return None
    preset = raw.get("preset", "kiwi")
    if preset == "custom":
        xs = raw.get("position_x")
        return len(xs) if isinstance(xs, (list, tuple)) else 3
    return PRESET_WHEELS.get(preset) if isinstance(preset, str) else None


def default_per_wheel(n: int) -> dict[str, list[float]]:
    """The ``[controller]`` per-wheel defaults for ``n`` wheels.

    Parameters
    ----------
    n : int
        Number of wheels.

    Returns
    -------
    dict of str to list of float
        Each key's default value (the same on every wheel) repeated ``n`` times.
    """
    out = {}
    for key in PER_WHEEL_KEYS:
        default = ControllerParams.model_fields[key].get_default(call_default_factory=True)
        out[key] = [float(default[0])] * n
    return out


def per_wheel_errors(
    controller: ControllerParams, robot: Robot, faults: Faults
) -> list[ConfigError]:
    """The per-wheel keys whose count is not the robot's, and a fault on no wheel.

    Returns
    -------
    list of ConfigError
    """
    n = robot.n_wheels
    out: list[ConfigError] = []
    for key in PER_WHEEL_KEYS:
        values = getattr(controller, key)
        if len(values) != n:
            out.append(
                ConfigError(
                    f"controller.{key} = {shown(list(values))}: {len(values)} values for a robot"
                    f" of {n} wheels (robot.preset = {shown(robot.preset)}): allowed: one value"
                    " per wheel",
                    f"controller.{key}",
                )
            )
    if faults.wheel > n:
        out.append(
            ConfigError(
                f"faults.wheel = {faults.wheel}: allowed range: 0 (none) to the robot's {n} wheels",
                "faults.wheel",
            )
        )
    return out


def core_robot(robot: Robot) -> dict[str, Any] | None:
    """The core's ``robot`` section (``None`` for the paper's robot).

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    dict or None
        ``{"preset": name}``, or ``{"wheels": [{"position", "direction",
        "radius", "roller_angle_deg"}, ...]}`` for a custom robot (SI units,
        the roller angle in degrees).
    """
    if robot.preset == "kiwi":
        return None
    if robot.preset != "custom":
        return {"preset": robot.preset}
    wheels = []
    for x, y, angle, r, gamma in zip(
        robot.position_x,
        robot.position_y,
        robot.drive_angle_deg,
        robot.radius,
        robot.roller_angle_deg,
        strict=True,
    ):
        a = math.radians(angle)
        wheels.append(
            {
                "position": [x, y],
                "direction": [math.cos(a), math.sin(a)],
                "radius": r,
                "roller_angle_deg": gamma,
            }
        )
    return {"wheels": wheels}
