"""``[reference]``: four reference types, a union discriminated by ``type``."""

from __future__ import annotations

import copy
import functools
import math
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from .. import references as _references
from ..errors import ConfigError
from .fields import (
    CORE,
    Poses,
    PositiveReal,
    Real,
    RealVec2,
    RealVec3,
    Times,
    Vec3,
    num,
    shown,
    spec,
)
from .sections import Section

__all__ = [
    "REFERENCE_TYPES",
    "CircleReference",
    "LemniscateReference",
    "Reference",
    "SinusoidReference",
    "WaypointsReference",
]

#: The ``type`` values of ``[reference]``, in documentation order.
REFERENCE_TYPE_NAMES: tuple[str, ...] = ("sinusoid", "circle", "lemniscate", "waypoints")
_TYPE_DOC = "reference type"


class SinusoidReference(Section):
    """Sinusoidal reference ``q_r(t) = offset + amplitude * sin(omega t + phase) + rate * t``.

    Element-wise over (x, y, theta). Defaults are the paper's reference
    ``q_r = (1.5 sin 0.1t, sin 0.2t, sin 0.1t)``.
    """

    core_section = "reference"
    type: Literal["sinusoid"] = spec("sinusoid", _TYPE_DOC)
    amplitude: RealVec3 = spec(CORE, "amplitude", "m, m, rad")
    omega: RealVec3 = spec(CORE, "angular frequency", "rad/s")
    phase: RealVec3 = spec(CORE, "phase", "rad")
    offset: RealVec3 = spec(CORE, "constant offset", "m, m, rad")
    rate: RealVec3 = spec(CORE, "linear drift, rate * t", "m/s, m/s, rad/s")

    def to_core(self) -> dict[str, Any]:
        """The reference in the core's form (see :mod:`omnictrl.references`)."""
        return _references.sinusoid_config(
            amplitude=self.amplitude,
            omega=self.omega,
            phase=self.phase,
            offset=self.offset,
            rate=self.rate,
        )


class CircleReference(Section):
    """A circle: ``centre + radius (cos phi, sin phi)``, ``phi = omega t + phase``.

    ``heading = "tangent"``: theta_r is the direction of travel plus
    ``theta0`` (the robot turns with ``omega``); ``"fixed"``: theta_r = ``theta0``.
    """

    type: Literal["circle"] = spec("circle", _TYPE_DOC)
    radius: PositiveReal = spec(1.0, "radius", "m")
    omega: Real = spec(0.2, "angular speed along the circle (< 0: clockwise)", "rad/s")
    centre: RealVec2 = spec((0.0, 0.0), "centre [x, y]", "m")
    phase: Real = spec(0.0, "angle phi on the circle at t = 0", "rad")
    heading: Literal["tangent", "fixed"] = spec(
        "tangent", "heading along the direction of travel, or constant"
    )
    theta0: Real = spec(0.0, 'heading offset ("tangent") or constant heading ("fixed")', "rad")

    def to_core(self) -> dict[str, Any]:
        """The reference in the core's form: a sinusoid with a rate on theta."""
        return _references.circle_config(
            radius=self.radius,
            omega=self.omega,
            centre=self.centre,
            phase=self.phase,
            heading=self.heading,
            theta0=self.theta0,
        )


class LemniscateReference(Section):
    """A figure eight (lemniscate of Gerono), ``phi = omega t + phase``.

    ``x_r = cx + a sin(phi)``, ``y_r = cy + (a / 2) sin(2 phi)``,
    ``theta_r = theta0 + theta_amplitude sin(phi)``.
    """

    type: Literal["lemniscate"] = spec("lemniscate", _TYPE_DOC)
    a: PositiveReal = spec(1.5, "half-width along x (the half-height along y is a / 2)", "m")
    omega: Real = spec(0.1, "angular frequency of phi", "rad/s")
    centre: RealVec2 = spec((0.0, 0.0), "centre (crossing point) [x, y]", "m")
    phase: Real = spec(0.0, "phi at t = 0", "rad")
    theta0: Real = spec(0.0, "mean heading", "rad")
    theta_amplitude: Real = spec(
        0.0, "amplitude of the heading oscillation (0: fixed heading)", "rad"
    )

    def to_core(self) -> dict[str, Any]:
        """The reference in the core's form: a sinusoid per axis."""
        return _references.lemniscate_config(
            a=self.a,
            omega=self.omega,
            centre=self.centre,
            phase=self.phase,
            theta0=self.theta0,
            theta_amplitude=self.theta_amplitude,
        )


class WaypointsReference(Section):
    """Timed poses joined by a clamped cubic spline (zero velocity at both ends).

    The pose holds at the first waypoint before ``times[0]`` and at the last
    one after ``times[-1]``.
    """

    type: Literal["waypoints"] = spec("waypoints", _TYPE_DOC)
    poses: Poses = spec(((0.0, 0.0, 0.0), (1.0, 1.0, 0.5)), "waypoints [x, y, theta]", "m, m, rad")
    times: Times = spec((0.0, 20.0), "time of each waypoint", "s")

    def to_core(self) -> dict[str, Any]:
        """The reference in the core's form: the spline's breaks and coefficients."""
        return copy.deepcopy(_spline_config(self.poses, self.times))

    @model_validator(mode="after")
    def _one_increasing_time_per_pose(self) -> WaypointsReference:
        n_poses, n_times = len(self.poses), len(self.times)
        times = self.times
        if n_poses != n_times:
            raise ConfigError(
                f"reference.times = {shown(list(times))}: {n_times} times for {n_poses} poses"
                " in reference.poses: allowed: exactly one time per pose",
                "reference.times",
            )
        for j in range(1, n_times):
            if not times[j] > times[j - 1]:
                raise ConfigError(
                    f"reference.times[{j}] = {num(times[j])}: allowed range:"
                    f" > reference.times[{j - 1}] = {num(times[j - 1])} (strictly increasing)"
                    f" (in reference.times = {shown(list(times))})",
                    "reference.times",
                    location=f"reference.times[{j}]",
                )
        with np.errstate(all="ignore"):  # an overflow shows as non-finite coefficients
            coeffs = np.asarray(self.to_core()["coeffs"], dtype=np.float64)
        if not (np.all(np.isfinite(coeffs)) and math.isfinite(times[-1] - times[0])):
            raise ConfigError(
                f"reference.times = {shown(list(times))}: the spline through reference.poses"
                " overflows with these times (its coefficients are not finite): allowed: times"
                " far enough apart, and poses small enough, for finite float64 coefficients",
                "reference.times",
            )
        return self


@functools.lru_cache(maxsize=32)
def _spline_config(poses: tuple[Vec3, ...], times: tuple[float, ...]) -> dict[str, Any]:
    return _references.waypoints_config(poses=poses, times=times)


#: Reference types by their ``type`` tag.
REFERENCE_TYPES: dict[str, type[Any]] = {
    "sinusoid": SinusoidReference,
    "circle": CircleReference,
    "lemniscate": LemniscateReference,
    "waypoints": WaypointsReference,
}

#: The tag of an invalid ``type`` value (not a string): matches no reference type.
INVALID_TAG = "<invalid>"


def reference_tag(value: Any) -> str | None:
    """The ``type`` of a reference table or object; ``"sinusoid"`` when a table has none."""
    if isinstance(value, dict):
        tag = value.get("type", "sinusoid")
        return tag if isinstance(tag, str) else INVALID_TAG
    tag = getattr(value, "type", None)
    return tag if isinstance(tag, str) else None


#: Every reference type.
Reference = Union[  # noqa: UP007
    SinusoidReference, CircleReference, LemniscateReference, WaypointsReference
]

#: The schema of ``Scenario.reference``: the type is chosen by the ``type`` key
#: (default ``"sinusoid"``).
ReferenceField = Annotated[
    Union[  # noqa: UP007
        Annotated[SinusoidReference, Tag("sinusoid")],
        Annotated[CircleReference, Tag("circle")],
        Annotated[LemniscateReference, Tag("lemniscate")],
        Annotated[WaypointsReference, Tag("waypoints")],
    ],
    Discriminator(reference_tag),
    Field(description="reference trajectory q_r(t)"),
]
