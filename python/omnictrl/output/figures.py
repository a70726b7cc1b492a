"""The six figures of the reference simulation, drawn from a result.

Each ``figN_*`` function takes a simulation result (see
:class:`omnictrl.metrics.ResultLike`) and returns a new
:class:`matplotlib.figure.Figure` attached to an Agg canvas. No pyplot state
is touched, so the functions are safe to call from scripts, servers and
notebooks alike and never open a window. :func:`save_all` writes all six as
PNG files.

======================  ==================================================
function                content
======================  ==================================================
:func:`fig2_path`       path in the plane, robot and reference
:func:`fig3_pose`       pose q against the reference q_r
:func:`fig4_velocity`   body-frame velocity V against V_r = S^T q_r'
:func:`fig5_errors`     e1, e2 with their bounds; q - q_r over e1
:func:`fig6_surface`    dynamic-surface output xi1' against d(alpha)/dt
:func:`fig7_torque`     applied torque sat(tau) per wheel
======================  ==================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator
from numpy.typing import NDArray

from ..analysis.metrics import (
    AXES,
    POSE_COLUMNS,
    REF_COLUMNS,
    VELOCITY_COLUMNS,
    ResultLike,
    controller_limits,
    tracking_error,
    wheels_of,
)

__all__ = [
    "FIGURES",
    "fig2_path",
    "fig3_pose",
    "fig4_velocity",
    "fig5_errors",
    "fig6_surface",
    "fig7_torque",
    "plot_errors",
    "plot_path",
    "plot_pose",
    "plot_surface",
    "plot_torque",
    "plot_velocity",
    "save_all",
]

FloatArray = NDArray[np.float64]

# Palette (colour-blind safe, after Okabe & Ito).
_ROBOT = "#0072B2"
_REF = "#E69F00"
_TRUE = "#009E73"
_BOUND = "#D55E00"
_SAT = "#CC79A7"
_EST = "#0072B2"
_FD = "#E69F00"
_WHEEL_COLOURS = (
    "#0072B2",
    "#009E73",
    "#D55E00",
    "#CC79A7",
    "#E69F00",
    "#56B4E9",
    "#000000",
    "#F0E442",
)

_AXIS_SYMBOL = {"x": "x", "y": "y", "theta": "θ"}
_POSE_UNIT = {"x": "m", "y": "m", "theta": "rad"}
_VEL_UNIT = {"x": "m/s", "y": "m/s", "theta": "rad/s"}
_ACC_UNIT = {"x": "m/s²", "y": "m/s²", "theta": "rad/s²"}
_VEL_SYMBOL = {"x": "$v_x$", "y": "$v_y$", "theta": r"$\omega$"}
_VREF_SYMBOL = {"x": "$v_{r,x}$", "y": "$v_{r,y}$", "theta": r"$\omega_r$"}

_TIME_LABEL = "time $t$ (s)"
_WIDTH = 9.0
_PANEL_HEIGHT = 2.3


# ----------------------------------------------------------------------------
# internals
# ----------------------------------------------------------------------------


def _new_figure(*, width: float = _WIDTH, height: float) -> Figure:
    """Create a constrained-layout figure on its own Agg canvas."""
    fig = Figure(figsize=(width, height), layout="constrained", facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _style(ax: Axes) -> None:
    """Apply the common axes style (light grid, no top/right spines)."""
    ax.grid(visible=True, color="#D9D9D9", linewidth=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(labelsize=9)
    ax.margins(x=0.0)


def _title(fig: Figure, result: ResultLike, text: str) -> None:
    """Set the figure title, naming the scenario."""
    fig.suptitle(f"{text} — scenario “{result.name}”", fontsize=12, fontweight="bold")


def _col(result: ResultLike, name: str) -> FloatArray:
    """One column as a float array, shape (n,)."""
    return np.asarray(result[name], dtype=np.float64)


def _vec(result: ResultLike, prefix: str) -> FloatArray:
    """Three axis columns ``prefix_{x,y,theta}`` as a float array, shape (n, 3)."""
    return np.asarray(result.vec(prefix), dtype=np.float64)


def _stack(result: ResultLike, names: Sequence[str]) -> FloatArray:
    """Named columns stacked into a float array, shape (n, len(names))."""
    return np.column_stack([_col(result, n) for n in names])


def _panels(fig: Figure, nrows: int, ncols: int = 1) -> list[list[Axes]]:
    """A grid of axes sharing the time axis, as a nested list [row][col]."""
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    out = [[axes[i][j] for j in range(ncols)] for i in range(nrows)]
    for row in out:
        for ax in row:
            _style(ax)
    for ax in out[-1]:
        ax.set_xlabel(_TIME_LABEL)
    return out


def _legend(ax: Axes, *, ncol: int = 1, loc: str = "best") -> None:
    """A compact, semi-opaque legend."""
    ax.legend(loc=loc, fontsize=8, ncol=ncol, framealpha=0.85, edgecolor="#CCCCCC")


def _compare(
    ax: Axes,
    *,
    x: FloatArray,
    y: FloatArray,
    ref_y: FloatArray,
    label: str,
    ref_label: str,
    ref_x: FloatArray | None = None,
) -> None:
    """Draw a robot signal (solid) and its reference (dashed, on top).

    The reference is drawn last so that both stay visible where they agree.
    """
    ax.plot(x, y, color=_ROBOT, linewidth=1.9, label=label)
    ax.plot(
        x if ref_x is None else ref_x,
        ref_y,
        color=_REF,
        linestyle=(0, (4, 2.5)),
        linewidth=1.5,
        label=ref_label,
    )


def _headroom(ax: Axes, *, fraction: float = 0.28) -> None:
    """Extend the top of the y range so an upper legend does not cover data."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + fraction * (hi - lo))


# ----------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------


def fig2_path(result: ResultLike) -> Figure:
    """Path of the robot in the plane against the reference path.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses columns ``x, y`` and ``x_ref, y_ref`` (m).

    Returns
    -------
    Figure
        One equal-aspect axes, x (m) horizontal, y (m) vertical; start and
        end points marked.
    """
    x, y = _col(result, "x"), _col(result, "y")
    xr, yr = _col(result, "x_ref"), _col(result, "y_ref")
    fig = _new_figure(width=7.5, height=6.5)
    ax = fig.add_subplot()
    _style(ax)
    ax.margins(0.05)
    _compare(
        ax,
        x=x,
        y=y,
        ref_y=yr,
        ref_x=xr,
        label="robot $(x, y)$",
        ref_label="reference $(x_r, y_r)$",
    )
    ax.plot(
        x[0],
        y[0],
        marker="o",
        markersize=8,
        color=_ROBOT,
        linestyle="none",
        label="robot start",
    )
    ax.plot(
        xr[0],
        yr[0],
        marker="s",
        markersize=7,
        markerfacecolor="white",
        markeredgecolor=_REF,
        markeredgewidth=1.8,
        linestyle="none",
        label="reference start",
    )
    ax.plot(
        x[-1],
        y[-1],
        marker="X",
        markersize=8,
        color=_ROBOT,
        linestyle="none",
        label="robot end",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    t0, t1 = float(result.t[0]), float(result.t[-1])
    ax.set_title(f"path in the plane, t = {t0:g} … {t1:g} s", fontsize=10)
    _legend(ax)
    _title(fig, result, "Fig. 2  Robot path")
    return fig


def fig3_pose(result: ResultLike) -> Figure:
    """Pose ``q = (x, y, theta)`` against the reference ``q_r``.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses ``x, y, theta`` and ``x_ref, y_ref,
        theta_ref`` (m, m, rad).

    Returns
    -------
    Figure
        Three stacked panels (x, y, theta) over time (s).
    """
    t = np.asarray(result.t, dtype=np.float64)
    q = _stack(result, POSE_COLUMNS)
    qr = _stack(result, REF_COLUMNS)
    fig = _new_figure(height=3 * _PANEL_HEIGHT + 0.6)
    for i, (row, axis) in enumerate(zip(_panels(fig, 3), AXES, strict=True)):
        ax = row[0]
        s = _AXIS_SYMBOL[axis]
        _compare(
            ax,
            x=t,
            y=q[:, i],
            ref_y=qr[:, i],
            label=f"${s}$ robot",
            ref_label=f"${s}_r$ reference",
        )
        ax.set_ylabel(f"${s}$ ({_POSE_UNIT[axis]})")
        _headroom(ax)
        _legend(ax, ncol=2, loc="upper right")
    _title(fig, result, "Fig. 3  Pose $q$ vs reference $q_r$")
    return fig


def fig4_velocity(result: ResultLike) -> Figure:
    """Body-frame velocity ``V`` against ``V_r = S(theta)^T q_r'``.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses ``vx, vy, omega`` and ``vr_x, vr_y,
        vr_theta`` (m/s, m/s, rad/s).

    Returns
    -------
    Figure
        Three stacked panels (v_x, v_y, omega) over time (s).
    """
    t = np.asarray(result.t, dtype=np.float64)
    v = _stack(result, VELOCITY_COLUMNS)
    vr = _vec(result, "vr")
    fig = _new_figure(height=3 * _PANEL_HEIGHT + 0.6)
    for i, (row, axis) in enumerate(zip(_panels(fig, 3), AXES, strict=True)):
        ax = row[0]
        _compare(
            ax,
            x=t,
            y=v[:, i],
            ref_y=vr[:, i],
            label=f"{_VEL_SYMBOL[axis]} robot",
            ref_label=f"{_VREF_SYMBOL[axis]} reference",
        )
        ax.set_ylabel(f"{_VEL_SYMBOL[axis]} ({_VEL_UNIT[axis]})")
        _headroom(ax)
        _legend(ax, ncol=2, loc="upper right")
    _title(fig, result, "Fig. 4  Body velocity $V$ vs $V_r = S^T \\dot q_r$")
    return fig


def _draw_bounds(ax: Axes, bound: float, *, label: str) -> None:
    """Draw the symmetric bounds ``±bound`` as horizontal lines."""
    ax.axhline(bound, color=_BOUND, linestyle=":", linewidth=1.5, label=label)
    ax.axhline(-bound, color=_BOUND, linestyle=":", linewidth=1.5)
    ax.axhline(0.0, color="#888888", linewidth=0.6)


def fig5_errors(result: ResultLike) -> Figure:
    """Position and velocity errors with their barrier bounds.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses ``e1_*`` (m, m, rad), ``e2_*`` (m/s, m/s,
        rad/s), the pose and reference columns, and the bounds ``b1``,
        ``b2`` of ``params["controller"]``.

    Returns
    -------
    Figure
        A 3 x 2 grid: left column ``e1_i`` with ``±b1_i`` and the true error
        ``q_i - q_r,i`` overlaid, right column ``e2_i`` with ``±b2_i``.
    """
    t = np.asarray(result.t, dtype=np.float64)
    e1 = _vec(result, "e1")
    e2 = _vec(result, "e2")
    err = tracking_error(result)
    lim = controller_limits(result)
    fig = _new_figure(width=11.0, height=3 * _PANEL_HEIGHT + 0.8)
    grid = _panels(fig, 3, 2)
    violated = ~(_col(result, "constraint_ok") >= 0.5)
    for i, axis in enumerate(AXES):
        s = _AXIS_SYMBOL[axis]
        left, right = grid[i]
        if violated.any():
            for ax in (left, right):
                _shade(ax, t=t, where=violated, color=_BOUND, label="constraint violated")
        _draw_bounds(left, float(lim["b1"][i]), label=f"$\\pm b_{{1,{s}}}$")
        left.plot(t, e1[:, i], color=_ROBOT, linewidth=1.9, label=f"$e_{{1,{s}}}$")
        left.plot(
            t,
            err[:, i],
            color=_TRUE,
            linestyle=(0, (4, 2.5)),
            linewidth=1.4,
            label=f"${s} - {s}_r$ (true error)",
        )
        _draw_bounds(right, float(lim["b2"][i]), label=f"$\\pm b_{{2,{s}}}$")
        right.plot(t, e2[:, i], color=_ROBOT, linewidth=1.6, label=f"$e_{{2,{s}}}$")
        for ax, b, data, kind, unit in (
            (left, lim["b1"][i], (e1[:, i], err[:, i]), "position", _POSE_UNIT[axis]),
            (right, lim["b2"][i], (e2[:, i],), "velocity", _VEL_UNIT[axis]),
        ):
            log = _fit_ylim(ax, bound=float(b), data=data)
            ax.set_ylabel(f"{kind} error ({unit}{', symlog' if log else ''})")
            _legend(ax, ncol=len(ax.get_legend_handles_labels()[1]), loc="upper right")
    grid[0][0].set_title("position error $e_1 = q - q_r - \\beta_1$", fontsize=10)
    grid[0][1].set_title("velocity error $e_2 = V - \\alpha - \\beta_2$", fontsize=10)
    _title(fig, result, "Fig. 5  Tracking errors and barrier bounds")
    return fig


def _fit_ylim(ax: Axes, *, bound: float, data: Sequence[FloatArray]) -> bool:
    """Vertical limits showing the bounds, the data and room for the legend.

    When the data exceed the bound more than 20-fold (a violated constraint)
    the axis switches to a symmetric-log scale, linear within ``±bound``, so
    that the bounds stay visible. Returns whether it did.
    """
    peaks = [float(np.nanmax(np.abs(d))) for d in data if np.isfinite(d).any()]
    b = abs(bound) if np.isfinite(bound) else 0.0
    top = max([b, *peaks])
    top = top if top > 0.0 else 1.0
    if b > 0.0 and top > 20.0 * b:
        ax.set_yscale("symlog", linthresh=b, linscale=1.0)
        ax.set_ylim(-1.5 * top, 100.0 * top)
        first = math.ceil(math.log10(10.0 * b))
        last = math.floor(math.log10(top))
        step = max(1, math.ceil((last - first + 1) / 3))
        decades = [10.0**k for k in range(first, last + 1, step)]
        ticks = sorted({0.0, b, -b, *decades, *(-d for d in decades)})
        ax.yaxis.set_major_locator(FixedLocator(ticks))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(FuncFormatter(_symlog_label))
        return True
    ax.set_ylim(-1.15 * top, 1.55 * top)
    return False


def _symlog_label(value: float, _pos: int | None = None) -> str:
    """Tick label for the symlog error axes: ``0``, the bound, powers of ten."""
    if value == 0.0:
        return "0"
    exponent = math.log10(abs(value))
    if abs(exponent - round(exponent)) < 1e-9:
        sign = "-" if value < 0 else ""
        return f"${sign}10^{{{round(exponent)}}}$"
    return f"{value:g}"


def _shade(ax: Axes, *, t: FloatArray, where: NDArray[np.bool_], color: str, label: str) -> None:
    """Shade the time intervals where a per-row flag is set (full axis height)."""
    ax.fill_between(
        t,
        0.0,
        1.0,
        where=where,
        step="post",
        transform=ax.get_xaxis_transform(),
        color=color,
        alpha=0.12,
        linewidth=0.0,
        label=label,
    )


def fig6_surface(result: ResultLike) -> Figure:
    """Dynamic-surface output ``xi1'`` against the derivative of ``alpha``.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses ``alpha_dot_*`` (the Levant differentiator's
        ``xi1'``) and ``alpha_*`` (m/s, m/s, rad/s).

    Returns
    -------
    Figure
        Three stacked panels: ``xi1'_i`` (m/s², m/s², rad/s²) and a
        finite-difference ``d alpha_i / dt`` (``numpy.gradient`` over t).
    """
    t = np.asarray(result.t, dtype=np.float64)
    est = _vec(result, "alpha_dot")
    alpha = _vec(result, "alpha")
    fd = np.gradient(alpha, t, axis=0) if t.size >= 2 else np.zeros_like(alpha)
    fig = _new_figure(height=3 * _PANEL_HEIGHT + 0.6)
    for i, (row, axis) in enumerate(zip(_panels(fig, 3), AXES, strict=True)):
        ax = row[0]
        s = _AXIS_SYMBOL[axis]
        ax.plot(
            t,
            est[:, i],
            color=_EST,
            linewidth=0.9,
            alpha=0.75,
            label=f"$\\dot\\xi_{{1,{s}}}$ (differentiator estimate)",
        )
        ax.plot(
            t,
            fd[:, i],
            color=_FD,
            linestyle=(0, (4, 2.5)),
            linewidth=1.5,
            label=f"$d\\alpha_{{{s}}}/dt$ (finite difference)",
        )
        ax.set_ylabel(f"$\\dot\\alpha_{{{s}}}$ ({_ACC_UNIT[axis]})")
        _legend(ax, ncol=2, loc="upper right")
        _robust_ylim(ax, np.concatenate([est[:, i], fd[:, i]]))
    _title(fig, result, "Fig. 6  Dynamic-surface output $\\dot\\xi_1$ vs $\\dot\\alpha$")
    return fig


def _robust_ylim(ax: Axes, data: FloatArray) -> None:
    """Limits that keep a short initial spike from flattening the rest.

    The range is the 0.5-99.5 % percentile band widened by 60 %; if the full
    range is no more than twice that, the full range is used.
    """
    finite = data[np.isfinite(data)]
    if finite.size == 0:
        return
    lo, hi = float(finite.min()), float(finite.max())
    plo, phi = (float(v) for v in np.percentile(finite, [0.5, 99.5]))
    span = max(phi - plo, 1e-12)
    if hi - lo <= 2.0 * span:
        pad = 0.08 * max(hi - lo, 1e-12)
        ax.set_ylim(lo - pad, hi + 0.35 * (hi - lo) + pad)
        return
    ax.set_ylim(plo - 0.3 * span, phi + 0.6 * span)
    ax.annotate(
        "initial transient clipped",
        xy=(0.01, 0.04),
        xycoords="axes fraction",
        fontsize=7.5,
        color="#666666",
    )


def fig7_torque(result: ResultLike) -> Figure:
    """Applied (saturated) torque per wheel.

    Parameters
    ----------
    result : ResultLike
        Simulation result; uses ``tau_1..N`` (N·m), ``sat_1..N`` and the
        limits ``tau_min``, ``tau_max`` of ``params["controller"]``.

    Returns
    -------
    Figure
        N stacked panels, one per wheel. A limit is drawn when its
        magnitude is within 3x the largest |torque| of that wheel (otherwise
        it is stated in the panel); intervals where the wheel saturated are
        shaded.
    """
    t = np.asarray(result.t, dtype=np.float64)
    wheels = wheels_of(result)
    tau = _stack(result, [f"tau_{w}" for w in wheels])
    sat = _stack(result, [f"sat_{w}" for w in wheels]) >= 0.5
    lim = controller_limits(result)
    fig = _new_figure(height=len(wheels) * _PANEL_HEIGHT + 0.6)
    for i, (row, wheel) in enumerate(zip(_panels(fig, len(wheels)), wheels, strict=True)):
        ax = row[0]
        data = tau[:, i]
        finite = data[np.isfinite(data)]
        peak = float(np.max(np.abs(finite))) if finite.size else 0.0
        if sat[:, i].any():
            span = float(t[-1] - t[0]) if t.size > 1 else 0.0
            share = float(np.sum(np.diff(t) * sat[:-1, i]) / span) if span > 0.0 else 1.0
            ax.fill_between(
                t,
                0.0,
                1.0,
                where=sat[:, i],
                step="post",
                transform=ax.get_xaxis_transform(),
                color=_SAT,
                alpha=0.3,
                linewidth=0.0,
                label=f"saturated ({100.0 * share:.2g} % of time)",
            )
        ax.plot(
            t,
            data,
            color=_WHEEL_COLOURS[i % len(_WHEEL_COLOURS)],
            linewidth=1.2,
            label=f"sat$(\\tau_{wheel})$",
        )
        lo, hi = float(lim["tau_min"][i]), float(lim["tau_max"][i])
        off_scale: list[str] = []
        drawn = False
        for value, name in ((hi, "\\max"), (lo, "\\min")):
            if abs(value) <= 3.0 * peak or (peak == 0.0 and value == 0.0):
                ax.axhline(
                    value,
                    color=_BOUND,
                    linestyle=":",
                    linewidth=1.5,
                    label=None if drawn else "limits $\\tau_{\\min}$, $\\tau_{\\max}$",
                )
                drawn = True
            else:
                off_scale.append(f"$\\tau_{{{name}}}$ = {value:g}")
        if off_scale:
            ax.annotate(
                "off scale: " + ", ".join(off_scale) + " N·m",
                xy=(0.01, 0.95),
                xycoords="axes fraction",
                verticalalignment="top",
                fontsize=8,
                color="#555555",
            )
        ax.set_ylabel(f"$\\tau_{wheel}$ (N·m)")
        _headroom(ax, fraction=0.3)
        _legend(ax, ncol=3, loc="upper right")
    _title(fig, result, "Fig. 7  Applied torque sat$(\\tau)$")
    return fig


#: file stem -> figure function, in the paper's order.
FIGURES: dict[str, Callable[[ResultLike], Figure]] = {
    "fig2_path": fig2_path,
    "fig3_pose": fig3_pose,
    "fig4_velocity": fig4_velocity,
    "fig5_errors": fig5_errors,
    "fig6_surface": fig6_surface,
    "fig7_torque": fig7_torque,
}


# Descriptive aliases (the names used by ``SimResult.plot_*``).
plot_path = fig2_path
plot_pose = fig3_pose
plot_velocity = fig4_velocity
plot_errors = fig5_errors
plot_surface = fig6_surface
plot_torque = fig7_torque


def save_all(result: ResultLike, out_dir: str | Path, *, dpi: int = 120) -> dict[str, Path]:
    """Render the six figures and write them as PNG files.

    Parameters
    ----------
    result : ResultLike
        Simulation result.
    out_dir : str or Path
        Output directory, created if missing. Existing files of the same
        name are overwritten.
    dpi : int, optional
        Resolution in dots per inch (default 120).

    Returns
    -------
    dict of str to Path
        Figure stem (``"fig2_path"`` ... ``"fig7_torque"``) -> written file
        (``<stem>.png``), in the paper's order.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for stem, make in FIGURES.items():
        fig = make(result)
        path = out / f"{stem}.png"
        fig.savefig(path, dpi=dpi, format="png")
        written[stem] = path
    return written
