"""Overlay figures of a controller comparison: paths, errors with bounds, torques."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..format import format_number

if TYPE_CHECKING:
    from matplotlib.figure import Figure


class _Spec(Protocol):
    kind: str


class ControllerRun(Protocol):
    """What the figures read of one controller's run."""

    @property
    def name(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def failed(self) -> bool: ...
    @property
    def result(self) -> Any: ...
    @property
    def spec(self) -> _Spec: ...


class ComparisonResult(Protocol):
    """What the figures read of a comparison."""

    @property
    def scenario(self) -> str: ...
    @property
    def runs(self) -> Sequence[ControllerRun]: ...
    @property
    def config(self) -> dict[str, Any]: ...


__all__ = ["CAPTIONS", "plot_errors", "plot_paths", "plot_torques"]

FloatArray = NDArray[np.float64]

_AXES = ("x", "y", "theta")
_AXIS_LABELS = ("x", "y", "θ")

#: figure stem -> caption.
CAPTIONS = {
    "comparison_path": "Paths in the plane against the reference.",
    "comparison_errors": (
        "True tracking errors q − q_r (left, bounds ±b1) and V − V_r (right, bounds ±b2). "
        "Runs that did not hold are dashed and may leave the plotted range."
    ),
    "comparison_torque": "Applied torque sat(τ) per wheel.",
}


_PALETTE = (
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#D55E00",
    "#CC79A7",
    "#56B4E9",
    "#000000",
    "#F0E442",
    "#7F3C8D",
    "#11A579",
    "#3969AC",
    "#E73F74",
    "#80BA5A",
    "#A5AA99",
)
_MAX_POINTS = 4000
#: Colour of the bound and limit lines (not in the palette).
_BOUND_COLOUR = "#3A3A3A"


def _colour(i: int) -> str:
    return _PALETTE[i % len(_PALETTE)]


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / _MAX_POINTS)))


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained", facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _style(ax: Any) -> None:
    ax.grid(visible=True, color="#D9D9D9", linewidth=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(labelsize=8)


def _line_style(run: ControllerRun) -> dict[str, Any]:
    if run.failed:
        return {"linewidth": 1.0, "linestyle": (0, (3, 2)), "alpha": 0.9}
    return {"linewidth": 1.4 if run.spec.kind != "paper" else 2.0}


def _label(run: ControllerRun) -> str:
    return run.name if not run.failed else f"{run.name} ({run.status})"


def _plotted(comparison: ComparisonResult) -> list[tuple[int, ControllerRun, Any]]:
    return [(i, run, run.result) for i, run in enumerate(comparison.runs) if run.result is not None]


def _limit(values: Iterable[FloatArray], *, floor: float) -> float:
    """Largest finite |value| over the arrays, at least ``floor``."""
    peak = floor
    for v in values:
        finite = np.abs(v[np.isfinite(v)])
        if finite.size:
            peak = max(peak, float(finite.max()))
    return peak


def plot_paths(comparison: ComparisonResult) -> Figure:
    """The paths in the plane of every controller, over the reference.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison; runs without a trajectory are skipped.

    Returns
    -------
    Figure
        One equal-aspect axes, x (m) against y (m). The view is fitted to the
        reference and the runs without failure; failed runs are dashed and
        may leave the view.
    """
    fig = _new_figure(8.0, 6.8)
    ax = fig.add_subplot()
    _style(ax)
    plotted = _plotted(comparison)
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    if plotted:
        ref = plotted[0][2]
        ax.plot(
            ref["x_ref"], ref["y_ref"], color="#555555", linewidth=2.4, alpha=0.5, label="reference"
        )
        xs.append(np.asarray(ref["x_ref"]))
        ys.append(np.asarray(ref["y_ref"]))
    for i, run, res in plotted:
        sl = _decimate(len(res))
        x, y = np.asarray(res["x"])[sl], np.asarray(res["y"])[sl]
        ax.plot(x, y, color=_colour(i), label=_label(run), **_line_style(run))
        if not run.failed:
            xs.append(x)
            ys.append(y)
    if xs:
        lo_x = min(float(np.nanmin(v)) for v in xs)
        hi_x = max(float(np.nanmax(v)) for v in xs)
        lo_y = min(float(np.nanmin(v)) for v in ys)
        hi_y = max(float(np.nanmax(v)) for v in ys)
        pad = 0.08 * max(hi_x - lo_x, hi_y - lo_y, 1e-3)
        ax.set_xlim(lo_x - pad, hi_x + pad)
        ax.set_ylim(lo_y - pad, hi_y + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.suptitle(f"Paths in the plane — scenario “{comparison.scenario}”", fontsize=11)
    return fig


def plot_errors(comparison: ComparisonResult) -> Figure:
    """True tracking errors of every controller with the bounds.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison.

    Returns
    -------
    Figure
        A 3 x 2 grid over time (s): left ``q_i - q_r,i`` (m, m, rad) with
        ``±b1_i``, right ``V_i - V_r,i`` (m/s, m/s, rad/s) with ``±b2_i``.
        The vertical range covers the bounds and the runs without failure
        (failed runs are dashed and may leave it).
    """
    fig = _new_figure(12.0, 8.0)
    axes = fig.subplots(3, 2, sharex=True, squeeze=False)
    plotted = _plotted(comparison)
    b1 = np.asarray(comparison.config["controller"]["b1"], dtype=np.float64)
    b2 = np.asarray(comparison.config["controller"]["b2"], dtype=np.float64)
    series: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
    for i, _run, res in plotted:
        sl = _decimate(len(res))
        err = np.asarray(res.vec("q") - res.vec("q_ref"))[sl]
        verr = np.asarray(res.vec("V") - res.vec("vr"))[sl]
        series[i] = (np.asarray(res.t)[sl], err, verr)
    ok = [i for i, run, _ in plotted if not run.failed]
    for col, (bounds, unit_of, title, which) in enumerate(
        (
            (b1, ("m", "m", "rad"), "position error $q - q_r$", 1),
            (b2, ("m/s", "m/s", "rad/s"), "velocity error $V - V_r$", 2),
        )
    ):
        for a in range(len(_AXES)):
            ax = axes[a][col]
            _style(ax)
            for i, run, _ in plotted:
                t, err, verr = series[i]
                y = err[:, a] if which == 1 else verr[:, a]
                ax.plot(t, y, color=_colour(i), label=_label(run), **_line_style(run))
            b = float(bounds[a])
            for sign in (1.0, -1.0):
                ax.axhline(sign * b, color=_BOUND_COLOUR, linestyle=":", linewidth=1.4)
            peak = _limit(
                ((series[i][1] if which == 1 else series[i][2])[:, a] for i in ok), floor=b
            )
            ax.set_ylim(-1.15 * peak, 1.15 * peak)
            ax.set_ylabel(f"{_AXIS_LABELS[a]} ({unit_of[a]})", fontsize=9)
            if a == 0:
                ax.set_title(f"{title}, bounds ±b{which} dotted", fontsize=10)
        axes[2][col].set_xlabel("time $t$ (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False)
    fig.suptitle(f"Tracking errors — scenario “{comparison.scenario}”", fontsize=11)
    return fig


def plot_torques(comparison: ComparisonResult) -> Figure:
    """Applied torques of every controller.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison.

    Returns
    -------
    Figure
        Three stacked panels over time (s): ``sat(tau_i)`` (N·m) per wheel,
        the torque limits dotted when they are within the plotted range
        (fitted to the runs without failure).
    """
    fig = _new_figure(11.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True, squeeze=False)
    plotted = _plotted(comparison)
    ctrl = comparison.config["controller"]
    tau_min = np.asarray(ctrl["tau_min"], dtype=np.float64)
    tau_max = np.asarray(ctrl["tau_max"], dtype=np.float64)
    series = {
        i: (np.asarray(res.t)[_decimate(len(res))], np.asarray(res.vec("tau"))[_decimate(len(res))])
        for i, _run, res in plotted
    }
    ok = [i for i, run, _ in plotted if not run.failed] or list(series)
    for w in range(3):
        ax = axes[w][0]
        _style(ax)
        for i, run, _ in plotted:
            t, tau = series[i]
            ax.plot(t, tau[:, w], color=_colour(i), label=_label(run), **_line_style(run))
        peak = _limit((series[i][1][:, w] for i in ok), floor=1e-3)
        limit = max(abs(float(tau_min[w])), abs(float(tau_max[w])))
        if limit <= 1.5 * peak:
            peak = max(peak, limit)
            for value in (float(tau_min[w]), float(tau_max[w])):
                ax.axhline(value, color=_BOUND_COLOUR, linestyle=":", linewidth=1.4)
        ax.set_ylim(-1.15 * peak, 1.15 * peak)
        ax.set_ylabel(f"wheel {w + 1} (N·m)", fontsize=9)
    axes[2][0].set_xlabel("time $t$ (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False)
    fig.suptitle(
        f"Applied torque sat(τ) — scenario “{comparison.scenario}”"
        f" (limits {format_number(tau_min.min())} … {format_number(tau_max.max())} N·m)",
        fontsize=11,
    )
    return fig


# --------------------------------------------------------------------------
# HTML
# --------------------------------------------------------------------------
