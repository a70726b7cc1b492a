"""The MuJoCo run against the ideal plant's: metrics side by side, differences, a figure."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..format import format_value
from ..run.simulate import SimResult

__all__ = [
    "CAPTION_COMPARISON",
    "COMPARED_METRICS",
    "compare",
    "comparison_markdown",
    "comparison_rows",
    "plot_comparison",
]

FloatArray = NDArray[np.float64]

#: Report caption of ``mujoco_vs_ideal.png``.
CAPTION_COMPARISON = (
    "MuJoCo robot against the ideal plant: true tracking errors q − q_r of both runs "
    "(left, dotted ±b1) and the differences MuJoCo − ideal (right)."
)

#: Metrics set side by side in the comparison (see ``omnictrl.metrics``).
COMPARED_METRICS: tuple[str, ...] = (
    "tracking_error_max_abs",
    "rms_error_last",
    "iae",
    "e1_max_abs",
    "e2_max_abs",
    "margin_min",
    "constraint_held",
    "tau_max_abs",
    "control_energy",
    "sat_fraction",
)


def compare(result: SimResult, ideal: SimResult) -> dict[str, Any]:
    """Metrics of two runs of one scenario side by side, and their largest differences.

    Parameters
    ----------
    result : SimResult
        The MuJoCo run.
    ideal : SimResult
        The ideal-plant run.

    Returns
    -------
    dict
        ``metrics``: name -> ``{"mujoco": value, "ideal": value}`` for
        :data:`COMPARED_METRICS`; ``max_abs_diff``: the largest
        ``|mujoco - ideal|`` of ``q``, ``V`` and ``tau`` per axis/wheel;
        ``rms_diff``: their RMS.
    """
    m_mj = result.metrics()
    m_id = ideal.metrics()
    metrics = {
        name: {"mujoco": _as_list(m_mj.get(name)), "ideal": _as_list(m_id.get(name))}
        for name in COMPARED_METRICS
    }
    n = min(len(result), len(ideal))
    diffs: dict[str, list[float]] = {}
    rms: dict[str, list[float]] = {}
    for key in ("q", "V", "tau"):
        delta = _signal(result, key)[:n] - _signal(ideal, key)[:n]
        diffs[key] = np.max(np.abs(delta), axis=0).tolist()
        rms[key] = np.sqrt(np.mean(delta**2, axis=0)).tolist()
    return {"metrics": metrics, "max_abs_diff": diffs, "rms_diff": rms}


def _signal(result: SimResult, key: str) -> FloatArray:
    """``q`` or ``V`` (n_rows, 3), or ``tau`` of every wheel (n_rows, N): ``tau_1 .. tau_N``."""
    if key != "tau":
        return np.asarray(result.vec(key))
    names = []
    while f"tau_{len(names) + 1}" in result:
        names.append(f"tau_{len(names) + 1}")
    return np.stack([result[name] for name in names], axis=1)


def _as_list(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


_DIFF_UNITS: dict[str, str] = {
    "q": "(m, m, rad)",
    "V": "(m/s, m/s, rad/s)",
    "tau": "N m per wheel",
}


def comparison_rows(
    comparison: Mapping[str, Any],
) -> tuple[list[tuple[str, str, str]], list[tuple[str, str, str]]]:
    """The comparison as table rows.

    Parameters
    ----------
    comparison : Mapping
        The output of :func:`compare`.

    Returns
    -------
    metric_rows : list of (str, str, str)
        ``(metric, MuJoCo value, ideal value)``, formatted.
    diff_rows : list of (str, str, str)
        ``(signal with units, max abs difference, RMS difference)``.
    """
    metric_rows = [
        (name, format_value(pair["mujoco"]), format_value(pair["ideal"]))
        for name, pair in comparison["metrics"].items()
    ]
    diff_rows = [
        (
            f"{key} {_DIFF_UNITS[key]}",
            format_value(comparison["max_abs_diff"][key]),
            format_value(comparison["rms_diff"][key]),
        )
        for key in ("q", "V", "tau")
    ]
    return metric_rows, diff_rows


def comparison_markdown(comparison: Mapping[str, Any]) -> str:
    """The comparison as Markdown tables (metrics side by side, then differences)."""
    metric_rows, diff_rows = comparison_rows(comparison)
    lines = ["| metric | MuJoCo | ideal plant |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in metric_rows]
    lines += ["", "| largest MuJoCo - ideal difference | max abs | RMS |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in diff_rows]
    return "\n".join(lines) + "\n"


def plot_comparison(result: SimResult, ideal: SimResult) -> Any:
    """Figure: true tracking errors on MuJoCo and on the ideal plant, and their difference.

    Left column: ``q_i - q_r,i`` per axis for both runs with the bounds
    ``+-b1``; right column: the differences ``q_mujoco - q_ideal`` and
    ``V_mujoco - V_ideal``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    t = result.t
    n = min(len(result), len(ideal))
    err_mj = result.vec("q") - result.vec("q_ref")
    err_id = ideal.vec("q") - ideal.vec("q_ref")
    b1 = result.params["controller"]["b1"]
    labels = ("x (m)", "y (m)", "θ (rad)")
    for i in range(3):
        ax = axes[i][0]
        ax.plot(ideal.t, err_id[:, i], color="0.3", lw=2.2, label="ideal plant")
        ax.plot(t, err_mj[:, i], color="tab:blue", lw=1.0, label="MuJoCo")
        for sign in (1.0, -1.0):
            ax.axhline(sign * b1[i], color="tab:red", ls=":", lw=1.0)
        ax.set_ylabel(f"{labels[i]} error")
        ax.grid(alpha=0.3)
        ax2 = axes[i][1]
        dq = result.vec("q")[:n, i] - ideal.vec("q")[:n, i]
        dv = result.vec("V")[:n, i] - ideal.vec("V")[:n, i]
        ax2.plot(t[:n], dq * 1e3, color="tab:blue", lw=1.0, label="q difference ×1e3")
        ax2.plot(t[:n], dv * 1e3, color="tab:orange", lw=0.8, alpha=0.8, label="V difference ×1e3")
        ax2.set_ylabel(f"{labels[i].split()[0]}: MuJoCo − ideal (×1e-3)")
        ax2.grid(alpha=0.3)
    axes[0][0].legend(loc="upper right", fontsize=8)
    axes[0][1].legend(loc="upper right", fontsize=8)
    axes[0][0].set_title("true tracking error q − q_r (dotted: ±b1)")
    axes[0][1].set_title("MuJoCo − ideal plant (q in m/rad, V in m/s, rad/s; ×1e-3)")
    axes[2][0].set_xlabel("t (s)")
    axes[2][1].set_xlabel("t (s)")
    fig.suptitle(f"{result.name}: MuJoCo robot against the ideal plant")
    return fig
