"""The report of one run: its files and its page.

:func:`write_run` writes every file of ``omnictrl run``; :func:`run_page`
builds its report (claims, metrics, figures, the full resolved scenario and
the model constants) on the one page writer, :mod:`omnictrl.output.page`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..analysis.claims import CLAIM_STATEMENTS, Claim, check_claims
from ..analysis.metrics import METRIC_DOCS, Metrics, MetricValue, ResultLike
from ..format import format_number, format_value, labelled
from .page import Card, Figures, Note, Page, Table, parameter_table

__all__ = ["FIGURE_CAPTIONS", "MODEL_CONSTANTS", "run_page", "write_html", "write_run"]

_AXIS_LABELS = ("x", "y", "θ")
_WHEEL_LABELS = ("wheel 1", "wheel 2", "wheel 3")

#: figure stem -> caption used by :func:`write_html`.
FIGURE_CAPTIONS: dict[str, str] = {
    "fig2_path": "Fig. 2 — path of the robot in the plane against the reference.",
    "fig3_pose": "Fig. 3 — pose q against the reference q_r.",
    "fig4_velocity": "Fig. 4 — body-frame velocity V against V_r = S(θ)ᵀ q_r'.",
    "fig5_errors": (
        "Fig. 5 — position error e1 (with the true error q - q_r) and velocity "
        "error e2, with the barrier bounds ±b1, ±b2."
    ),
    "fig6_surface": (
        "Fig. 6 — dynamic-surface output ξ1' (the differentiator's estimate of "
        "α') against a finite-difference derivative of α."
    ),
    "fig7_torque": "Fig. 7 — applied torque sat(τ) per wheel (shaded: saturated).",
}

_ERROR_NOTE = (
    "The barrier guarantees |e1_i| < b1_i for e1 = q - q_r - β1, where β1 is the "
    "auxiliary state that absorbs the effect of torque saturation. The error a "
    "user cares about is the true tracking error q - q_r. The two agree only "
    "while β1 is small: when saturation is active for long, β1 can grow and the "
    "robot can be far from the reference while e1 still sits inside its bound. "
    "This report therefore shows both: the e1 claims and metrics, and the "
    "true-error metrics (tracking_error_max_abs, rms_error_last, iae), which "
    "the settling claim is decided on. Fig. 5 overlays q - q_r on e1."
)


#: Model constants a run reports (``SimResult.info``): key -> (shown name, unit, meaning).
#: The input gains are named ``input_gain_*`` so that they cannot be read as the
#: error bounds ``controller.b1`` / ``controller.b2``.
MODEL_CONSTANTS: dict[str, tuple[str, str, str]] = {
    "a1": ("damping_a1", "1/s", "translational viscous damping of model (5)"),
    "a2": ("coriolis_a2", "-", "coefficient of the Coriolis term F(V) of (5)"),
    "a3": ("damping_a3", "1/s", "rotational viscous damping of model (5)"),
    "b1": ("input_gain_b1", "1/(kg m)", "input gain of B, rows 1-2 (5); not the bound b1"),
    "b2": ("input_gain_b2", "1/(kg m^2)", "input gain of B, row 3 (5); not the bound b2"),
    "B": ("B", "-", "input matrix of the simulated plant (5)"),
    "B_model": ("B_model", "-", "input matrix of the controller's nominal model"),
    "n_steps": ("n_steps", "-", "controller periods simulated"),
    "dt": ("dt", "s", "controller period"),
}


def _metric_text(name: str, value: MetricValue) -> str:
    if isinstance(value, list) and len(value) == 3:
        per_wheel = name.startswith("tau") or name.endswith("_wheel")
        return labelled(value, _WHEEL_LABELS if per_wheel else _AXIS_LABELS)
    if name.startswith("first_") and value is None:
        return "none"
    return format_value(value)


def _metrics_table(metrics: Mapping[str, MetricValue]) -> Table:
    names = [n for n in METRIC_DOCS if n in metrics]
    names += [n for n in metrics if n not in METRIC_DOCS]
    rows = []
    for name in names:
        desc, unit = METRIC_DOCS.get(name, ("", ""))
        rows.append([name, _metric_text(name, metrics[name]), unit, desc])
    return Table(["metric", "value", "unit", "description"], rows, kinds=("mono", "num"))


def _claims_table(claims: Sequence[Claim]) -> Table:
    rows = [
        [c.name, CLAIM_STATEMENTS.get(c.name, ""), "PASS" if c.passed else "FAIL", c.detail]
        for c in claims
    ]
    return Table(
        ["claim", "statement", "result", "measured"],
        rows,
        kinds=("mono", "text", "verdict", "text"),
    )


def _constants_table(info: Mapping[str, Any]) -> Table:
    rows = []
    for key, value in info.items():
        if key.startswith("first_"):
            continue
        shown, unit, meaning = MODEL_CONSTANTS.get(key, (key, "", ""))
        if isinstance(value, list) and value and isinstance(value[0], list):
            text = "; ".join(" ".join(format_number(v) for v in row) for row in value)
        else:
            text = format_value(value)
        rows.append([shown, text, unit, meaning])
    return Table(["quantity", "value", "unit", "meaning"], rows, kinds=("mono", "num"))


def run_page(
    result: ResultLike,
    metrics: Metrics | Mapping[str, MetricValue],
    figures: Mapping[str, Path],
    *,
    scenario: Any = None,
    claims: Sequence[Claim] | None = None,
    title: str | None = None,
    sections: Sequence[tuple[str, Any]] = (),
) -> Page:
    """The report page of one run.

    Parameters
    ----------
    result : ResultLike
        The run (its ``name``, ``params`` and ``info``).
    metrics : Mapping
        Its metrics.
    figures : Mapping of str to Path
        Figure stem -> PNG file.
    scenario : Scenario, optional
        The resolved scenario: its every field is listed (default the
        core configuration of the result).
    claims : sequence of Claim, optional
        Default :func:`~omnictrl.analysis.claims.check_claims`.
    title : str, optional
        Default ``"omnictrl report — <scenario name>"``.
    sections : sequence of (str, blocks), optional
        Extra sections before the figures (a run on another plant adds its
        comparison): a heading and a block, a list of blocks, or a string
        (a paragraph).

    Returns
    -------
    Page
    """
    from .page import Text

    claims = list(claims) if claims is not None else check_claims(result, metrics)
    n_pass = sum(c.passed for c in claims)
    held = metrics.get("constraint_held")
    true_held = metrics.get("true_bounds_held")
    sat = metrics.get("sat_fraction")
    page = Page(
        title=title if title is not None else f"omnictrl report — {result.name}",
        subtitle=f"scenario {result.name}",
        cards=[
            Card("claims passed", f"{n_pass} / {len(claims)}", n_pass == len(claims)),
            Card(
                "barrier bounds (e1, e2)",
                format_number(held),
                held if isinstance(held, bool) else None,
            ),
            Card(
                "true bounds (q - q_r, V - V_r)",
                format_number(true_held),
                true_held if isinstance(true_held, bool) else None,
            ),
            Card("simulated time", f"{format_number(metrics.get('duration_s'))} s"),
            Card(
                "saturated",
                f"{format_number(100.0 * sat if isinstance(sat, float) else None)} % of the time",
            ),
        ],
    )
    page.add("Claims", _claims_table(claims))
    page.add("Position error: e1 versus q - q_r", Note(_ERROR_NOTE))
    page.add("Metrics", _metrics_table(metrics))
    for heading, blocks in sections:
        if isinstance(blocks, str):
            page.add(heading, Text(blocks))
        elif isinstance(blocks, list | tuple):
            page.add(heading, *blocks)
        else:
            page.add(heading, blocks)
    page.add("Figures", Figures(figures, FIGURE_CAPTIONS))
    params = scenario.to_dict() if scenario is not None else result.params
    page.add("Scenario parameters (resolved)", parameter_table(params))
    info = getattr(result, "info", None)
    if isinstance(info, Mapping) and info:
        page.add("Model constants", _constants_table(info))
    return page


def write_html(
    result: ResultLike,
    metrics: Metrics | Mapping[str, MetricValue],
    figures: Mapping[str, Path],
    path: str | Path,
    **options: Any,
) -> None:
    """Write the report page of one run (see :func:`run_page`) to ``path``.

    Parameters
    ----------
    result : ResultLike
        The run.
    metrics : Mapping
        Its metrics.
    figures : Mapping of str to Path
        Figure stem -> PNG file.
    path : str or Path
        Output file; parent folders are created.
    **options
        ``scenario``, ``claims``, ``title``, ``sections`` of :func:`run_page`.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(run_page(result, metrics, figures, **options).to_html(), encoding="utf-8")


def write_run(
    directory: Path,
    *,
    scenario: Any,
    result: ResultLike,
    metrics: Metrics | Mapping[str, MetricValue],
    claims: Sequence[Claim],
    header: Sequence[str] = (),
    log_stride: int = 1,
) -> dict[str, Path]:
    """Write the files of one run into an existing directory.

    ``scenario.toml``, ``trajectory.csv``, ``trajectory.parquet``,
    ``metrics.json``, ``claims.json``, the six figures and ``report.html``;
    a result with a ``write_extras(directory, figures)`` method (a run on
    another plant) adds its own files and report sections, and its
    ``report_title`` titles the report.

    Parameters
    ----------
    directory : Path
        Where to write (``omnictrl run`` passes a temporary directory that
        is moved into place afterwards).
    scenario : Scenario
        The resolved scenario (written with ``to_toml(header=header)``).
    result : ResultLike
        The run; needs ``to_pandas()`` besides the analysis members.
    metrics : Mapping
        Its metrics (:func:`omnictrl.metrics.compute`).
    claims : sequence of Claim
        Its claims (:func:`check_claims`).
    header : sequence of str, optional
        Comment lines at the top of ``scenario.toml``.
    log_stride : int, optional
        Trajectory files hold every ``log_stride``-th row (1: every row, the
        default; 0: no trajectory files). Metrics and figures always use
        every row.

    Returns
    -------
    dict of str to Path
        File name -> path of every file written here (not the extras').
    """
    from . import figures as plots
    from .files import write_json

    files: dict[str, Path] = {}

    def put(name: str) -> Path:
        files[name] = directory / name
        return files[name]

    put("scenario.toml").write_text(scenario.to_toml(header=header), encoding="utf-8")
    if log_stride > 0:
        frame = result.to_pandas()  # type: ignore[attr-defined]
        if log_stride > 1:
            frame = frame.iloc[::log_stride]
        frame.to_csv(put("trajectory.csv"), index=False)
        frame.to_parquet(put("trajectory.parquet"), index=False)
    write_json(put("metrics.json"), metrics)
    write_json(
        put("claims.json"),
        [{"name": c.name, "passed": bool(c.passed), "detail": c.detail} for c in claims],
    )
    figures: dict[str, Path] = dict(plots.save_all(result, directory))
    files.update({f"{stem}.png": path for stem, path in figures.items()})
    extras = getattr(result, "write_extras", None)
    sections = extras(directory, figures) if callable(extras) else ()
    title = getattr(result, "report_title", None)
    write_html(
        result,
        metrics,
        figures,
        put("report.html"),
        scenario=scenario,
        claims=claims,
        title=title,
        sections=sections,
    )
    return files
