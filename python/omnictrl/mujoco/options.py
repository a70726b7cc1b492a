"""Options of the MuJoCo robot model: rollers, contacts, solver, time step."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

__all__ = ["ROLLER_SHAPES", "ModelOptions"]

#: Roller shapes :func:`roller_design` knows.
ROLLER_SHAPES: tuple[str, ...] = ("ellipsoid", "capsule", "sphere")


@dataclass(frozen=True)
class ModelOptions:
    """Physical and numerical settings of the MuJoCo model.

    The defaults are the configuration this package validates against the
    ideal plant (see ``docs/mujoco.md``): 8 ellipsoid rollers per wheel, a
    0.5 ms time step (two MuJoCo steps per 1 ms controller period), a
    contact time constant of 2 ms, elliptic friction cones with
    ``impratio = 10`` and floor friction 1.

    Attributes
    ----------
    n_rollers : int
        Passive rollers per wheel, >= 3.
    roller_shape : {"ellipsoid", "capsule", "sphere"}
        ``"ellipsoid"``: each roller is an ellipsoid whose profile osculates
        the wheel circle, the rolling radius stays ``r`` to fourth order.
        ``"capsule"``: the rollers form a rounded polygon (analytic
        plane-capsule collisions, cheaper, the radius ripples by
        ``R (1 - cos(pi / N))``). ``"sphere"``: a ring of spheres (the
        cheapest; the contact point drops at every hand-over).
    roller_radius : float or None
        Radius of the roller cross-section (ellipsoid: its half-thickness;
        capsule and sphere: their radius), m; ``None`` = shape default
        (``0.7 r`` for ellipsoids, ``0.6 r`` for capsules, ``0.3 r`` for
        spheres).
    roller_half_length : float or None
        Ellipsoid rollers only: the semi-axis along the roller axis, m;
        ``None`` chooses it so that the peak-to-peak ripple of the rolling
        radius over a roller pitch is smallest (see :func:`roller_design`).
    roller_mass : float
        Mass of one roller, kg (kept small: its spin-up on entering contact
        costs energy the ideal plant does not lose).
    hub_mass : float
        Mass of one wheel hub, kg.
    friction : float
        Sliding friction coefficient, floor against roller.
    torsional_friction, rolling_friction : float
        Torsional and rolling friction coefficients (used only when
        ``condim`` is 4 or 6).
    condim : int
        Contact dimensionality (3: sliding friction only).
    solref : tuple of float
        Contact ``(time constant s, damping ratio)``.
    solimp : tuple of float
        Contact impedance ``(dmin, dmax, width, midpoint, power)``.
    timestep : float
        Physics time step, s.
    integrator : str
        MuJoCo integrator (``"implicitfast"``, ``"Euler"``, ``"RK4"``, ``"implicit"``).
    cone : {"elliptic", "pyramidal"}
        Friction cone.
    impratio : float
        Ratio of frictional to normal constraint impedance (> 1 makes
        friction stiffer, i.e. less creep).
    solver : str
        Constraint solver (``"Newton"``, ``"CG"``, ``"PGS"``).
    iterations : int
        Solver iterations.
    tolerance : float
        Solver tolerance.
    roller_damping, roller_armature : float
        Viscous damping and armature of the roller bearings (keep tiny).
    chassis_tilt_ratio : float
        Roll and pitch inertias of the chassis as a multiple of its own yaw
        inertia; must be >= 0.5 (triangle inequality).
    floor_size : float
        Half size of the rendered floor, m (the plane is infinite for physics).
    tau_min, tau_max : sequence of float or None
        Motor torque limits per wheel (the ``ctrlrange``); ``None`` = no limit.
    suspension_deflection : float or None
        Static deflection of the wheels' vertical springs under the robot's
        weight, m (each wheel body then slides along the chassis' z axis on a
        spring of stiffness ``m_chassis g / (N deflection)``, preloaded so
        that the wheel sits at its nominal height at rest); 0 = rigid wheel
        mounts; ``None`` = rigid for three wheels and 2 mm for four or more
        (a rigid chassis on four or more wheels is statically indeterminate:
        the rolling radius' ripple, tens of micrometres, is of the order of
        the contacts' compression and the wheels would hop in and out of
        contact).
    suspension_damping_ratio : float
        Damping ratio of each spring carrying its share of the chassis mass
        (``m_chassis / N``), >= 0.
    """

    n_rollers: int = 8
    roller_shape: str = "ellipsoid"
    roller_radius: float | None = None
    roller_half_length: float | None = None
    roller_mass: float = 0.005
    hub_mass: float = 0.1
    friction: float = 1.0
    torsional_friction: float = 0.0
    rolling_friction: float = 0.0
    condim: int = 3
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    timestep: float = 5e-4
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    solver: str = "Newton"
    iterations: int = 50
    tolerance: float = 1e-10
    roller_damping: float = 0.0
    roller_armature: float = 0.0
    chassis_tilt_ratio: float = 0.6
    floor_size: float = 5.0
    tau_min: tuple[float, ...] | None = None
    tau_max: tuple[float, ...] | None = None
    suspension_deflection: float | None = None
    suspension_damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        if int(self.n_rollers) != self.n_rollers or self.n_rollers < 3:
            raise ValueError(f"n_rollers = {self.n_rollers}: allowed range: integer >= 3")
        if self.roller_shape not in ROLLER_SHAPES:
            raise ValueError(
                f"roller_shape = {self.roller_shape!r}: allowed values: {', '.join(ROLLER_SHAPES)}"
            )
        for name in ("roller_mass", "hub_mass", "timestep", "impratio"):
            value = float(getattr(self, name))
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} = {value}: allowed range: > 0 and finite")
        if not self.friction > 0.0:
            raise ValueError(f"friction = {self.friction}: allowed range: > 0")
        if len(self.solref) != 2:
            raise ValueError("solref: expected (time constant, damping ratio)")
        if len(self.solimp) not in (3, 5):
            raise ValueError("solimp: expected 3 or 5 numbers")
        if self.chassis_tilt_ratio < 0.5:
            raise ValueError(
                f"chassis_tilt_ratio = {self.chassis_tilt_ratio}: allowed range: >= 0.5"
                " (triangle inequality of the chassis inertia)"
            )
        if self.suspension_deflection is not None and not (
            self.suspension_deflection >= 0.0 and math.isfinite(self.suspension_deflection)
        ):
            raise ValueError(
                f"suspension_deflection = {self.suspension_deflection}: allowed range: >= 0"
            )
        if not self.suspension_damping_ratio >= 0.0:
            raise ValueError(
                f"suspension_damping_ratio = {self.suspension_damping_ratio}: allowed range: >= 0"
            )
        if self.condim not in (1, 3, 4, 6):
            raise ValueError(f"condim = {self.condim}: allowed values: 1, 3, 4, 6")

    def with_(self, **changes: Any) -> ModelOptions:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The options as a plain dictionary."""
        return asdict(self)
