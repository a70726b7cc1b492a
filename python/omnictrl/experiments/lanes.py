"""Runs of a study that differ from its base in a few numbers: one config, per-run values.

A Monte Carlo study's samples differ from its nominal scenario only in the
drawn values of a few fields (``plant.m``, ``initial.q``, ``sim.seed``).
Rather than build and validate a :class:`~omnictrl.Scenario` per sample, the
engine validates the base once, checks each varied field's values as an
array against the schema's own constraints of that field
(:func:`omnictrl.scenario.messages.specs`), and hands the core the base's
configuration with the per-run values (``omnictrl._core.simulate_batch_overrides``),
which builds each run and checks it as it checks any configuration (a mass
> 0, an invertible input matrix, an initial error inside the barrier's
bounds).

The array check and the core only choose which runs need no scenario of
their own: a run that either refuses goes the way of any other change
(:meth:`~omnictrl.Scenario.with_values`), whose error is the run's note,
word for word. So the outcomes are those of the per-scenario path, bit for
bit.

A field can go per run (:data:`LANE_FIELDS`) when no rule of the schema
ties it to another field (its section has no cross-field validator) and
the core checks the rules between it and the rest when it builds a run;
and when setting it changes nothing but its own values in the core's
configuration (found once per study by setting it in a copy of the base
and comparing the two configurations).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._native import convert_error, core_error_type, load_core
from ..errors import ConfigError
from ..scenario import Scenario
from ..scenario.faults import check_rigid_body
from ..scenario.fields import FieldSpec
from ..scenario.messages import SECTIONS, specs
from ..scenario.sections import InitialState, SimSettings

__all__ = ["LANE_FIELDS", "LaneField", "LanePlan", "LaneRuns", "plan_lanes"]

FloatArray = NDArray[np.float64]

#: Section -> the keys whose values can go to the core per run (``None``: every
#: key). ``[initial]`` goes per run only under the paper's law with the barrier
#: Lyapunov function, whose controller checks the initial errors when it is built.
LANE_FIELDS: dict[str, tuple[str, ...] | None] = {
    "plant": None,
    "model": None,
    "initial": ("q", "V", "beta1", "beta2"),
    "sim": ("seed",),
}

_MODELS: dict[str, type[Any]] = {"initial": InitialState, "sim": SimSettings}

#: Largest integer the core takes per run (an unsigned 64-bit integer).
_MAX_U64 = 2**64 - 1


@dataclass(frozen=True)
class LaneField:
    """A field whose values go to the core per run.

    Attributes
    ----------
    field : str
        Dotted name, ``"plant.m"``.
    spec : FieldSpec
        What the schema says of it (kind, range).
    nominal : float, int or tuple of float
        Its value in the base scenario.
    paths : tuple of tuple of str
        Where its value sits in the core's configuration (``("plant", "m")``;
        ``sim.seed``: each noise's ``seed``); empty when it sits nowhere.
    """

    field: str
    spec: FieldSpec
    nominal: Any
    paths: tuple[tuple[str, ...], ...]

    def takes(self, value: Any) -> bool:
        """Whether ``value`` has the form of the field's values (a float, an integer, a vector)."""
        if isinstance(self.nominal, tuple):
            return (
                isinstance(value, tuple | list)
                and len(value) == len(self.nominal)
                and all(type(v) is float for v in value)
            )
        if isinstance(self.nominal, int):
            return type(value) is int and 0 <= value <= _MAX_U64
        return type(value) is float

    def array(self, values: Sequence[Any]) -> NDArray[Any]:
        """Values of :meth:`takes` as an array: shape (n,) or (n, k); integers as uint64."""
        if isinstance(self.nominal, int):
            return np.array(values, dtype=np.uint64)
        return np.array(values, dtype=np.float64)

    def allowed(self, array: NDArray[Any]) -> NDArray[np.bool_]:
        """Which values the field's constraints in the schema allow, shape (n,).

        A value out of the range (``spec.lo``, ``spec.hi``, with their
        inclusiveness) or not finite is flagged; its run then goes through
        the scenario, whose error says why.
        """
        if len(array) == 0:
            return np.ones(0, dtype=np.bool_)
        ok = np.ones(array.shape, dtype=np.bool_)
        if array.dtype.kind == "f":
            ok &= np.isfinite(array)
        spec = self.spec
        if spec.lo is not None:
            ok &= (array >= spec.lo) if spec.lo_inclusive else (array > spec.lo)
        if spec.hi is not None:
            ok &= (array <= spec.hi) if spec.hi_inclusive else (array < spec.hi)
        return ok.reshape(len(array), -1).all(axis=1)


@dataclass(frozen=True)
class LaneRuns:
    """What :meth:`LanePlan.run` gives, one entry per run.

    Attributes
    ----------
    metrics : list of dict or None
        Each run's metrics (``None``: not run, the schema or the core refused it).
    envelope : ndarray, shape (n, m, 3), or None
        ``|q - q_r|`` on the time grid, NaN where a run did not run.
    wall_s : float
        Wall time of the core's call, s.
    ran : int
        Runs that ran.
    """

    metrics: list[dict[str, Any] | None]
    envelope: FloatArray | None
    wall_s: float
    ran: int


@dataclass(frozen=True)
class LanePlan:
    """A base's core configuration and the fields its runs may change per run.

    Attributes
    ----------
    config : dict
        ``base.to_config()``, validated once with the base.
    fields : Mapping of str to LaneField
        The fields that go per run, by dotted name.
    """

    config: dict[str, Any]
    fields: Mapping[str, LaneField]

    def takes(self, changes: Mapping[str, Any]) -> bool:
        """Whether a variant's changes are all per-run values of :attr:`fields`."""
        fields = self.fields
        return all(k in fields and fields[k].takes(v) for k, v in changes.items())

    def run(
        self,
        changes: Sequence[Mapping[str, Any]],
        *,
        rms_window: float,
        t_grid: FloatArray | None,
    ) -> LaneRuns:
        """Run the base with each entry of ``changes`` (each :meth:`takes`), without logs.

        Parameters
        ----------
        changes : sequence of Mapping
            One variant's changes per run.
        rms_window : float
            Trailing window of ``rms_error_last``, s.
        t_grid : ndarray, shape (m,), optional
            Finite, non-decreasing times, s, of the error envelope.

        Returns
        -------
        LaneRuns
            The metrics of the runs that ran (those the schema's constraints
            and the core allow), in the order given.

        Raises
        ------
        ConfigError
            If the core refuses the base configuration or its arguments.
        """
        n = len(changes)
        columns: list[tuple[LaneField, NDArray[Any]]] = []
        ok = np.ones(n, dtype=np.bool_)
        for name, lane in self.fields.items():
            if not lane.paths:
                continue
            array = lane.array([c.get(name, lane.nominal) for c in changes])
            ok &= lane.allowed(array)
            columns.append((lane, array))
        # Runs of the same values are the same run (the core is deterministic): run one.
        per_column = [[row.tobytes() for row in a.reshape(n, -1)] for _, a in columns]
        keys = (
            [b"".join(parts) for parts in zip(*per_column, strict=True)]
            if per_column
            else [b""] * n
        )
        first: dict[bytes, int] = {}  # values -> their run among those the core makes
        unique: list[int] = []
        for i in np.flatnonzero(ok).tolist():
            if keys[i] not in first:
                first[keys[i]] = len(unique)
                unique.append(i)
        rows = np.array(unique, dtype=np.intp)
        overrides = [
            (list(path), np.ascontiguousarray(array[rows]))
            for lane, array in columns
            for path in lane.paths
        ]
        grid = None if t_grid is None else np.ascontiguousarray(t_grid, dtype=np.float64)
        core = load_core()
        assert core is not None  # a plan is made only with the core
        start = time.perf_counter()
        try:
            metrics, envelope, _, refused = core.simulate_batch_overrides(
                self.config, len(rows), overrides, rms_window=rms_window, t_grid=grid
            )
        except core_error_type(core) as exc:
            raise convert_error(exc) from None
        wall = time.perf_counter() - start
        out: list[dict[str, Any] | None] = [None] * n
        env = None if grid is None else np.full((n, grid.size, 3), math.nan)
        ran = 0
        for i in np.flatnonzero(ok).tolist():
            j = first[keys[i]]
            if refused[j] is None:
                out[i] = metrics[j] if unique[j] == i else _copy(metrics[j])
                ran += 1
                if env is not None:
                    env[i] = envelope[j]
        return LaneRuns(metrics=out, envelope=env, wall_s=wall, ran=ran)


def _copy(metrics: dict[str, Any]) -> dict[str, Any]:
    """A metrics dict of its own (its lists copied)."""
    return {k: list(v) if isinstance(v, list) else v for k, v in metrics.items()}


def _config_value(value: Any) -> Any:
    """A scenario value in the form of the core's configuration (vectors as lists)."""
    return list(value) if isinstance(value, tuple) else value


def _probes(value: Any) -> list[Any]:
    """Two values next to ``value`` (above, below), of its type, each component changed."""
    if isinstance(value, tuple):
        return [tuple(float(np.nextafter(v, d)) for v in value) for d in (math.inf, -math.inf)]
    if isinstance(value, bool):
        return []
    if isinstance(value, int):
        return [value + 1, value - 1]
    return [float(np.nextafter(value, d)) for d in (math.inf, -math.inf)]


def _changes(a: Any, b: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    """Where the configuration ``b`` differs from ``a``: (keys, value in ``b``)."""
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        return [c for k in a for c in _changes(a[k], b[k], (*path, k))]
    return [] if type(a) is type(b) and a == b else [(path, b)]


def _paths(
    base: Scenario, config: dict[str, Any], field: str
) -> tuple[tuple[str, ...], ...] | None:
    """Where ``field``'s value sits in the core's configuration; ``None``: not alone."""
    section, _, key = field.partition(".")
    nominal = getattr(getattr(base, section), key)
    for probe in _probes(nominal):
        try:
            other = base.with_values({field: probe}).to_config()
        except ConfigError:
            continue
        found = _changes(config, other)
        want = _config_value(probe)
        if all(path and type(v) is type(want) and v == want for path, v in found):
            return tuple(path for path, _ in found)
        return None
    return None


def _eligible(base: Scenario, field: str) -> bool:
    """Whether ``field`` is of :data:`LANE_FIELDS` for this base."""
    section, _, key = field.partition(".")
    if section not in LANE_FIELDS or getattr(base, section, None) is None:
        return False
    keys = LANE_FIELDS[section]
    if keys is not None and key not in keys:
        return False
    if section == "initial":
        c = base.controller
        return c.law == "blf-dsc" and c.lyapunov == "barrier"
    return True


def plan_lanes(base: Scenario, fields: Iterable[str]) -> LanePlan | None:
    """The plan of runs of ``base`` that change ``fields`` (those that can go per run).

    Parameters
    ----------
    base : Scenario
        A validated scenario.
    fields : iterable of str
        The dotted fields the runs change.

    Returns
    -------
    LanePlan or None
        ``None`` without the native core, or for a base the core's batch
        does not take as a whole (a slip fault: it checks that per scenario).
    """
    if load_core() is None:
        return None
    try:
        check_rigid_body(base.faults)
    except ConfigError:
        return None
    config = base.to_config()
    lanes: dict[str, LaneField] = {}
    for field in dict.fromkeys(fields):
        if not _eligible(base, field):
            continue
        paths = _paths(base, config, field)
        if paths is None:
            continue
        section, _, key = field.partition(".")
        model = _MODELS.get(section) or SECTIONS[section][0][0]
        nominal = getattr(getattr(base, section), key)
        lanes[field] = LaneField(field, specs(model)[key], nominal, paths)
    return LanePlan(config=config, fields=lanes)
