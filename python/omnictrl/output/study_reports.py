"""The files of the studies: Monte Carlo, sweep and fault studies, drawn and written.

The studies (:mod:`omnictrl.experiments`) return data; this module turns
each into its report page (``*_page``, whose Markdown is the ``.md``
summary) and writes its folder (``write_*``: tables as CSV and Parquet,
the definition as JSON, the resolved scenario, figures, ``report.html``).

Example
-------
>>> import tempfile
>>> from pathlib import Path
>>> import omnictrl
>>> from omnictrl.output.study_reports import write_monte_carlo
>>> study = omnictrl.monte_carlo(  # doctest: +SKIP
...     "paper", ["plant.m=30%"], samples=20, overrides=["sim.duration=5"]
... )
>>> write_monte_carlo(study, Path(tempfile.mkdtemp()))  # doctest: +SKIP
['envelope.png', 'histograms.png', 'report.html', ...]
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from ..experiments.faults import NO_FAULT
from ..experiments.results import flat_metrics
from ..format import format_number, format_value
from .page import Card, Figures, Page, Table, Text

if TYPE_CHECKING:
    from ..experiments.faults import FaultStudy
    from ..experiments.montecarlo import StudyResult
    from ..experiments.sweep import SweepResult

__all__ = [
    "SHOWN_METRICS",
    "faults_markdown",
    "faults_page",
    "monte_carlo_markdown",
    "monte_carlo_page",
    "sweep_markdown",
    "sweep_page",
    "write_faults",
    "write_monte_carlo",
    "write_sweep",
]

#: Metrics of a sweep shown in its table and its figure, with their labels.
SHOWN_METRICS: dict[str, str] = {
    "rms_error_last_x": "RMS error x, last window (m)",
    "rms_error_last_y": "RMS error y, last window (m)",
    "rms_error_last_theta": "RMS error θ, last window (rad)",
    "margin_min": "smallest barrier margin",
    "sat_fraction": "time saturated (fraction)",
    "control_energy": "control energy (N²m²s)",
}


# ----------------------------------------------------------------------------
# Monte Carlo
# ----------------------------------------------------------------------------


def monte_carlo_page(study: StudyResult, figures: Mapping[str, Path] | None = None) -> Page:
    """A Monte Carlo study's report page (also its Markdown summary).

    Parameters
    ----------
    study : StudyResult
    figures : mapping of str to Path, optional
        Figure stem -> PNG file.

    Returns
    -------
    Page
    """
    frac, low, high = study.held_fraction()
    varied = ", ".join(v.describe() for v in study.variations) or "noise seed only"
    page = Page(
        title=f"Monte Carlo study of “{study.base.name}”",
        subtitle=f"{study.n} samples, seed {study.seed}; varied: {varied}",
        cards=[
            Card(
                "held the bounds",
                f"{100 * frac:.1f} % ({100 * low:.1f}–{100 * high:.1f} %, 95 % Wilson)",
                frac == 1.0,
            ),
            *(Card(s, str(n)) for s, n in study.counts().items() if n),
        ],
        footer=study.command(),
    )
    page.add(
        "Outcomes",
        Table(["status", "samples"], [[s, str(n)] for s, n in study.counts().items()]),
    )
    stats = ("mean", "std", "min", "p05", "p50", "p95", "max")
    rows = [
        [str(key), *(format_number(row[c]) for c in stats), str(int(row["n"]))]
        for key, row in study.summary().iterrows()
    ]
    page.add(
        "Metrics over the samples that ran",
        Table(["metric", *stats, "n"], rows, kinds=("mono", *["num"] * 8)),
    )
    failures = [o for o in study.results.outcomes if o.metrics is None][:20]
    if failures:
        page.add(
            "Samples that did not run",
            Text(bullets=[f"sample {o.label} ({o.status}): {o.note}" for o in failures]),
        )
    if figures:
        page.add("Figures", Figures(dict(figures)))
    return page


def monte_carlo_markdown(study: StudyResult) -> str:
    """The outcome counts and the metric distribution as Markdown (``summary.md``)."""
    return monte_carlo_page(study).to_markdown()


def write_monte_carlo(study: StudyResult, folder: Path) -> list[str]:
    """Write a Monte Carlo study's files into an existing (temporary) folder.

    ``samples.csv``, ``samples.parquet``, ``summary.csv``, ``summary.md``,
    ``study.json``, ``scenario.toml`` (the nominal scenario, resolved),
    ``envelope.png``, ``histograms.png``, ``scatter.png`` and
    ``report.html``.

    Parameters
    ----------
    study : StudyResult
    folder : Path
        Where to write.

    Returns
    -------
    list of str
        The names of the files in the folder.
    """
    from .files import save_figures, write_json, write_table
    from .study_figures import plot_envelope, plot_histograms, plot_scatter

    folder = Path(folder)
    write_table(study.samples(), folder, "samples")
    study.summary().to_csv(folder / "summary.csv", index_label="metric")
    (folder / "summary.md").write_text(monte_carlo_markdown(study), encoding="utf-8")
    write_json(folder / "study.json", study.definition() | {"counts": study.counts()})
    (folder / "scenario.toml").write_text(study.base.to_toml(), encoding="utf-8")
    figures = save_figures(
        folder,
        {
            "envelope": lambda: plot_envelope(study),
            "histograms": lambda: plot_histograms(study),
            "scatter": lambda: plot_scatter(study),
        },
    )
    monte_carlo_page(study, figures).write(folder)
    return sorted(p.name for p in folder.iterdir())


# ----------------------------------------------------------------------------
# sweeps
# ----------------------------------------------------------------------------


def sweep_page(result: SweepResult, figures: Mapping[str, Path] | None = None) -> Page:
    """A sweep's report page (also its Markdown summary).

    Parameters
    ----------
    result : SweepResult
    figures : mapping of str to Path, optional
        Figure stem -> PNG file.

    Returns
    -------
    Page
    """
    counts = result.counts()
    headers = [a.field for a in result.axes] + ["status", *SHOWN_METRICS.values()]
    rows = []
    for o in result.results.outcomes:
        cells = [a.label(o.variant.columns[a.field]) for a in result.axes] + [o.status]
        flat = flat_metrics(o.metrics)
        cells += [format_value(flat.get(k)) for k in SHOWN_METRICS]
        rows.append(cells)
    kinds = ["mono"] * len(result.axes) + ["verdict"] + ["num"] * len(SHOWN_METRICS)
    notes = [f"{o.label} ({o.status}): {o.note}" for o in result.results.outcomes if o.note][:50]
    page = Page(
        title=f"Sweep of “{result.base.name}”",
        subtitle=f"{len(result.results)} points over "
        + " × ".join(f"{a.field} ({len(a.values)})" for a in result.axes),
        cards=[Card(s, str(n), s == "held" if n else None) for s, n in counts.items() if n],
        footer=result.command(),
    )
    page.add("Points", Table(headers, rows, kinds=kinds))
    if notes:
        page.add("Notes", Text(bullets=notes))
    if figures:
        page.add("Figures", Figures(dict(figures)))
    return page


def sweep_markdown(result: SweepResult) -> str:
    """A sweep's summary as Markdown (the same content as its report page)."""
    return sweep_page(result).to_markdown()


def write_sweep(result: SweepResult, folder: Path) -> None:
    """Write a sweep's files into an existing (temporary) folder.

    ``sweep.csv``, ``sweep.parquet``, ``sweep.md``, ``sweep.json``,
    ``scenario.toml``, ``sweep.png`` and ``report.html``.

    Parameters
    ----------
    result : SweepResult
    folder : Path
        Where to write.
    """
    from .files import save_figures, write_json, write_table
    from .study_figures import plot_sweep

    folder = Path(folder)
    write_table(result.table(), folder, "sweep")
    (folder / "sweep.md").write_text(sweep_markdown(result), encoding="utf-8")
    write_json(folder / "sweep.json", result.definition())
    (folder / "scenario.toml").write_text(result.base.to_toml(), encoding="utf-8")
    figures = save_figures(folder, {"sweep": lambda: plot_sweep(result, SHOWN_METRICS)})
    sweep_page(result, figures).write(folder)


# ----------------------------------------------------------------------------
# fault studies
# ----------------------------------------------------------------------------


def faults_page(study: FaultStudy, figures: Mapping[str, Path] | None = None) -> Page:
    """A fault study's report page (also its Markdown summary).

    The heat maps lead; then one table with a row per fault and size and a
    column per controller (the share of runs that held the bounds and the
    peak error). Every cell's other figures (interval, recovery, flags,
    saturation) are in ``faults.csv``.

    Parameters
    ----------
    study : FaultStudy
    figures : mapping of str to Path, optional
        Figure stem -> PNG file.

    Returns
    -------
    Page
    """
    cells = study.cells()
    controllers = list(dict.fromkeys(cells["controller"]))
    table: dict[tuple[str, float, str], dict[str, str]] = {}
    for r in cells.itertuples():
        peak = format_value(r.peak_error_m)
        text = "not run" if r.runs == r.not_run else f"{100 * r.hold_rate:.0f} % · {peak} m"
        table.setdefault((r.fault, r.size, r.unit), {})[r.controller] = text
    rows = [
        [fault, f"{format_value(size)} {unit}".strip() if fault != NO_FAULT else "—"]
        + [by_controller.get(c, "") for c in controllers]
        for (fault, size, unit), by_controller in table.items()
    ]
    kinds = ["mono", "num"] + ["num"] * len(controllers)
    notes = [f"{o.label} ({o.status}): {o.note}" for o in study.results.outcomes if o.note][:40]
    counts = study.counts()
    page = Page(
        title=f"Faults on “{study.base.name}”",
        subtitle=(
            f"{len(study.faults)} faults × {len(study.controllers)} controllers, "
            f"{study.samples} runs per cell, from t = {study.start:g} s, "
            f"on the {study.plant.name} plant"
        ),
        cards=[Card(s, str(n), s == "held" if n else None) for s, n in counts.items() if n],
        footer=study.command(),
    )
    if figures:
        page.add("Heat maps", Figures(dict(figures)))
    page.add(
        "How to read it",
        Text(
            "Each cell: held · peak. held: the share of runs whose true errors stayed "
            "inside the bounds |q - q_r| < b1 and |V - V_r| < b2 all along. peak: the "
            "median over the runs of the largest |q_i - q_r,i| from the fault's start "
            "on. faults.csv has every cell's 95 % Wilson interval of the share, its "
            f"recovery time (until every axis stays within {study.band:g} of the "
            "reference for good), the runs whose controller raised its own constraint "
            "flag (on what it measured) and the share of periods with a wheel at its "
            "torque limit; runs.csv has every run."
        ),
    )
    page.add("Hold rate and peak error", Table(["fault", "size", *controllers], rows, kinds=kinds))
    if notes:
        page.add("Notes", Text(bullets=notes))
    return page


def faults_markdown(study: FaultStudy) -> str:
    """A fault study's summary as Markdown (the content of its report page)."""
    return faults_page(study).to_markdown()


def write_faults(study: FaultStudy, folder: Path) -> None:
    """Write a fault study's files into an existing (temporary) folder.

    ``faults.csv`` and ``.parquet`` (one row per cell), ``runs.csv`` and
    ``.parquet`` (one row per run), ``faults.md``, ``faults.json``,
    ``scenario.toml``, ``heatmaps.png`` and ``report.html``.

    Parameters
    ----------
    study : FaultStudy
    folder : Path
        Where to write.
    """
    from .files import save_figures, write_json, write_table
    from .study_figures import plot_fault_heatmaps

    folder = Path(folder)
    write_table(study.cells(), folder, "faults")
    write_table(study.runs(), folder, "runs")
    (folder / "faults.md").write_text(faults_markdown(study), encoding="utf-8")
    write_json(folder / "faults.json", study.definition())
    (folder / "scenario.toml").write_text(study.base.to_toml(), encoding="utf-8")
    figures = save_figures(folder, {"heatmaps": lambda: plot_fault_heatmaps(study.cells())})
    faults_page(study, figures).write(folder)
