"""The files of a controller comparison: its table, Markdown, figures and report page.

A :class:`~omnictrl.experiments.compare.ComparisonResult` is data; this
module draws and writes it. :func:`write_comparison` writes
:data:`OUTPUT_FILES` into a folder; :func:`comparison_markdown` is the
summary ``omnictrl compare`` prints.

Example
-------
>>> import omnictrl
>>> from omnictrl.output.compare_report import comparison_markdown
>>> result = omnictrl.compare("paper-tight", ["blf-dsc", "no-aux"])  # doctest: +SKIP
>>> print(comparison_markdown(result, full=False))  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from ..analysis.metrics import METRIC_DOCS
from ..format import MISSING, format_number, format_param, format_value
from ..run.plants import RigidBodyPlant
from .page import Card, Figures, Note, Page, Table, Text

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..experiments.compare import ComparisonResult

__all__ = [
    "OUTPUT_FILES",
    "comparison_figures",
    "comparison_markdown",
    "comparison_page",
    "summary_table",
    "write_comparison",
]

#: Files :func:`write_comparison` produces.
OUTPUT_FILES: tuple[str, ...] = (
    "comparison.csv",
    "comparison.parquet",
    "comparison.md",
    "comparison_path.png",
    "comparison_errors.png",
    "comparison_torque.png",
    "report.html",
)

#: Metrics of the summary table: (header, metric key, per-axis).
_SUMMARY: tuple[tuple[str, str, bool], ...] = (
    ("IAE", "iae_total", False),
    ("ISE", "ise_total", False),
    ("ITAE", "itae_total", False),
    ("RMS last 10 s (x / y / θ)", "rms_error_last", True),
    ("max abs(q - q_r) (x / y / θ)", "tracking_error_max_abs", True),
    ("viol. rows", "true_violation_rows", False),
    ("viol. time (s)", "true_violation_time_s", False),
    ("own flag held", "own_constraint_held", False),
    ("saturated (%)", "sat_fraction", False),
    ("energy (N²m²s)", "control_energy", False),
    ("TV (N·m/s)", "chattering", False),
)


def summary_table(result: ComparisonResult) -> tuple[list[str], list[list[str]]]:
    """Header and formatted cells of the comparison's summary table.

    Parameters
    ----------
    result : ComparisonResult

    Returns
    -------
    headers : list of str
    cells : list of list of str
        One row per controller, in run order.
    """
    headers = ["controller", "status", *(h for h, _, _ in _SUMMARY), "µs/step"]
    cells = []
    for run in result.runs:
        m = run.metrics or {}
        row = [run.name, run.status]
        for _, key, _ in _SUMMARY:
            value = m.get(key)
            if key == "sat_fraction" and isinstance(value, float):
                value = 100.0 * value
            row.append(format_value(value, 3 if key.endswith("abs") else 4) if m else MISSING)
        row.append(format_number(run.us_per_step, 3))
        cells.append(row)
    return headers, cells


def comparison_page(result: ComparisonResult, figures: Mapping[str, Path] | None = None) -> Page:
    """The comparison's report page (also its Markdown summary).

    Parameters
    ----------
    result : ComparisonResult
    figures : mapping of str to Path, optional
        Figure stem -> PNG file, shown with their captions.

    Returns
    -------
    Page
    """
    from .compare_figures import CAPTIONS

    headers, cells = summary_table(result)
    ctrl = result.base.controller
    sim = result.base.sim
    plant = result.plant
    on = "" if isinstance(plant, RigidBodyPlant) else f" on {plant.description}"
    held = sum(not r.failed for r in result.runs)
    page = Page(
        title=f"Controller comparison: scenario “{result.scenario}”{on}",
        subtitle=(
            f"{format_number(sim.duration)} s at dt = {format_number(sim.dt)} s; "
            f"b1 = {format_param(ctrl.b1)}, b2 = {format_param(ctrl.b2)}; torque limits "
            f"{format_param(ctrl.tau_min)} … {format_param(ctrl.tau_max)} N·m"
        ),
        cards=[Card("held the bounds", f"{held} / {len(result.runs)}", held == len(result.runs))],
    )
    kinds = ("mono", "verdict", *["num"] * (len(headers) - 2))
    page.add(
        "Summary",
        Text(
            "Errors are the true errors q − q_r and V − V_r, scored against the "
            "scenario's bounds b1, b2 for every controller (the baselines do not "
            "enforce them). “own flag held”: the controller's own constraint_ok flag, "
            "computed on the errors it controls (e1 = q − q_r − β1 for the paper's "
            "controller). µs/step: wall time of the fastest simulation (with its log) "
            "per controller period."
        ),
        Table(headers, cells, kinds=kinds),
    )
    page.add(
        "Runs that did not hold",
        *(
            [Note(f"{r.name} — {r.status}: {r.note}") for r in result.failed]
            or [Text("Every controller held the bounds.")]
        ),
    )
    if figures:
        page.add("Figures", Figures(dict(figures), CAPTIONS))
    page.add(
        "Controllers",
        Table(
            ["controller", "kind", "description", "options set", "gains (from the scenario)"],
            [
                [
                    r.name,
                    r.spec.kind,
                    r.spec.description,
                    ", ".join(f"{k} = {format_param(v)}" for k, v in r.spec.settings.items())
                    or "the scenario's own",
                    ", ".join(
                        f"{k} = {format_param(v)}"
                        for k, v in r.spec.effective_parameters(result.base).items()
                    )
                    or MISSING,
                ]
                for r in result.runs
            ],
        ),
    )
    page.add(
        "Metrics",
        Table(["metric", "definition", "unit"], [[k, d, u] for k, (d, u) in METRIC_DOCS.items()]),
    )
    return page


def comparison_markdown(result: ComparisonResult, *, full: bool = True) -> str:
    """The comparison as Markdown.

    Parameters
    ----------
    result : ComparisonResult
    full : bool, optional
        Everything of the report page but its figures (default); with
        ``False`` only the summary table and the runs that did not hold.

    Returns
    -------
    str
    """
    if full:
        return comparison_page(result).to_markdown()
    headers, cells = summary_table(result)
    kinds = ("mono", "verdict", *["num"] * (len(headers) - 2))
    lines = [Table(headers, cells, kinds=kinds).markdown()]
    lines += [f"- {r.name} ({r.status}): {r.note}" for r in result.failed]
    return "\n".join(lines) + "\n"


def comparison_figures(result: ComparisonResult) -> dict[str, Figure]:
    """The overlay figures: ``comparison_path``, ``_errors`` and ``_torque``.

    Parameters
    ----------
    result : ComparisonResult

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    from .compare_figures import plot_errors, plot_paths, plot_torques

    return {
        "comparison_path": plot_paths(result),
        "comparison_errors": plot_errors(result),
        "comparison_torque": plot_torques(result),
    }


def write_comparison(result: ComparisonResult, folder: Path, *, dpi: int = 110) -> dict[str, Path]:
    """Write the comparison's files into an existing (temporary) folder.

    Parameters
    ----------
    result : ComparisonResult
    folder : Path
        Where to write.
    dpi : int, optional
        Resolution of the PNG figures, dots per inch.

    Returns
    -------
    dict of str to Path
        File name -> path, for every file of :data:`OUTPUT_FILES`.
    """
    from .files import write_table

    folder = Path(folder)
    write_table(result.to_frame(), folder, "comparison")
    (folder / "comparison.md").write_text(comparison_markdown(result), encoding="utf-8")
    pngs: dict[str, Path] = {}
    for stem, fig in comparison_figures(result).items():
        pngs[stem] = folder / f"{stem}.png"
        fig.savefig(pngs[stem], dpi=dpi)
    comparison_page(result, pngs).write(folder)
    return {name: folder / name for name in OUTPUT_FILES}
