"""Figures of a tuning study: the Pareto front, the convergence, the parameters' importance."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_convergence", "plot_front", "plot_importance"]

#: Spread of positive values (max / min) above which an axis is drawn on a log scale.
_LOG_SPREAD = 30.0
#: Markers of the reference controllers, in order.
_MARKERS = ("*", "^", "s", "D", "v", "P")


class ObjectiveLike(Protocol):
    """An objective: a metric and a direction."""

    metric: str
    direction: str


class TuneLike(Protocol):
    """What the tuning figures read of a study."""

    @property
    def objectives(self) -> tuple[ObjectiveLike, ...]:
        """The objectives."""
        ...

    @property
    def base(self) -> Any:
        """The base scenario."""
        ...

    def to_pandas(self) -> pd.DataFrame:
        """One row per trial."""
        ...

    def references_frame(self) -> pd.DataFrame:
        """The references, one row each."""
        ...

    def importances(self) -> dict[str, dict[str, float]]:
        """Objective -> parameter -> importance (empty when it cannot be computed)."""
        ...


def _scale(ax: Axes, values: Sequence[float], which: str) -> None:
    finite = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
    if finite.size and finite.min() > 0.0 and finite.max() / finite.min() > _LOG_SPREAD:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def _front_axes(result: TuneLike) -> tuple[str, str, str, str]:
    """The two columns the front is drawn in, with their labels."""
    objectives = result.objectives
    if len(objectives) >= 2:
        a, b = objectives[0].metric, objectives[1].metric
        return a, b, a, b
    first = objectives[0].metric
    other = "mean_control_energy" if first != "control_energy" else "mean_rms_error_last_total"
    return first, other, first, other.removeprefix("mean_") + " (mean)"


def plot_front(result: TuneLike) -> Figure:
    """Every trial in the plane of two objectives, the front, and the references.

    With one objective, the second axis is the mean control energy (the
    cost of the tracking). Feasible trials are dots, infeasible ones grey
    crosses, the front a line; the base scenario as given and the
    baselines are marked (a baseline that did not hold on every sample is
    drawn hollow).

    Parameters
    ----------
    result : TuneLike
        A tuning study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    frame = result.to_pandas()
    refs = result.references_frame()
    x, y, xlabel, ylabel = _front_axes(result)
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    if not frame.empty:
        feasible = frame["feasible"].astype(bool)
        ax.scatter(
            frame.loc[~feasible, x],
            frame.loc[~feasible, y],
            marker="x",
            s=18,
            c="0.6",
            label=f"infeasible ({int((~feasible).sum())})",
        )
        ax.scatter(
            frame.loc[feasible, x],
            frame.loc[feasible, y],
            s=16,
            c="C0",
            label=f"feasible ({int(feasible.sum())})",
        )
        front = frame[frame["pareto"]].sort_values(x)
        if not front.empty:
            ax.plot(front[x], front[y], "-o", c="C3", ms=5, lw=1.2, label="Pareto front")
        _scale(ax, list(frame[x]), "x")
        _scale(ax, list(frame[y]), "y")
    for (_, ref), marker in zip(refs.iterrows(), _MARKERS, strict=False):
        if x not in ref or y not in ref or not (math.isfinite(ref[x]) and math.isfinite(ref[y])):
            continue
        held = bool(ref["feasible"])
        ax.scatter(
            [ref[x]],
            [ref[y]],
            marker=marker,
            s=120,
            c="C2" if held else "none",
            edgecolors="k",
            zorder=5,
            label=f"{ref['label']} ({'held' if held else 'did not hold'})",
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"Tuning “{result.base.name}”: trials, front and references")
    return fig


def plot_convergence(result: TuneLike) -> Figure:
    """Each objective of every trial, and the best feasible value so far.

    Parameters
    ----------
    result : TuneLike
        A tuning study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    trials = result.to_pandas()
    frame = None if trials.empty else trials.sort_values("trial")
    objectives = result.objectives
    fig = Figure(figsize=(8.0, 2.8 * len(objectives)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(objectives), 1, sharex=True))
    for ax, obj in zip(axes, objectives, strict=True):
        if frame is not None:
            feasible = frame["feasible"].astype(bool)
            ax.scatter(frame.loc[feasible, "trial"], frame.loc[feasible, obj.metric], s=10)
            ax.scatter(
                frame.loc[~feasible, "trial"],
                frame.loc[~feasible, obj.metric],
                marker="x",
                s=12,
                c="0.6",
            )
            best: list[float] = []
            current = math.nan
            for value, ok in zip(frame[obj.metric], feasible, strict=True):
                if (
                    ok
                    and math.isfinite(value)
                    and (
                        not math.isfinite(current)
                        or (value < current if obj.direction == "minimize" else value > current)
                    )
                ):
                    current = value
                best.append(current)
            ax.step(frame["trial"], best, where="post", c="C3", lw=1.5, label="best feasible")
            _scale(ax, list(frame[obj.metric]), "y")
            ax.legend(fontsize=8)
        ax.set_ylabel(obj.metric)
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("trial")
    return fig


def plot_importance(result: TuneLike) -> Figure:
    """How much each parameter matters to reach the best trials (Optuna's PED-ANOVA).

    Parameters
    ----------
    result : TuneLike
        A tuning study.

    Returns
    -------
    Figure
    """
    from matplotlib.figure import Figure

    importances = result.importances()
    n = max(1, len(importances))
    fig = Figure(figsize=(4.5 * n, 3.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n))
    if not importances:
        axes[0].text(
            0.5,
            0.5,
            "too few feasible trials or parameters\nto estimate importances",
            ha="center",
            va="center",
            transform=axes[0].transAxes,
        )
        axes[0].set_axis_off()
        return fig
    for ax, (metric, values) in zip(axes, importances.items(), strict=True):
        names = list(values)[::-1]
        ax.barh(names, [values[k] for k in names], color="C0")
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel("importance (share)")
        ax.set_title(metric, fontsize=10)
        ax.grid(alpha=0.3, axis="x")
    return fig
