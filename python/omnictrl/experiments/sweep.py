"""Parameter sweeps: one scenario run at every point of a grid of settings.

A grid axis is a scenario field and the values it takes
(:func:`parse_grid_axis`: ``controller.k1=[0.25, 0.5, 1.0]``); the sweep
runs the cartesian product of its axes on the experiment engine, each point
a :class:`~omnictrl.experiments.engine.Variant` of the base scenario (typed
values, validated like any scenario). A point whose scenario is invalid, or
whose run leaves its bounds or fails, is a row of the table with its
outcome, not an error. The result is data: it writes no file and draws no
figure.

Example
-------
>>> import omnictrl
>>> result = omnictrl.sweep(  # doctest: +SKIP
...     "paper-tight", ["controller.k1=[0.25, 0.5, 1]", "controller.k2=[0.05, 0.1, 0.2]"]
... )
>>> result.table()  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError
from ..format import format_number, format_param
from ..scenario import Scenario, load_scenario, parse_override
from .engine import Executor, Results, Variant, run_variants
from .results import flat_metrics

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["MAX_POINTS", "GridAxis", "SweepResult", "parse_grid_axis", "sweep"]

#: Most grid points one sweep runs.
MAX_POINTS = 10_000


@dataclass(frozen=True)
class GridAxis:
    """One axis of a sweep: a scenario field and the values it takes.

    Attributes
    ----------
    field : str
        Dotted field name, ``"section.key"``.
    values : tuple
        The values, as TOML would give them (numbers, strings, lists); a
        number for a 3-vector field stands for all three components.
    """

    field: str
    values: tuple[Any, ...]

    def value_for(self, value: Any, base: Scenario) -> Any:
        """The typed value the field takes (a number broadcast to a 3-vector field)."""
        section, _, key = self.field.partition(".")
        current = base.to_dict().get(section, {})
        if (
            isinstance(value, int | float)
            and not isinstance(value, bool)
            and isinstance(current, dict)
            and isinstance(current.get(key), list)
            and len(current[key]) == 3
        ):
            return (value, value, value)
        return tuple(value) if isinstance(value, list) else value

    def label(self, value: Any) -> str:
        """A short text for a value (table cells, tick labels)."""
        if isinstance(value, int | float) and not isinstance(value, bool):
            return format_number(value)
        return format_param(value)

    def argument(self) -> str:
        """The axis as it is written on the command line."""
        import tomlkit

        return f"{self.field}={tomlkit.item(list(self.values)).as_string()}"


def parse_grid_axis(text: str) -> GridAxis:
    """Read a grid axis written as ``FIELD=[V1, V2, ...]`` (a TOML array).

    Parameters
    ----------
    text : str
        E.g. ``"controller.k1=[0.25, 0.5, 1.0]"``,
        ``'controller.compensation=["eq7", "off"]'`` or
        ``"controller.b1=[[0.5, 0.5, 0.5], [0.3, 0.3, 0.5]]"``.

    Returns
    -------
    GridAxis

    Raises
    ------
    ConfigError
        With ``field`` ``"grid"`` when the text is not ``FIELD=`` and a
        TOML array of 1..1000 values. Whether each value is allowed is
        checked when the point's scenario is built.

    Examples
    --------
    >>> parse_grid_axis("controller.k1=[0.25, 0.5]")
    GridAxis(field='controller.k1', values=(0.25, 0.5))
    """
    name, sep, _ = text.partition("=")
    section, dot, key = name.strip().partition(".")
    if not sep or not dot or not section.isidentifier() or not key.isidentifier():
        raise ConfigError(
            f"grid {text!r}: expected FIELD=[V1, V2, ...], e.g. controller.k1=[0.25, 0.5, 1]",
            "grid",
        )
    try:
        _, values = parse_override(text)
    except ConfigError:
        values = None
    if not isinstance(values, list) or not 1 <= len(values) <= 1000:
        raise ConfigError(
            f"grid {text!r}: the values must be a TOML array of 1..1000 values, "
            'e.g. [0.25, 0.5, 1] or ["eq7", "off"]',
            "grid",
        )
    return GridAxis(field=name.strip(), values=tuple(values))


def _axes(grid: Sequence[GridAxis | str] | Mapping[str, Sequence[Any]] | str) -> list[GridAxis]:
    """The grid's axes, from axes, ``FIELD=[...]`` texts or a mapping field -> values."""
    if isinstance(grid, str):
        return [parse_grid_axis(grid)]
    if isinstance(grid, Mapping):
        axes = []
        for name, values in grid.items():
            section, dot, key = str(name).partition(".")
            if not dot or not section.isidentifier() or not key.isidentifier():
                raise ConfigError(f"grid {name!r}: expected a field SECTION.KEY", "grid")
            if isinstance(values, str | bytes) or not 1 <= len(values) <= 1000:
                raise ConfigError(f"grid {name}: give a sequence of 1..1000 values", "grid")
            axes.append(GridAxis(field=str(name), values=tuple(values)))
        return axes
    return [parse_grid_axis(a) if isinstance(a, str) else a for a in grid]


def sweep(
    scenario: Scenario | str | Path,
    grid: Sequence[GridAxis | str] | Mapping[str, Sequence[Any]] | str,
    *,
    executor: Executor | None = None,
    overrides: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run a scenario at every point of a grid.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The base scenario (loaded, a built-in name or a file).
    grid : sequence of GridAxis or str, mapping of str to sequence, or str
        The axes, 1 or more, each field at most once; their product has at
        most :data:`MAX_POINTS` points. An axis is a :class:`GridAxis`, a
        ``--grid`` text (``"controller.k1=[0.25, 0.5, 1]"``, see
        :func:`parse_grid_axis`), or an entry ``field -> values`` of a
        mapping (``{"controller.k1": [0.25, 0.5, 1]}``); values are in the
        field's own unit, and a number stands for all three components of
        a 3-vector field.
    executor : Executor, optional
        Where the points run (default: threads on every CPU).
    overrides : sequence of str, optional
        Overrides applied to the base scenario first.
    progress : callable, optional
        ``progress(done, total)`` after each point.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        If the base scenario or the grid is invalid (invalid points are
        recorded, not raised).

    Examples
    --------
    >>> import omnictrl
    >>> result = omnictrl.sweep(
    ...     "paper", {"controller.k1": [0.5, 1.0]}, overrides=["sim.duration=2"]
    ... )
    >>> list(result.table()["controller.k1"]), result.counts()["held"]
    ([0.5, 1.0], 2)
    """
    axes = _axes(grid)
    if not axes:
        raise ConfigError("grid: give at least one grid axis", "grid")
    fields = [axis.field for axis in axes]
    if len(set(fields)) != len(fields):
        raise ConfigError(f"grid: a field is given twice ({', '.join(fields)})", "grid")
    n_points = math.prod(len(axis.values) for axis in axes)
    if n_points > MAX_POINTS:
        raise ConfigError(f"grid: {n_points} points: allowed range: at most {MAX_POINTS}", "grid")
    base = (
        scenario.with_overrides(list(overrides))
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=overrides)
    )
    from .engine import apply_changes

    raw = base.to_dict()
    for axis in axes:  # an unknown field is the user's typo, not an outcome of the sweep
        section, _, key = axis.field.partition(".")
        table = raw.get("plant" if section == "model" and "model" not in raw else section)
        if not isinstance(table, dict) or key not in table:
            # the scenario loader names it, with the nearest valid name
            apply_changes(base, {axis.field: axis.value_for(axis.values[0], base)})
    variants = []
    for index in itertools.product(*(range(len(axis.values)) for axis in axes)):
        values = [axis.values[i] for axis, i in zip(axes, index, strict=True)]
        variants.append(
            Variant(
                label=", ".join(
                    f"{a.field}={a.label(v)}" for a, v in zip(axes, values, strict=True)
                ),
                changes={a.field: a.value_for(v, base) for a, v in zip(axes, values, strict=True)},
                columns={
                    a.field: a.label(v) if isinstance(v, list) else v
                    for a, v in zip(axes, values, strict=True)
                }
                | {f"_index{k}": i for k, i in enumerate(index)},
            )
        )
    results = run_variants(base, variants, executor=executor, progress=progress)
    return SweepResult(axes=tuple(axes), results=results)


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`sweep`.

    Attributes
    ----------
    axes : tuple of GridAxis
        The grid.
    results : Results
        One outcome per point, in grid order (the last axis fastest).
    """

    axes: tuple[GridAxis, ...]
    results: Results

    @property
    def base(self) -> Scenario:
        """The base scenario."""
        return self.results.base

    def counts(self) -> dict[str, int]:
        """Number of points per status."""
        return self.results.counts()

    def index(self, outcome_number: int) -> tuple[int, ...]:
        """The grid index of the ``outcome_number``-th point."""
        columns = self.results.outcomes[outcome_number].variant.columns
        return tuple(int(columns[f"_index{k}"]) for k in range(len(self.axes)))

    def grid_values(
        self, names: Sequence[str]
    ) -> dict[tuple[int, ...], tuple[str, dict[str, float]]]:
        """Grid index -> (status, metric column -> value; NaN where it did not run).

        Parameters
        ----------
        names : sequence of str
            Metric columns (``rms_error_last_x``, ``margin_min``).

        Returns
        -------
        dict
        """
        out = {}
        for k, o in enumerate(self.results.outcomes):
            flat = flat_metrics(o.metrics)
            values = {name: float(flat.get(name, math.nan)) for name in names}
            out[self.index(k)] = (o.status, values)
        return out

    def table(self) -> pd.DataFrame:
        """One row per grid point: the axis values, status, note and every metric.

        Returns
        -------
        pandas.DataFrame
        """
        frame = self.results.table(timing=False)
        return frame.drop(columns=[c for c in frame.columns if c.startswith("_index")])

    def command(self) -> str:
        """The command that runs this sweep again on its resolved scenario."""
        grid = " ".join(f"--grid '{a.argument()}'" for a in self.axes)
        return f"omnictrl sweep scenario.toml {grid} --out DIR"

    def definition(self) -> dict[str, Any]:
        """What defines the sweep (``sweep.json``): enough to run it again."""
        from .._version import __version__

        return {
            "omnictrl_version": __version__,
            "scenario": self.base.name,
            "grid": {a.field: list(a.values) for a in self.axes},
            "counts": self.counts(),
            "command": self.command(),
        }
