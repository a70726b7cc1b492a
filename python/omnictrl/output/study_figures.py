"""Figures of the studies: sweep heat maps, Monte Carlo envelopes, histograms, scatter."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "plot_envelope",
    "plot_fault_heatmaps",
    "plot_histograms",
    "plot_scatter",
    "plot_sweep",
]

_AXES = ("x", "y", "theta")


class GridAxisLike(Protocol):
    """An axis of a sweep: a field and its values."""

    field: str
    values: tuple[Any, ...]

    def label(self, value: Any) -> str:
        """A short text for a value."""
        ...


class SweepLike(Protocol):
    """What :func:`plot_sweep` reads of a sweep."""

    axes: tuple[GridAxisLike, ...]

    def grid_values(
        self, names: Sequence[str]
    ) -> dict[tuple[int, ...], tuple[str, dict[str, float]]]:
        """Grid index -> (status, metric name -> value) of every point."""
        ...


class StudyLike(Protocol):
    """What the Monte Carlo figures read of a study."""

    t: NDArray[np.float64]
    n: int

    @property
    def base(self) -> Any:
        """The nominal scenario."""
        ...

    def envelope(self) -> NDArray[np.float64]:
        """Percentiles (5, 50, 95) of |q - q_r| over time, shape (3, m, 3)."""
        ...

    def samples(self) -> pd.DataFrame:
        """One row per sample."""
        ...

    def drawn_columns(self) -> list[str]:
        """Names of the drawn values."""
        ...


def plot_sweep(result: SweepLike, shown: Mapping[str, str]) -> Figure:
    """The shown metrics over the grid of a sweep.

    One axis: each metric against the axis values. Two or more: a heat map
    per metric over the first two axes (the others at their first value).
    Points that did not run are blank; points that did not hold are marked
    with a cross.

    Parameters
    ----------
    result : SweepResult
        The sweep.
    shown : Mapping of str to str
        Metric column -> title, six of them.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    names = list(shown)
    fig = Figure(figsize=(12.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    first = result.axes[0]
    grid = result.grid_values(names)

    def value(index: tuple[int, ...], name: str) -> float:
        return grid[index][1][name]

    def status(index: tuple[int, ...]) -> str:
        return grid[index][0]

    if len(result.axes) == 1:
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in first.values)
        x = np.array(first.values, dtype=float) if numeric else np.arange(len(first.values))
        for ax, name in zip(axes, names, strict=True):
            y = np.array([value((i,), name) for i in range(len(x))])
            ax.plot(x, y, "o-")
            bad = [i for i in range(len(x)) if status((i,)) != "held"]
            ax.plot(x[bad], y[bad], "rx", ms=9, label="not held" if bad else None)
            ax.set_title(shown[name], fontsize=9)
            ax.set_xlabel(first.field)
            if not numeric:
                ax.set_xticks(x, [first.label(v) for v in first.values], rotation=30)
            ax.grid(alpha=0.3)
        return fig
    second = result.axes[1]
    rest = (0,) * (len(result.axes) - 2)
    for ax, name in zip(axes, names, strict=True):
        z = np.full((len(second.values), len(first.values)), math.nan)
        for i in range(len(first.values)):
            for j in range(len(second.values)):
                z[j, i] = value((i, j, *rest), name)
                if status((i, j, *rest)) not in ("held", "invalid"):
                    ax.plot(i, j, "wx", ms=10, mew=2)
        image = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        fig.colorbar(image, ax=ax, shrink=0.8)
        ax.set_xticks(range(len(first.values)), [first.label(v) for v in first.values], rotation=30)
        ax.set_yticks(range(len(second.values)), [second.label(v) for v in second.values])
        ax.set_xlabel(first.field)
        ax.set_ylabel(second.field)
        ax.set_title(shown[name], fontsize=9)
    return fig


def plot_envelope(study: StudyLike) -> Figure:
    """``|q - q_r|`` per axis over time: median and 5–95 % band, with the bound b1.

    Parameters
    ----------
    study : StudyLike
        A Monte Carlo study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    env = study.envelope()
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    units = ("m", "m", "rad")
    for i, ax in enumerate(axes):
        ax.fill_between(study.t, env[0, :, i], env[2, :, i], alpha=0.3, label="5–95 %")
        ax.plot(study.t, env[1, :, i], lw=1.2, label="median")
        ax.axhline(study.base.controller.b1[i], color="r", ls="--", lw=1, label="b1")
        ax.set_ylabel(f"|{_AXES[i]} − {_AXES[i]}_r| ({units[i]})")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"True tracking error over {study.n} samples of “{study.base.name}”")
    return fig


def _ran(study: StudyLike) -> Any:
    frame = study.samples()
    return frame[frame["status"].isin(["held", "bounds exceeded", "violated"])]


def plot_histograms(study: StudyLike) -> Figure:
    """Histograms of the RMS error over the last window and of the smallest margin.

    Parameters
    ----------
    study : StudyLike
        A Monte Carlo study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    ran = _ran(study)
    fig = Figure(figsize=(10.0, 3.2), layout="constrained")
    axes = fig.subplots(1, 4)
    for i, axis in enumerate(_AXES):
        axes[i].hist(ran[f"rms_error_last_{axis}"].dropna(), bins=20)
        axes[i].set_xlabel(f"RMS error {axis} ({'rad' if axis == 'theta' else 'm'})")
    axes[3].hist(ran["margin_min"].dropna(), bins=20, color="C2")
    axes[3].axvline(0.0, color="r", ls="--", lw=1)
    axes[3].set_xlabel("smallest barrier margin")
    axes[0].set_ylabel("samples")
    return fig


def plot_scatter(study: StudyLike) -> Figure:
    """Each drawn value against the RMS error of the last window, coloured by outcome.

    Parameters
    ----------
    study : StudyLike
        A Monte Carlo study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    frame = study.samples()
    drawn = [c for c in study.drawn_columns() if c != "sim.seed"][:6]
    fig = Figure(figsize=(3.2 * max(1, len(drawn)), 3.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(drawn))))
    worst = frame[["rms_error_last_x", "rms_error_last_y"]].max(axis=1)
    held = frame["status"] == "held"
    for ax, column in zip(axes, drawn, strict=False):
        ax.scatter(frame.loc[held, column], worst[held], s=10, label="held")
        ax.scatter(frame.loc[~held, column], worst[~held], s=10, c="r", label="not held")
        ax.set_xlabel(column)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("RMS error of the last window, max of x, y (m)")
    axes[0].legend(fontsize=8)
    if not drawn:
        axes[0].text(0.5, 0.5, "no varied parameter", ha="center", transform=axes[0].transAxes)
    return fig


def plot_fault_heatmaps(cells: pd.DataFrame) -> Figure:
    """Hold rate and peak error of a fault study: fault and size down, controller across.

    Parameters
    ----------
    cells : pandas.DataFrame
        :meth:`~omnictrl.experiments.faults.FaultStudy.cells`: one row per
        (fault, size, controller) with ``hold_rate`` and ``peak_error_m``.

    Returns
    -------
    Figure
        Two heat maps, each cell annotated with its value.
    """
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    controllers = list(dict.fromkeys(cells["controller"]))
    rows = list(dict.fromkeys(zip(cells["fault"], cells["size"], cells["unit"], strict=True)))
    labels = [f"{f} {s:g} {u}".strip() if f != "none" else "none" for f, s, u in rows]
    hold = np.full((len(rows), len(controllers)), math.nan)
    peak = np.full_like(hold, math.nan)
    index = {r: i for i, r in enumerate(rows)}
    for r in cells.itertuples():
        i, j = index[(r.fault, r.size, r.unit)], controllers.index(r.controller)
        hold[i, j], peak[i, j] = r.hold_rate, r.peak_error_m
    height = max(4.0, 0.28 * len(rows) + 1.5)
    fig = Figure(figsize=(4.0 + 2.6 * len(controllers), height), layout="constrained")
    left, right = fig.subplots(1, 2)
    shown_peak = np.clip(peak, 1e-4, 1e3)
    for ax, z, title, kw in (
        (
            left,
            hold,
            "share of runs that held the bounds",
            {"cmap": "RdYlGn", "vmin": 0, "vmax": 1},
        ),
        (
            right,
            shown_peak,
            "peak true error |q - q_r|, m (median)",
            {"cmap": "magma_r", "norm": LogNorm(1e-3, 1e2)},
        ),
    ):
        image = ax.imshow(z, aspect="auto", **kw)
        fig.colorbar(image, ax=ax, shrink=0.8)
        ax.set_xticks(range(len(controllers)), controllers, rotation=30, ha="right")
        ax.set_yticks(range(len(rows)), labels, fontsize=7)
        ax.set_title(title, fontsize=9)
        for i in range(len(rows)):
            for j in range(len(controllers)):
                v = z[i, j]
                if math.isfinite(v):
                    text = f"{v:.0%}" if z is hold else f"{peak[i, j]:.2g}"
                    dark = z is not hold and v > 1.0  # the darkest third of the scale
                    colour = "white" if dark else "black"
                    ax.text(j, i, text, ha="center", va="center", fontsize=6, color=colour)
    return fig
