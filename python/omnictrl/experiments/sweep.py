"""Parameter sweeps: one scenario run at every point of a grid of settings.

A grid axis is a scenario field and the values it takes
(:func:`parse_grid_axis`: ``controller.k1=[0.25, 0.5, 1.0]``); the sweep
runs the cartesian product of its axes, each point the base scenario with
one ``--set`` override per axis, validated like any scenario. A point whose
scenario is invalid, or whose run leaves its constraint set or fails, is a
row of the table with its outcome, not an error.

Example
-------
>>> from omnictrl.sweep import parse_grid_axis, sweep
>>> result = sweep(  # doctest: +SKIP
...     "paper-tight",
...     grid=[parse_grid_axis("controller.k1=[0.25, 0.5, 1]"),
...           parse_grid_axis("controller.k2=[0.05, 0.1, 0.2]")],
... )
>>> result.table()  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomllib

from ..errors import ConfigError
from ..output.files import add_output_arguments, check_out_dir, write_atomically, write_json
from ..output.report import markdown_page
from ..scenario import Scenario, load_scenario
from .montecarlo import STATUSES, _fmt, _nominal_table, evaluate

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "MAX_POINTS",
    "GridAxis",
    "SweepResult",
    "add_sweep_arguments",
    "main_sweep",
    "parse_grid_axis",
    "sweep",
]

#: Most grid points one sweep runs.
MAX_POINTS = 10_000

#: Metrics shown in the table and the figures, with their labels.
_SHOWN: dict[str, str] = {
    "rms_error_last_x": "RMS error x, last window (m)",
    "rms_error_last_y": "RMS error y, last window (m)",
    "rms_error_last_theta": "RMS error θ, last window (rad)",
    "margin_min": "smallest barrier margin",
    "sat_fraction": "time saturated (fraction)",
    "control_energy": "control energy (N²m²s)",
}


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

    def overrides(self, value: Any, base: Scenario) -> str:
        """The ``--set`` override that gives the field ``value`` in ``base``."""
        section, _, key = self.field.partition(".")
        current = base.to_dict().get(section, {})
        if (
            isinstance(value, (int, float))
            and not isinstance(value, bool)
            and isinstance(current, Mapping)
            and isinstance(current.get(key), list)
            and len(current[key]) == 3
        ):
            value = [value, value, value]
        return f"{self.field}={_toml_value(value)}"

    def label(self, value: Any) -> str:
        """A short text for a value (table cells, tick labels)."""
        if isinstance(value, list):
            return (
                "["
                + ", ".join(_fmt(v) if isinstance(v, (int, float)) else str(v) for v in value)
                + "]"
            )
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return _fmt(value)
        return str(value)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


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
        With ``field`` ``"--grid"`` when the text is not ``FIELD=`` and a
        TOML array of 1..1000 values. Whether each value is allowed is
        checked when the point's scenario is built.

    Examples
    --------
    >>> parse_grid_axis("controller.k1=[0.25, 0.5]")
    GridAxis(field='controller.k1', values=(0.25, 0.5))
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    section, dot, key = name.partition(".")
    if not sep or not dot or not section.isidentifier() or not key.isidentifier():
        raise ConfigError(
            f"--grid {text!r}: expected FIELD=[V1, V2, ...], e.g. controller.k1=[0.25, 0.5, 1]",
            "--grid",
        )
    try:
        values = tomllib.loads(f"v = {rest.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        values = None
    if not isinstance(values, list) or not 1 <= len(values) <= 1000:
        raise ConfigError(
            f"--grid {text!r}: the values must be a TOML array of 1..1000 values, "
            'e.g. [0.25, 0.5, 1] or ["eq7", "off"]',
            "--grid",
        )
    return GridAxis(field=name, values=tuple(values))


@dataclass(frozen=True)
class _Point:
    index: tuple[int, ...]
    values: tuple[Any, ...]
    status: str
    metrics: dict[str, float]
    message: str


def sweep(
    scenario: Scenario | str | Path,
    *,
    grid: Sequence[GridAxis],
    workers: int | None = None,
    overrides: Sequence[str] = (),
) -> SweepResult:
    """Run a scenario at every point of a grid.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The base scenario (loaded, a built-in name or a file).
    grid : sequence of GridAxis
        The axes, 1 or more, each field at most once; their product has at
        most :data:`MAX_POINTS` points.
    workers : int or None
        Threads running points at once; ``None``: the number of CPUs.
    overrides : sequence of str
        Overrides applied to the base scenario first.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        If the base scenario or the grid is invalid (invalid points are
        recorded, not raised).
    """
    if not grid:
        raise ConfigError("--grid: give at least one grid axis", "--grid")
    fields = [axis.field for axis in grid]
    if len(set(fields)) != len(fields):
        raise ConfigError(f"--grid: a field is given twice ({', '.join(fields)})", "--grid")
    n_points = math.prod(len(axis.values) for axis in grid)
    if n_points > MAX_POINTS:
        raise ConfigError(
            f"--grid: {n_points} points: allowed range: at most {MAX_POINTS}", "--grid"
        )
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"--workers {workers!r}: allowed range: >= 1", "--workers")
    base = (
        scenario.with_overrides(list(overrides))
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=overrides)
    )
    raw = base.to_dict()
    for axis in grid:  # an unknown field is the user's typo, not an outcome of the sweep
        section, _, key = axis.field.partition(".")
        table = _nominal_table(raw, section)
        if not isinstance(table, Mapping) or key not in table:
            # the scenario loader names it, with the nearest valid name
            base.with_overrides([axis.overrides(axis.values[0], base)])

    def one(index: tuple[int, ...]) -> _Point:
        values = tuple(axis.values[i] for axis, i in zip(grid, index, strict=True))
        sets = [axis.overrides(v, base) for axis, v in zip(grid, values, strict=True)]
        try:
            point = base.with_overrides(sets)
        except ConfigError as exc:
            return _Point(index, values, "invalid", {}, f"{exc.field}: {exc.message}")
        status, metrics, _, message = evaluate(point)
        return _Point(index, values, status, metrics, message)

    indices = list(itertools.product(*(range(len(axis.values)) for axis in grid)))
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        points = tuple(pool.map(one, indices))
    return SweepResult(base=base, axes=tuple(grid), points=points)


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`sweep`.

    Attributes
    ----------
    base : Scenario
        The base scenario.
    axes : tuple of GridAxis
        The grid.
    """

    base: Scenario
    axes: tuple[GridAxis, ...]
    points: tuple[_Point, ...] = field(repr=False)

    def counts(self) -> dict[str, int]:
        """Number of points per outcome (every key of ``study.STATUSES``)."""
        counts = dict.fromkeys(STATUSES, 0)
        for p in self.points:
            counts[p.status] += 1
        return counts

    def table(self) -> pd.DataFrame:
        """One row per grid point.

        Returns
        -------
        pandas.DataFrame, shape (points, n_columns)
            One column per axis (its field name; the value as given), then
            ``status``, ``message`` and the kept metrics of ``omnictrl.study``
            (NaN where a point did not run).
        """
        import pandas as pd

        metric_cols = list(dict.fromkeys(k for p in self.points for k in p.metrics))
        rows = []
        for p in self.points:
            row: dict[str, Any] = {
                axis.field: (axis.label(v) if isinstance(v, list) else v)
                for axis, v in zip(self.axes, p.values, strict=True)
            }
            row |= {"status": p.status, "message": p.message}
            row |= {k: p.metrics.get(k, math.nan) for k in metric_cols}
            rows.append(row)
        return pd.DataFrame(
            rows, columns=[a.field for a in self.axes] + ["status", "message", *metric_cols]
        )

    def to_markdown(self) -> str:
        """The grid, the outcome counts and one table row per point, as Markdown."""
        head = [a.field for a in self.axes] + ["status", *_SHOWN]
        lines = [
            f"# Sweep of “{self.base.name}”",
            "",
            f"{len(self.points)} points over "
            + " × ".join(f"`{a.field}` ({len(a.values)})" for a in self.axes)
            + "; outcomes: "
            + ", ".join(f"{k} {v}" for k, v in self.counts().items()),
            "",
            "| " + " | ".join(head) + " |",
            "|" + "---|" * len(head),
        ]
        for p in self.points:
            cells = [a.label(v) for a, v in zip(self.axes, p.values, strict=True)]
            cells.append(p.status)
            cells += [_fmt(p.metrics.get(k, math.nan)) for k in _SHOWN]
            lines.append("| " + " | ".join(cells) + " |")
        notes = [p for p in self.points if p.message]
        if notes:
            lines += ["", "Notes:", ""]
            lines += [
                "- "
                + ", ".join(
                    f"{a.field} = {a.label(v)}" for a, v in zip(self.axes, p.values, strict=True)
                )
                + f" ({p.status}): {p.message}"
                for p in notes[:50]
            ]
        return "\n".join(lines) + "\n"

    def plot(self) -> Figure:
        """The shown metrics over the grid.

        One axis: each metric against the axis values. Two or more: a heat
        map per metric over the first two axes (the others at their first
        value). Points that did not run are blank; points that left the
        constraint set are marked with a cross.
        """
        from matplotlib.figure import Figure

        names = list(_SHOWN)
        fig = Figure(figsize=(12.0, 6.5), layout="constrained")
        axes = fig.subplots(2, 3).ravel()
        first = self.axes[0]
        by_index = {p.index: p for p in self.points}
        if len(self.axes) == 1:
            numeric = all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in first.values
            )
            x = np.array(first.values, dtype=float) if numeric else np.arange(len(first.values))
            for ax, name in zip(axes, names, strict=True):
                y = np.array([by_index[(i,)].metrics.get(name, math.nan) for i in range(len(x))])
                ax.plot(x, y, "o-")
                bad = [i for i in range(len(x)) if by_index[(i,)].status != "held"]
                ax.plot(x[bad], y[bad], "rx", ms=9, label="not held" if bad else None)
                ax.set_title(_SHOWN[name], fontsize=9)
                ax.set_xlabel(first.field)
                if not numeric:
                    ax.set_xticks(x, [first.label(v) for v in first.values], rotation=30)
                ax.grid(alpha=0.3)
            return fig
        second = self.axes[1]
        rest = (0,) * (len(self.axes) - 2)
        for ax, name in zip(axes, names, strict=True):
            z = np.full((len(second.values), len(first.values)), math.nan)
            for i in range(len(first.values)):
                for j in range(len(second.values)):
                    p = by_index[(i, j, *rest)]
                    z[j, i] = p.metrics.get(name, math.nan)
                    if p.status == "violated":
                        ax.plot(i, j, "wx", ms=10, mew=2)
            image = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            fig.colorbar(image, ax=ax, shrink=0.8)
            ax.set_xticks(
                range(len(first.values)), [first.label(v) for v in first.values], rotation=30
            )
            ax.set_yticks(range(len(second.values)), [second.label(v) for v in second.values])
            ax.set_xlabel(first.field)
            ax.set_ylabel(second.field)
            ax.set_title(_SHOWN[name], fontsize=9)
        return fig

    def write(self, out: Path) -> None:
        """Write ``sweep.csv``, ``sweep.md``, ``sweep.json``, ``scenario.toml``,
        ``sweep.png`` and ``report.html`` into ``out`` (atomically).

        Parameters
        ----------
        out : Path
            Destination directory (replaced if it exists).
        """
        from .. import __version__

        def write(tmp: Path) -> None:
            self.table().to_csv(tmp / "sweep.csv", index=False)
            markdown = self.to_markdown()
            (tmp / "sweep.md").write_text(markdown, encoding="utf-8")
            grid = " ".join(f"--grid '{a.field}={_toml_value(list(a.values))}'" for a in self.axes)
            write_json(
                tmp / "sweep.json",
                {
                    "omnictrl_version": __version__,
                    "scenario": self.base.name,
                    "grid": {a.field: list(a.values) for a in self.axes},
                    "counts": self.counts(),
                    "command": f"omnictrl sweep scenario.toml {grid} --out DIR",
                },
            )
            (tmp / "scenario.toml").write_text(self.base.to_toml(), encoding="utf-8")
            self.plot().savefig(tmp / "sweep.png", dpi=110)
            page = markdown_page(
                f"omnictrl sweep — {self.base.name}",
                markdown,
                {"sweep": tmp / "sweep.png"},
                footer=f"omnictrl sweep scenario.toml {grid} --out DIR",
            )
            (tmp / "report.html").write_text(page, encoding="utf-8")

        write_atomically(out, write)


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``sweep`` subcommand's options (besides NAME_OR_FILE and --set).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        required=True,
        metavar="FIELD=[V1,V2,...]",
        help=(
            "a grid axis: a field and a TOML array of its values, e.g. "
            'controller.k1=[0.25,0.5,1] or \'controller.compensation=["eq7","off"]\'; '
            "repeatable (the sweep runs every combination)"
        ),
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel runs (default: number of CPUs)"
    )
    add_output_arguments(parser)


def main_sweep(args: argparse.Namespace) -> int:
    """Run ``omnictrl sweep``; ConfigError propagates (exit status 2).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (see :func:`add_sweep_arguments`).

    Returns
    -------
    int
        0 on success, 1 when the output directory cannot be written.
    """
    grid = [parse_grid_axis(text) for text in args.grid]
    problem = check_out_dir(args.out, force=args.force)
    if problem is not None:
        print(f"omnictrl: error: {problem}", file=sys.stderr)
        return 1
    os.environ.setdefault("MPLBACKEND", "Agg")
    result = sweep(args.scenario, grid=grid, workers=args.workers, overrides=args.overrides)
    result.write(args.out)
    print(
        f"{len(result.points)} points of {result.base.name}: "
        + ", ".join(f"{k} {v}" for k, v in result.counts().items())
    )
    print(f"written: {args.out}")
    return 0
