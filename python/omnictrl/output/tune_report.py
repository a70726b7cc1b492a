"""The files of a tuning study: its trials, Pareto front, scenarios, figures and report.

A :class:`~omnictrl.experiments.tuning.TuneResult` is data; this module
writes it (:func:`write_tune`) and builds its report page
(:func:`tune_page`, whose Markdown is :func:`tune_markdown`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from ..experiments.tuning.spec import SUMMARY_METRICS
from ..format import format_number
from .page import Card, Figures, Page, Table, Text

if TYPE_CHECKING:
    from ..experiments.tuning import TuneResult

__all__ = ["tune_markdown", "tune_page", "write_tune"]


def tune_page(result: TuneResult, figures: Mapping[str, Path] | None = None) -> Page:
    """The study's report page (also its Markdown summary).

    Parameters
    ----------
    result : TuneResult
    figures : mapping of str to Path, optional
        Figure stem -> PNG file.

    Returns
    -------
    Page
    """
    definition = result.definition
    frame = result.to_pandas()
    front = result.front()
    n_feasible = result.n_feasible()
    params = [p.name for p in definition.params]
    metrics = [o.metric for o in result.objectives]
    robust = ", ".join(v.describe() for v in definition.robust) or "none"
    cards = [
        Card("trials", str(len(frame))),
        Card("feasible", str(n_feasible), n_feasible > 0),
        Card("on the front", str(len(front))),
    ]
    base_row = next((r for r in result.references if r["kind"] == "base"), None)
    if not front.empty and base_row is not None:
        first = metrics[0]
        tuned = float(result.best(first)[first])
        given = float(base_row[first])
        if math.isfinite(given) and tuned != 0.0:
            cards.append(Card(f"{first}: as given / tuned", f"{given / tuned:.3g}×"))
    page = Page(
        title=f"Tuning study of “{result.base.name}”",
        subtitle=(
            f"{len(frame)} trials ({definition.sampler}), "
            f"{definition.robust_samples} robust samples ({robust}), seed "
            f"{definition.seed}; {result.elapsed_s:.0f} s on {result.executor}"
        ),
        cards=cards,
        footer=definition.command(result.trials_requested),
    )
    rule = (
        "every run held its bounds (nominal and every robust sample)"
        if definition.hold_rate is None
        else f"the 95 % Wilson lower bound of the hold rate is at least {definition.hold_rate:g}"
    )
    page.add(
        "What was searched",
        Text(
            bullets=[
                *(f"{p.describe()}" for p in definition.params),
                f"objectives: {', '.join(o.describe() for o in result.objectives)} "
                f"({definition.aggregate} over the robust samples)",
                f"a trial is feasible when {rule}",
            ]
        ),
    )
    comparison = result.comparison()
    if not comparison.empty:
        summary = [f"{SUMMARY_METRICS[k][0]}_{k}" for k in SUMMARY_METRICS]
        shown = [*metrics, *(c for c in summary if c.split("_", 1)[1] not in metrics)]
        headers = ["", *shown, "hold rate"]
        rows = [
            [
                str(r["label"]),
                *(format_number(float(r.get(c, math.nan))) for c in shown),
                f"{100.0 * float(r['hold_rate']):.1f} %",
            ]
            for _, r in comparison.iterrows()
        ]
        page.add(
            "Tuned against the references, on the same samples",
            Table(headers, rows, kinds=("text", *["num"] * (len(shown) + 1))),
        )
    if not front.empty:
        headers = ["trial", *params, *metrics, "hold rate", "file"]
        rows = [
            [
                str(int(r["trial"])),
                *(format_number(float(r[c])) for c in params + metrics),
                f"{100.0 * float(r['hold_rate']):.1f} %",
                f"pareto/{i:03d}.toml",
            ]
            for i, (_, r) in enumerate(front.iterrows())
        ]
        page.add(
            "Pareto front (feasible trials)",
            Table(
                headers,
                rows,
                kinds=("num", *["num"] * (len(params) + len(metrics) + 1), "mono"),
            ),
        )
    else:
        page.add("Pareto front", Text("No trial was feasible: the front is empty."))
    if figures:
        page.add("Figures", Figures(dict(figures)))
    return page


def tune_markdown(result: TuneResult) -> str:
    """The report's tables as Markdown.

    Parameters
    ----------
    result : TuneResult

    Returns
    -------
    str
    """
    return str(tune_page(result).to_markdown())


def write_tune(result: TuneResult, folder: Path) -> list[str]:
    """Write the study's files into an existing (temporary) folder.

    ``trials.csv`` and ``.parquet``, ``pareto.csv``, ``pareto/NNN.toml``
    (one runnable scenario per front point, in the order of
    ``pareto.csv``), ``references.csv``, ``comparison.csv``,
    ``summary.md``, ``tune.json``, ``scenario.toml`` (the base, resolved),
    ``front.png``, ``convergence.png``, ``importance.png`` and
    ``report.html``.

    Parameters
    ----------
    result : TuneResult
    folder : Path
        Where to write.

    Returns
    -------
    list of str
        The names of the files in the folder.
    """
    from .files import save_figures, write_json, write_table
    from .tune_figures import plot_convergence, plot_front, plot_importance

    folder = Path(folder)
    write_table(result.to_pandas(), folder, "trials")
    front = result.front()
    (folder / "pareto").mkdir()
    files = []
    for i, (_, row) in enumerate(front.iterrows()):
        name = f"pareto/{i:03d}.toml"
        text = result.scenario(int(row["trial"])).to_toml(
            header=[f"Pareto point {i} of a tuning study of {result.base.name}"]
        )
        (folder / name).write_text(text, encoding="utf-8")
        files.append(name)
    front.assign(file=files).to_csv(folder / "pareto.csv", index=False)
    result.references_frame().to_csv(folder / "references.csv", index=False)
    result.comparison().to_csv(folder / "comparison.csv", index=False)
    (folder / "summary.md").write_text(tune_markdown(result), encoding="utf-8")
    write_json(folder / "tune.json", result.definition_dict())
    (folder / "scenario.toml").write_text(result.base.to_toml(), encoding="utf-8")
    figures = save_figures(
        folder,
        {
            "front": lambda: plot_front(result),
            "convergence": lambda: plot_convergence(result),
            "importance": lambda: plot_importance(result),
        },
    )
    tune_page(result, figures).write(folder)
    return sorted(p.name for p in folder.iterdir())
