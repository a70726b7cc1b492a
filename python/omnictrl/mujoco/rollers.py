"""The passive rollers of an omni or mecanum wheel, shaped to roll on a circle of radius r.

A mecanum wheel's rollers are those of an omni wheel turned by the roller
angle ``gamma`` about their radial line: the roller axle of the roller in
contact is ``u = cos(gamma) d + sin(gamma) a`` (``d`` the drive direction,
``a`` the wheel axle). A real mecanum roller is the surface of revolution
about ``u`` whose silhouette seen along the axle is the wheel circle; MuJoCo
has no such primitive, so the roller stays an ellipsoid (or a capsule)
about ``u`` whose semi-axis along ``u`` is lengthened so that its
*projection* on the wheel plane is the omni roller's. The support function
in the downward direction, hence the rolling radius as the wheel turns, is
then exactly that of the omni wheel (:func:`rolling_radius`); what the
ellipsoid does not reproduce is where along the roller it touches: the
contact point slides sideways, along the axle, by up to
``(a^2 - b^2) sin(psi) sin(gamma) cos(gamma) / h`` as the roller passes,
odd in the roller's angle ``psi``, so that the lever of the wheel about the
centre ripples around its nominal value (:meth:`RollerDesign.lateral_offset`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .options import ModelOptions

__all__ = ["RollerDesign", "roller_design", "rolling_radius"]


@dataclass(frozen=True)
class RollerDesign:
    """Shape and placement of the rollers of one wheel.

    Attributes
    ----------
    shape : str
        Roller shape (see :class:`ModelOptions`).
    n : int
        Rollers per wheel.
    centre_radius : float
        Distance of each roller's centre from the wheel axle, m.
    size : tuple of float
        MJCF ``size`` of the roller geom (ellipsoid: semi-axes along the
        roller axis and across; capsule: radius and half-length; sphere:
        radius).
    cross_radius : float
        Radius of the roller cross-section at its middle, m.
    mass : float
        Mass of one roller, kg.
    inertia : tuple of float
        Principal inertias ``(I_axis, I_across, I_across)``, kg m^2.
    """

    shape: str
    n: int
    centre_radius: float
    size: tuple[float, ...]
    cross_radius: float
    mass: float
    inertia: tuple[float, float, float]
    angle: float = 0.0

    def _axis_components(self, psi: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """|Components| of the downward direction on the roller axis, its cross axis and radial."""
        along = np.abs(np.sin(psi))
        across = np.abs(np.cos(psi))
        if self.angle == 0.0:
            return along, np.zeros_like(along), across
        return along * abs(math.cos(self.angle)), along * abs(math.sin(self.angle)), across

    def lateral_offset(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sideways (along the wheel axle) offset of the contact point of one roller, m.

        Zero for omni rollers and spheres; for tilted ellipsoids
        ``(a^2 - b^2) sin(psi) sin(gamma) cos(gamma) / h`` with ``h`` the
        support (:meth:`support` less the centre's reach); for tilted
        capsules ``half sin(gamma) sign(sin psi)``.

        Parameters
        ----------
        psi : ndarray
            Angles of the roller from the downward vertical, rad.

        Returns
        -------
        ndarray
            Offset, m (same shape as ``psi``).
        """
        psi = np.asarray(psi, dtype=np.float64)
        g = self.angle
        if g == 0.0 or self.shape == "sphere":
            return np.zeros_like(psi)
        if self.shape == "ellipsoid":
            a, b = self.size[0], self.size[1]
            h = self.support(psi) - self.centre_radius * np.cos(psi)
            out: NDArray[np.float64] = (a * a - b * b) * np.sin(psi) * math.sin(g) * math.cos(g) / h
            return out
        return np.asarray(self.size[1] * math.sin(g) * np.sign(np.sin(psi)), dtype=np.float64)

    def support(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance from the axle to the floor with one roller at angle ``psi``.

        The support function of the roller whose centre is ``psi`` (rad)
        away from straight down, in the direction straight down.

        Parameters
        ----------
        psi : ndarray
            Angles of the roller from the downward vertical, rad.

        Returns
        -------
        ndarray
            The roller's reach below the axle, m (same shape as ``psi``).
        """
        psi = np.asarray(psi, dtype=np.float64)
        # |u . down|, |(z x u) . down| and |n . down|: roller axis, its cross axis, radial
        along, side, across = self._axis_components(psi)
        reach = self.centre_radius * np.cos(psi)
        if self.shape == "ellipsoid":
            a, b = self.size[0], self.size[1]
            result: NDArray[np.float64] = reach + np.sqrt(
                (a * along) ** 2 + (b * side) ** 2 + (b * across) ** 2
            )
        elif self.shape == "capsule":
            rad, half = self.size[0], self.size[1]
            result = reach + half * along + rad
        else:
            result = reach + self.size[0]
        return result


def roller_design(
    r: float, options: ModelOptions | None = None, *, angle: float = 0.0
) -> RollerDesign:
    """Size the rollers of a wheel of radius ``r`` and roller angle ``angle``.

    * Ellipsoid: cross-section radius ``b``, centre at ``r - b`` from the
      axle. A semi-axis ``a0 = sqrt(b r)`` along the roller axis gives the
      profile the wheel circle's curvature where it touches the floor (the
      rolling radius is ``r`` to fourth order in the angle); by default
      ``a`` is then tuned near ``a0`` to make the peak-to-peak ripple of the
      rolling radius over a roller pitch smallest (about 3.7 times smaller
      than with ``a0``).
    * Capsule: radius ``rho``; the capsule ends sit on a circle of radius
      ``R`` chosen so that the rounded polygon they form has the wheel
      circle's perimeter ``2 pi r``; 2 % of each end is cut back so that
      neighbouring rollers do not touch the floor at the same point.
    * Sphere: radius ``rho`` on a circle such that the mean of the lowest and
      the hand-over rolling radius is ``r``.

    For a roller angle ``gamma != 0`` (mecanum) the ellipsoid's semi-axis
    along its axle becomes ``sqrt(a^2 - b^2 sin^2 gamma) / cos gamma`` and
    the capsule's half-length ``half / cos gamma``, so that their projection
    on the wheel plane, and with it the rolling radius, is the omni
    roller's (``roller_half_length``, if given, is that projected
    semi-axis); spheres are unchanged.

    Parameters
    ----------
    r : float
        Wheel radius, m.
    options : ModelOptions, optional
        Shape, number, radius and mass of the rollers.
    angle : float
        Roller angle ``gamma``, rad, ``|gamma| < pi/2``.

    Returns
    -------
    RollerDesign
    """
    opts = options if options is not None else ModelOptions()
    n = int(opts.n_rollers)
    half_sector = math.pi / n
    mass = float(opts.roller_mass)
    if opts.roller_shape == "ellipsoid":
        b = float(opts.roller_radius) if opts.roller_radius is not None else 0.7 * r
        if not 0.0 < b < r:
            raise ValueError(f"roller_radius = {b}: allowed range: 0 < radius < r = {r}")
        a = (
            float(opts.roller_half_length)
            if opts.roller_half_length is not None
            else _minimax_half_length(r, b, n)
        )
        if a < 1.02 * r * math.sin(half_sector):
            raise ValueError(
                f"{n} ellipsoid rollers of cross-section radius {b} cannot cover the wheel:"
                " use more rollers or a larger roller_radius"
            )
        centre = r - b
        if angle != 0.0:
            if not a > b * abs(math.sin(angle)):
                raise ValueError(
                    f"ellipsoid rollers of half-length {a} and radius {b} cannot be tilted by"
                    f" {angle} rad: use a smaller roller_radius"
                )
            a = math.sqrt(a * a - (b * math.sin(angle)) ** 2) / math.cos(angle)
        size: tuple[float, ...] = (a, b, b)
        inertia = (0.4 * mass * b * b, 0.2 * mass * (a * a + b * b), 0.2 * mass * (a * a + b * b))
        cross = b
    elif opts.roller_shape == "capsule":
        rho = float(opts.roller_radius) if opts.roller_radius is not None else 0.6 * r
        if not 0.0 < rho < r:
            raise ValueError(f"roller_radius = {rho}: allowed range: 0 < radius < r = {r}")
        ring = math.pi * (r - rho) / (n * math.sin(half_sector))
        half = 0.98 * ring * math.sin(half_sector)
        centre = ring * math.cos(half_sector)
        if angle != 0.0:
            half /= math.cos(angle)
        size = (rho, half)
        # solid cylinder of length 2 h plus a sphere, about the axis and across
        axial = 0.5 * mass * rho * rho
        length = 2.0 * half
        across = mass * (3.0 * rho * rho + length * length) / 12.0 + 0.25 * mass * rho * rho
        inertia = (axial, across, across)
        cross = rho
    else:
        rho = float(opts.roller_radius) if opts.roller_radius is not None else 0.3 * r
        if not 0.0 < rho < r:
            raise ValueError(f"roller_radius = {rho}: allowed range: 0 < radius < r = {r}")
        centre = (r - rho) * 2.0 / (1.0 + math.cos(half_sector))
        size = (rho,)
        inertia = (0.4 * mass * rho * rho,) * 3
        cross = rho
    return RollerDesign(
        shape=opts.roller_shape,
        n=n,
        centre_radius=centre,
        size=tuple(float(s) for s in size),
        cross_radius=cross,
        mass=mass,
        inertia=(float(inertia[0]), float(inertia[1]), float(inertia[2])),
        angle=float(angle),
    )


def _ellipsoid_reach(r: float, b: float, a: float, psi: NDArray[np.float64]) -> NDArray[np.float64]:
    reach: NDArray[np.float64] = (r - b) * np.cos(psi) + np.sqrt(
        (a * np.sin(psi)) ** 2 + (b * np.cos(psi)) ** 2
    )
    return reach


def _minimax_half_length(r: float, b: float, n: int) -> float:
    """Ellipsoid semi-axis ``a`` that minimises the rolling-radius ripple."""
    psi = np.linspace(0.0, math.pi / n, 257)
    a0 = math.sqrt(b * r)

    def ripple(a: float) -> float:
        f = _ellipsoid_reach(r, b, a, psi)
        return float(f.max() - f.min())

    lo, hi = 0.9 * a0, 1.3 * a0
    golden = 0.5 * (math.sqrt(5.0) - 1.0)
    x1, x2 = hi - golden * (hi - lo), lo + golden * (hi - lo)
    f1, f2 = ripple(x1), ripple(x2)
    for _ in range(60):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - golden * (hi - lo)
            f1 = ripple(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + golden * (hi - lo)
            f2 = ripple(x2)
    return 0.5 * (lo + hi)


def rolling_radius(
    design: RollerDesign, *, samples: int = 721
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distance from the axle to the floor as the wheel turns by one roller pitch.

    Parameters
    ----------
    design : RollerDesign
        The rollers.
    samples : int, optional
        Number of wheel angles over one pitch ``2 pi / N``.

    Returns
    -------
    phi : ndarray, shape (samples,)
        Wheel angle, rad, from a roller straight down to the next one.
    radius : ndarray, shape (samples,)
        Rolling radius (the lowest point of the wheel below the axle), m.
    """
    pitch = 2.0 * math.pi / design.n
    phi = np.linspace(0.0, pitch, samples)
    offsets = np.arange(-1, 3) * pitch  # the rollers near the bottom
    reach = design.support(phi[:, None] - offsets[None, :])
    return phi, reach.max(axis=1)
