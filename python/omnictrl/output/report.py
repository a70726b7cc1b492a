"""Checks of the paper's claims and a self-contained HTML report.

:func:`check_claims` turns a run and its metrics (:func:`omnictrl.metrics.compute`)
into a list of :class:`Claim`, each with the number it was decided on.
:func:`write_html` writes one HTML file with the metrics, the claims, the
figures (embedded as base64 PNG) and the scenario parameters; it has inline
CSS and no external resources, so it can be mailed or archived as is.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import (
    METRIC_DOCS,
    Metrics,
    MetricValue,
    ResultLike,
    controller_limits,
)

__all__ = [
    "CLAIM_STATEMENTS",
    "DEFAULT_SETTLE_TOL",
    "FIGURE_CAPTIONS",
    "Claim",
    "check_claims",
    "markdown_page",
    "table_html",
    "write_html",
    "write_run",
]

#: Default settling band: RMS of q_i - q_r,i over the trailing window (m, m, rad).
DEFAULT_SETTLE_TOL = 0.05

_AXIS_LABELS = ("x", "y", "θ")
_WHEEL_LABELS = ("1", "2", "3")

#: claim name -> the statement it checks.
CLAIM_STATEMENTS: dict[str, str] = {
    "e1_bound": "|e1_i| < b1_i on every axis for all t (position barrier).",
    "e2_bound": "|e2_i| < b2_i on every axis for all t (velocity barrier).",
    "torque_limits": "tau_min_i ≤ sat(tau_i) ≤ tau_max_i on every wheel for all t.",
    "settling": (
        "The true error q - q_r settles into a small band near zero: its RMS "
        "over the trailing window is below the tolerance on every axis."
    ),
}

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


@dataclass(frozen=True)
class Claim:
    """The outcome of one checked claim.

    Attributes
    ----------
    name : str
        Short identifier (a key of :data:`CLAIM_STATEMENTS`).
    passed : bool
        Whether the claim holds on the run.
    detail : str
        The measured numbers the decision rests on.
    """

    name: str
    passed: bool
    detail: str


# ----------------------------------------------------------------------------
# formatting
# ----------------------------------------------------------------------------


def _num(value: Any) -> str:
    """Format one number compactly (4 significant digits)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.4g}"


def _labelled(values: Sequence[Any], labels: Sequence[str]) -> str:
    """Format a 3-list as ``label value`` pairs."""
    return ", ".join(f"{lab} {_num(v)}" for lab, v in zip(labels, values, strict=True))


def _as_floats(value: MetricValue, *, name: str) -> list[float]:
    """A per-axis metric as a list of floats (``None`` -> NaN)."""
    if not isinstance(value, list):
        msg = f"metric {name!r} must be a list of 3 values, got {value!r}"
        raise TypeError(msg)
    return [math.nan if v is None else float(v) for v in value]


def _format_metric(name: str, value: MetricValue) -> str:
    """Format one metric value for the report table."""
    if isinstance(value, list):
        per_wheel = name.startswith("tau") or name.endswith("_wheel")
        labels = [f"{lab}:" for lab in (_WHEEL_LABELS if per_wheel else _AXIS_LABELS)]
        return _labelled(value, labels) if len(value) == 3 else ", ".join(map(_num, value))
    if name.startswith("first_") and value is None:
        return "none"
    return _num(value)


def _format_param(value: Any) -> str:
    """Format a scenario parameter (numbers, strings, nested lists)."""
    if isinstance(value, str):
        return value
    if value is None:
        return "None"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_format_param(v) for v in value) + "]"
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | float | np.number):
        return f"{value:g}"
    return str(value)


def _flatten(params: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Flatten nested mappings into ``("a.b.c", value)`` pairs."""
    for key, value in params.items():
        full = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flatten(value, prefix=f"{full}.")
        else:
            yield full, value


# ----------------------------------------------------------------------------
# claims
# ----------------------------------------------------------------------------


def _bound_claim(
    *,
    name: str,
    peaks: list[float],
    bound: np.ndarray,
    symbol: str,
    unit: str,
    first_violation: MetricValue,
) -> Claim:
    """Decide ``max|e_i| < b_i`` on every axis."""
    ok = [math.isfinite(p) and p < b for p, b in zip(peaks, bound, strict=True)]
    ratio = [p / b if b > 0.0 else math.nan for p, b in zip(peaks, bound, strict=True)]
    detail = (
        f"max |{symbol}| = ({_labelled(peaks, _AXIS_LABELS)}) {unit} "
        f"vs {symbol.replace('e', 'b')} = ({_labelled(bound, _AXIS_LABELS)}); "
        f"peak / bound = ({_labelled(ratio, _AXIS_LABELS)})"
    )
    if not all(ok):
        axes = ", ".join(lab for lab, good in zip(_AXIS_LABELS, ok, strict=True) if not good)
        detail += f"; bound crossed on {axes}"
        if isinstance(first_violation, float):
            detail += f"; first constraint violation at t = {first_violation:.4g} s"
    return Claim(name=name, passed=all(ok), detail=detail)


def check_claims(
    result: ResultLike,
    metrics: Mapping[str, MetricValue],
    *,
    settle_tol: float | Sequence[float] = DEFAULT_SETTLE_TOL,
) -> list[Claim]:
    """Check the paper's claims on one run.

    Parameters
    ----------
    result : ResultLike
        The simulation result; supplies the bounds ``b1``, ``b2`` and the
        torque limits of ``params["controller"]``.
    metrics : Mapping
        Its metrics, as returned by :func:`omnictrl.metrics.compute`.
    settle_tol : float or sequence of 3 floats, optional
        Settling band (m, m, rad): the claim holds when the RMS of
        ``q_i - q_r,i`` over the trailing window (``rms_error_last``) is
        strictly below it on every axis. Default 0.05.

    Returns
    -------
    list of Claim
        ``e1_bound`` (``|e1_i| < b1_i`` for all t), ``e2_bound``
        (``|e2_i| < b2_i``), ``torque_limits`` (``tau_min_i <= sat(tau_i) <=
        tau_max_i``) and ``settling``, in that order.
    """
    lim = controller_limits(result)
    tol = np.broadcast_to(np.asarray(settle_tol, dtype=np.float64), (3,))
    first = metrics.get("first_violation_t")
    claims = [
        _bound_claim(
            name="e1_bound",
            peaks=_as_floats(metrics["e1_max_abs"], name="e1_max_abs"),
            bound=lim["b1"],
            symbol="e1",
            unit="m, m, rad",
            first_violation=first,
        ),
        _bound_claim(
            name="e2_bound",
            peaks=_as_floats(metrics["e2_max_abs"], name="e2_max_abs"),
            bound=lim["b2"],
            symbol="e2",
            unit="m/s, m/s, rad/s",
            first_violation=first,
        ),
    ]

    lo = _as_floats(metrics["tau_min_observed"], name="tau_min_observed")
    hi = _as_floats(metrics["tau_max_observed"], name="tau_max_observed")
    ok = [
        math.isfinite(a) and math.isfinite(b) and a >= tmin and b <= tmax
        for a, b, tmin, tmax in zip(lo, hi, lim["tau_min"], lim["tau_max"], strict=True)
    ]
    detail = (
        "sat(tau) range per wheel: "
        + "; ".join(
            f"{w}: [{_num(a)}, {_num(b)}] within [{_num(tmin)}, {_num(tmax)}]"
            if good
            else f"{w}: [{_num(a)}, {_num(b)}] OUTSIDE [{_num(tmin)}, {_num(tmax)}]"
            for w, a, b, tmin, tmax, good in zip(
                _WHEEL_LABELS, lo, hi, lim["tau_min"], lim["tau_max"], ok, strict=True
            )
        )
        + " N·m"
    )
    sat = metrics.get("sat_fraction")
    if isinstance(sat, float):
        detail += f"; saturated {100.0 * sat:.3g} % of the time"
    claims.append(Claim(name="torque_limits", passed=all(ok), detail=detail))

    rms = _as_floats(metrics["rms_error_last"], name="rms_error_last")
    window = metrics.get("rms_window_s")
    good = [math.isfinite(r) and r < tl for r, tl in zip(rms, tol, strict=True)]
    win = f"last {_num(window)} s" if isinstance(window, float) else "trailing window"
    detail = (
        f"RMS of q - q_r over the {win} = ({_labelled(rms, _AXIS_LABELS)}) m, m, rad "
        f"vs tolerance ({_labelled(tol, _AXIS_LABELS)})"
    )
    peak = metrics.get("tracking_error_max_abs")
    if isinstance(peak, list):
        detail += f"; peak |q - q_r| over the run ({_labelled(peak, _AXIS_LABELS)})"
    claims.append(Claim(name="settling", passed=all(good), detail=detail))
    return claims


# ----------------------------------------------------------------------------
# HTML
# ----------------------------------------------------------------------------

_CSS = """
:root { --fg: #1d2330; --muted: #5b6577; --line: #dde2ea; --accent: #0b5cad;
        --pass-bg: #e6f4ea; --pass-fg: #1e6b34; --fail-bg: #fde8e7; --fail-fg: #a3231b; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto,
       "Helvetica Neue", Arial, sans-serif; color: var(--fg); background: #f6f7f9; }
main { max-width: 1180px; margin: 0 auto; padding: 28px 32px 48px; background: #fff;
       box-shadow: 0 0 0 1px var(--line); }
h1 { font-size: 26px; margin: 0 0 4px; }
h2 { font-size: 19px; margin: 34px 0 10px; padding-bottom: 4px;
     border-bottom: 2px solid var(--line); }
p.sub { color: var(--muted); margin: 0 0 18px; }
.summary { display: flex; flex-wrap: wrap; gap: 12px; margin: 16px 0 6px; }
.card { border: 1px solid var(--line); border-radius: 8px; padding: 10px 16px; min-width: 170px; }
.card .k { color: var(--muted); font-size: 12px; text-transform: uppercase; letter-spacing: .04em; }
.card .v { font-size: 20px; font-weight: 600; }
table { border-collapse: collapse; width: 100%; font-size: 14px; }
th, td { text-align: left; vertical-align: top; padding: 6px 10px;
         border-bottom: 1px solid var(--line); }
th { background: #f0f3f7; font-weight: 600; }
td.num, td.mono { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
                  font-size: 13px; word-break: break-word; }
td.pass, span.pass { background: var(--pass-bg); color: var(--pass-fg); font-weight: 700; }
td.fail, span.fail { background: var(--fail-bg); color: var(--fail-fg); font-weight: 700; }
span.pass, span.fail { padding: 1px 8px; border-radius: 4px; }
td.unit { white-space: nowrap; color: var(--muted); }
.note { border-left: 4px solid var(--accent); background: #eef4fb; padding: 10px 16px;
        margin: 10px 0; }
figure { margin: 22px 0; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto;
             border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: 14px; text-align: center; margin-top: 6px; }
"""


def _e(text: Any) -> str:
    """HTML-escape any value's string form."""
    return html.escape(str(text), quote=True)


def _row(*cells: tuple[str, str | None]) -> str:
    """One table row from ``(escaped_html, css_class)`` cells."""
    parts = [f'<td class="{cls}">{body}</td>' if cls else f"<td>{body}</td>" for body, cls in cells]
    return "<tr>" + "".join(parts) + "</tr>"


def _table(headers: Sequence[str], rows: Sequence[str]) -> str:
    """A table from escaped header texts and pre-rendered rows."""
    head = "".join(f"<th>{_e(h)}</th>" for h in headers)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def table_html(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """An HTML table of plain-text cells (every cell is escaped).

    Parameters
    ----------
    headers : sequence of str
        Column headers.
    rows : sequence of sequence
        Cell values, converted with ``str``.

    Returns
    -------
    str
        The ``<table>`` element, for a section of :func:`write_html`.
    """
    return _table(headers, [_row(*((_e(str(c)), None) for c in row)) for row in rows])


def _card(key: str, value: str, *, css: str | None = None) -> str:
    """A summary card."""
    span = f'<span class="{css}">{_e(value)}</span>' if css else _e(value)
    return f'<div class="card"><div class="k">{_e(key)}</div><div class="v">{span}</div></div>'


def _metrics_section(metrics: Mapping[str, MetricValue]) -> str:
    """The metrics table (documented metrics first, in METRIC_DOCS order)."""
    names = [n for n in METRIC_DOCS if n in metrics]
    names += [n for n in metrics if n not in METRIC_DOCS]
    rows = []
    for name in names:
        desc, unit = METRIC_DOCS.get(name, ("", ""))
        rows.append(
            _row(
                (_e(name), "mono"),
                (_e(_format_metric(name, metrics[name])), "num"),
                (_e(unit), "unit"),
                (_e(desc), None),
            )
        )
    return _table(["metric", "value", "unit", "description"], rows)


def _claims_section(claims: Sequence[Claim]) -> str:
    """The claims table with pass/fail colouring."""
    rows = [
        _row(
            (_e(c.name), "mono"),
            (_e(CLAIM_STATEMENTS.get(c.name, "")), None),
            (_e("PASS" if c.passed else "FAIL"), "pass" if c.passed else "fail"),
            (_e(c.detail), None),
        )
        for c in claims
    ]
    return _table(["claim", "statement", "result", "measured"], rows)


def _figures_section(figures: Mapping[str, Path]) -> str:
    """The figures, embedded as base64 PNG data."""
    parts = []
    for stem, path in figures.items():
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        caption = FIGURE_CAPTIONS.get(stem, stem)
        parts.append(
            f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>"
        )
    return "".join(parts) if parts else "<p>No figures were supplied.</p>"


def _params_section(params: Mapping[str, Any], *, key_header: str = "parameter") -> str:
    """A nested mapping as a two-column table, flattened to dotted keys."""
    rows = [_row((_e(k), "mono"), (_e(_format_param(v)), "num")) for k, v in _flatten(params)]
    return _table([key_header, "value"], rows)


def write_html(
    result: ResultLike,
    metrics: Metrics | Mapping[str, MetricValue],
    figures: Mapping[str, Path],
    path: str | Path,
    *,
    title: str | None = None,
    sections: Sequence[tuple[str, str]] = (),
) -> None:
    """Write a self-contained HTML report of one run.

    Parameters
    ----------
    result : ResultLike
        The simulation result (its ``name``, ``params`` and, when present,
        an ``info`` mapping of derived model constants are shown).
    metrics : Mapping
        Its metrics (:func:`omnictrl.metrics.compute`).
    figures : Mapping of str to Path
        Figure stem -> PNG file, e.g. the return value of
        :func:`omnictrl.plots.save_all`; each is embedded as base64 data.
    path : str or Path
        Output file; parent directories are created.
    title : str, optional
        Page title; default ``"omnictrl report — <scenario name>"``.
    sections : sequence of (str, str), optional
        Extra sections placed before the figures: ``(heading, html)``, the
        heading plain text (escaped here), the body an HTML fragment built
        from escaped text (e.g. :func:`table_html`).

    Notes
    -----
    The page has inline CSS only: no scripts, links or external images. All
    text is HTML-escaped. The claims are those of :func:`check_claims` with
    its default tolerance.
    """
    heading = title if title is not None else f"omnictrl report — {result.name}"
    claims = check_claims(result, metrics)
    n_pass = sum(c.passed for c in claims)
    all_pass = n_pass == len(claims)
    held = metrics.get("constraint_held")
    duration = metrics.get("duration_s")

    cards = [
        _card(
            "claims passed",
            f"{n_pass} / {len(claims)}",
            css="pass" if all_pass else "fail",
        ),
        _card(
            "constraints held",
            _num(held) if isinstance(held, bool) else "n/a",
            css=("pass" if held else "fail") if isinstance(held, bool) else None,
        ),
        _card("simulated time", f"{_num(duration)} s"),
        _card("saturated", f"{_num(_pct(metrics.get('sat_fraction')))} % of the time"),
    ]

    info = getattr(result, "info", None)
    info_html = ""
    if isinstance(info, Mapping) and info:
        info_html = "<h2>Run information</h2>" + _params_section(info, key_header="quantity")

    body = (
        f"<h1>{_e(heading)}</h1>"
        f'<p class="sub">scenario <b>{_e(result.name)}</b></p>'
        f'<div class="summary">{"".join(cards)}</div>'
        f"<h2>Claims</h2>{_claims_section(claims)}"
        f'<h2>Position error: e1 versus q - q_r</h2><div class="note">{_e(_ERROR_NOTE)}</div>'
        f"<h2>Metrics</h2>{_metrics_section(metrics)}"
        + "".join(f"<h2>{_e(h)}</h2>{frag}" for h, frag in sections)
        + f"<h2>Figures</h2>{_figures_section(figures)}"
        f"<h2>Scenario parameters</h2>{_params_section(result.params)}"
        f"{info_html}"
    )
    page = (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{_e(heading)}</title><style>{_CSS}</style></head>"
        f"<body><main>{body}</main></body></html>\n"
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")


def _pct(value: MetricValue) -> float | None:
    """A fraction as a percentage (``None`` stays ``None``)."""
    return (
        100.0 * float(value)
        if isinstance(value, int | float) and not isinstance(value, bool)
        else None
    )


def write_run(
    directory: Path,
    *,
    scenario: Any,
    result: ResultLike,
    metrics: Metrics | Mapping[str, MetricValue],
    claims: Sequence[Claim],
    header: Sequence[str] = (),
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
    frame = result.to_pandas()  # type: ignore[attr-defined]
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
    write_html(result, metrics, figures, put("report.html"), title=title, sections=sections)
    return files


def _markdown_to_html(text: str) -> str:
    """The subset of Markdown the study and sweep summaries use (headings, tables,
    paragraphs, bullets), as HTML."""
    out: list[str] = []
    table: list[list[str]] = []

    def flush() -> None:
        if table:
            head, *rows = table
            out.append(
                "<table><tr>"
                + "".join(f"<th>{html.escape(c)}</th>" for c in head)
                + "</tr>"
                + "".join(
                    "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                    for row in rows
                )
                + "</table>"
            )
            table.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip().strip("`") for c in line.strip("|").split("|")]
            if not all(set(c) <= {"-"} for c in cells):
                table.append(cells)
            continue
        flush()
        if line.startswith("# "):
            out.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("- "):
            out.append(f"<p>{html.escape(line[2:])}</p>")
        elif line:
            out.append(f"<p>{html.escape(line.replace('`', ''))}</p>")
    flush()
    return "".join(out)


def markdown_page(
    title: str, markdown: str, figures: Mapping[str, Path], *, footer: str = ""
) -> str:
    """A self-contained HTML page: a Markdown summary, figures embedded, a footer.

    Parameters
    ----------
    title : str
        The page's title.
    markdown : str
        The summary (headings, tables, paragraphs and bullets).
    figures : Mapping of str to Path
        PNG files to embed, in order; the key is the image's alt text.
    footer : str, optional
        A line shown as code at the end (e.g. the command that reruns it).

    Returns
    -------
    str
        The HTML document.
    """
    images = "".join(
        f'<figure><img alt="{_e(stem)}" src="data:image/png;base64,'
        f'{base64.b64encode(Path(path).read_bytes()).decode("ascii")}"></figure>'
        for stem, path in figures.items()
    )
    tail = f"<p><code>{_e(footer)}</code></p>" if footer else ""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title>"
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
        "td{text-align:right}img{max-width:100%}</style></head><body>"
        f"{_markdown_to_html(markdown)}{images}{tail}"
        "</body></html>\n"
    )
