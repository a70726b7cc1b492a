"""Random perturbations of scenario fields, as ``--vary`` writes them.

A :class:`Variation` names a numeric field (a number or a 3-vector), a
distribution (uniform ``± spread`` or normal with standard deviation
``spread``) and a spread in the field's unit or as a fraction of its
nominal value; :func:`parse_variation` reads ``FIELD=[DIST:]SPREAD``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError

__all__ = ["Variation", "parse_variation"]

_SPREAD = re.compile(r"^(?:(uniform|normal):)?\s*(.+?)\s*$")


@dataclass(frozen=True)
class Variation:
    """A random perturbation of one numeric scenario field.

    Attributes
    ----------
    field : str
        Dotted field name, ``"section.key"``, of a number or a 3-vector
        (e.g. ``"plant.m"``, ``"initial.q"``, ``"controller.k1"``).
    dist : {"uniform", "normal"}
        ``uniform``: the value moves by up to ``± spread``; ``normal``: by a
        normal draw of standard deviation ``spread``.
    spread : tuple of float
        One spread per component (a single value for a scalar field), in
        the field's unit, or as a fraction of the nominal value when
        ``relative``; >= 0 and finite.
    relative : bool
        Whether ``spread`` is a fraction of the nominal value.
    """

    field: str
    dist: Literal["uniform", "normal"] = "uniform"
    spread: tuple[float, ...] = (0.0,)
    relative: bool = False

    def describe(self) -> str:
        """The variation in the syntax :func:`parse_variation` reads."""
        if self.relative:
            parts = [f"{100.0 * s:g}%" for s in self.spread]
        else:
            parts = [f"{s:g}" for s in self.spread]
        text = parts[0] if len(parts) == 1 else "[" + ",".join(parts) + "]"
        return f"{self.field}={self.dist}:{text}"

    def perturb(self, nominal: float | Sequence[float], rng: np.random.Generator) -> Any:
        """A perturbed value of the field.

        Parameters
        ----------
        nominal : float or sequence of float
            The field's value in the base scenario (length 3 for a vector).
        rng : numpy.random.Generator
            Where the draws come from (one per component, in order).

        Returns
        -------
        float or list of float
            Same shape as ``nominal``.
        """
        values = np.atleast_1d(np.asarray(nominal, dtype=np.float64))
        out = self.apply(nominal, self.draw(values.size, rng)[np.newaxis])[0]
        if np.ndim(nominal) == 0:
            return float(out[0])
        return [float(v) for v in out]

    def draw(self, size: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """The unit draws of one perturbation: ``size`` of them, in order.

        Parameters
        ----------
        size : int
            Components of the field (1 or 3).
        rng : numpy.random.Generator
            Where the draws come from.

        Returns
        -------
        ndarray, shape (size,)
            Uniform in [-1, 1) or standard normal.
        """
        if self.dist == "uniform":
            return rng.uniform(-1.0, 1.0, size=size)
        return rng.standard_normal(size=size)

    def apply(
        self, nominal: float | Sequence[float], units: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The perturbed values of many samples from their unit draws (:meth:`draw`).

        Parameters
        ----------
        nominal : float or sequence of float
            The field's value in the base scenario (length 3 for a vector).
        units : ndarray, shape (n, size)
            One row of unit draws per sample.

        Returns
        -------
        ndarray, shape (n, size)
            ``nominal + scale * units``, ``scale`` the spread (times
            ``|nominal|`` when relative), in the field's unit.
        """
        values = np.atleast_1d(np.asarray(nominal, dtype=np.float64))
        spread = np.broadcast_to(np.asarray(self.spread, dtype=np.float64), values.shape)
        scale = spread * np.abs(values) if self.relative else spread
        return values + scale * units


def parse_variation(text: str) -> Variation:
    """Read a variation written as ``FIELD=[DIST:]SPREAD``.

    ``SPREAD`` is a number in the field's unit, a percentage of the nominal
    value (``30%``), or a bracketed list of either, one per component.
    ``DIST`` is ``uniform`` (the default: ``± SPREAD``) or ``normal``
    (standard deviation ``SPREAD``).

    Parameters
    ----------
    text : str
        E.g. ``"plant.m=30%"``, ``"plant.Iv=normal:10%"``,
        ``"initial.q=[0.05,0.05,0.1]"``.

    Returns
    -------
    Variation

    Raises
    ------
    ConfigError
        With ``field`` ``"variation"`` when the text is malformed. Whether the
        field exists is checked against a scenario by :func:`monte_carlo`.

    Examples
    --------
    >>> parse_variation("plant.m=30%")
    Variation(field='plant.m', dist='uniform', spread=(0.3,), relative=True)
    >>> parse_variation("initial.q=normal:[0.01,0.01,0.02]").spread
    (0.01, 0.01, 0.02)
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*", name):
        raise ConfigError(
            f"variation {text!r}: expected FIELD=[uniform:|normal:]SPREAD, "
            "e.g. plant.m=30% or initial.q=normal:[0.01,0.01,0.02]",
            "variation",
        )
    match = _SPREAD.match(rest)
    dist = (match.group(1) if match else None) or "uniform"
    body = match.group(2) if match else ""
    items = body[1:-1].split(",") if body.startswith("[") and body.endswith("]") else [body]
    items = [item.strip() for item in items]
    percent = [item.endswith("%") for item in items]
    if len(set(percent)) != 1 or len(items) not in (1, 3):
        raise ConfigError(
            f"variation {text!r}: the spread is one number or a list of 3, "
            "all in the field's unit or all in % of the nominal value",
            "variation",
        )
    try:
        numbers = [float(item.rstrip("%")) for item in items]
    except ValueError:
        raise ConfigError(
            f"variation {text!r}: spread {body!r} is not a number (allowed: >= 0 and finite, "
            "optionally with %)",
            "variation",
        ) from None
    if not all(math.isfinite(v) and v >= 0.0 for v in numbers):
        raise ConfigError(
            f"variation {text!r}: spread {body!r}: allowed range: >= 0 and finite", "variation"
        )
    relative = percent[0]
    spread = tuple(v / 100.0 for v in numbers) if relative else tuple(numbers)
    return Variation(field=name, dist=dist, spread=spread, relative=relative)  # type: ignore[arg-type]
