"""The one page writer and the one stylesheet of every omnictrl report.

A report is a :class:`Page`: a title, a subtitle, summary cards and a list
of blocks (:class:`Table`, :class:`Text`, :class:`Figures`, :class:`Note`).
The same page renders as a self-contained HTML file (:meth:`Page.to_html`:
inline CSS, images embedded, no scripts or external resources, every text
escaped) and as Markdown (:meth:`Page.to_markdown`), so the ``.md`` summary
and ``report.html`` of a command cannot disagree. Cell texts come from
:mod:`omnictrl.output.format`, never from ``str()`` of a Python value.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..format import flatten, format_param

__all__ = [
    "CSS",
    "Block",
    "Card",
    "Figures",
    "Note",
    "Page",
    "Table",
    "Text",
    "parameter_table",
]

#: The stylesheet of every report. Long names never break inside a word:
#: a table too wide for the page scrolls sideways instead.
CSS = """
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
.card .k { color: var(--muted); font-size: 12px; letter-spacing: .02em; }
.card .v { font-size: 20px; font-weight: 600; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 14px; }
th, td { text-align: left; vertical-align: top; padding: 6px 10px;
         border-bottom: 1px solid var(--line); overflow-wrap: normal; word-break: normal; }
th { background: #f0f3f7; font-weight: 600; white-space: nowrap; }
td.num { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
         font-size: 13px; text-align: right; white-space: nowrap; }
td.mono { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
          font-size: 13px; white-space: nowrap; }
td.pass, span.pass { background: var(--pass-bg); color: var(--pass-fg); font-weight: 700; }
td.fail, span.fail { background: var(--fail-bg); color: var(--fail-fg); font-weight: 700; }
span.pass, span.fail { padding: 1px 8px; border-radius: 4px; }
.note { border-left: 4px solid var(--accent); background: #eef4fb; padding: 10px 16px;
        margin: 10px 0; }
figure { margin: 22px 0; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto;
             border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: 14px; text-align: center; margin-top: 6px; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-size: 13px; }
"""

#: Cell classes that mark a verdict (coloured in HTML).
_VERDICTS = {"PASS": "pass", "FAIL": "fail", "held": "pass"}


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


@dataclass(frozen=True)
class Card:
    """A summary card: a label and a value, optionally marked pass or fail."""

    label: str
    value: str
    verdict: bool | None = None


@dataclass(frozen=True)
class Table:
    """A table of already formatted cells.

    Attributes
    ----------
    headers : sequence of str
        Column headers.
    rows : sequence of sequence of str
        Cell texts (use :mod:`omnictrl.output.format`).
    kinds : sequence of str, optional
        Per column: ``"text"``, ``"num"`` (right-aligned, monospace),
        ``"mono"`` (names) or ``"verdict"`` (PASS/FAIL/status colouring).
        Default: the first column ``"mono"``, the rest ``"text"``.
    """

    headers: Sequence[str]
    rows: Sequence[Sequence[str]]
    kinds: Sequence[str] = ()

    def _kind(self, j: int) -> str:
        if j < len(self.kinds):
            return self.kinds[j]
        return "mono" if j == 0 else "text"

    def html(self) -> str:
        head = "".join(f"<th>{_e(h)}</th>" for h in self.headers)
        body = []
        for row in self.rows:
            cells = []
            for j, cell in enumerate(row):
                kind = self._kind(j)
                if kind == "verdict":
                    cls = _VERDICTS.get(cell, "fail")
                    cells.append(f'<td class="{cls}">{_e(cell)}</td>')
                elif kind in ("num", "mono"):
                    cells.append(f'<td class="{kind}">{_e(cell)}</td>')
                else:
                    cells.append(f"<td>{_e(cell)}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        return (
            f'<div class="scroll"><table><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>"
        )

    def markdown(self) -> str:
        def cell(text: str) -> str:
            return str(text).replace("|", "\\|").replace("\n", " ")

        align = ["---:" if self._kind(j) == "num" else "---" for j in range(len(self.headers))]
        lines = [
            "| " + " | ".join(cell(h) for h in self.headers) + " |",
            "|" + "|".join(align) + "|",
        ]
        lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in self.rows]
        return "\n".join(lines)


@dataclass(frozen=True)
class Text:
    """A paragraph, or a bulleted list when ``bullets`` is given."""

    text: str = ""
    bullets: Sequence[str] = ()

    def html(self) -> str:
        out = f"<p>{_e(self.text)}</p>" if self.text else ""
        if self.bullets:
            out += "<ul>" + "".join(f"<li>{_e(b)}</li>" for b in self.bullets) + "</ul>"
        return out

    def markdown(self) -> str:
        parts = [self.text] if self.text else []
        parts += [f"- {b}" for b in self.bullets]
        return "\n".join(parts)


@dataclass(frozen=True)
class Note:
    """A highlighted explanation."""

    text: str

    def html(self) -> str:
        return f'<div class="note">{_e(self.text)}</div>'

    def markdown(self) -> str:
        return f"> {self.text}"


@dataclass(frozen=True)
class Figures:
    """PNG files embedded in order, each with a caption.

    Attributes
    ----------
    files : Mapping of str to Path
        Stem -> PNG file.
    captions : Mapping of str to str, optional
        Stem -> caption (default the stem).
    """

    files: Mapping[str, Path]
    captions: Mapping[str, str] = field(default_factory=dict)

    def html(self) -> str:
        parts = []
        for stem, path in self.files.items():
            data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
            caption = self.captions.get(stem, stem)
            parts.append(
                f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_e(caption)}</figcaption></figure>"
            )
        return "".join(parts) if parts else "<p>No figures.</p>"

    def markdown(self) -> str:
        return "\n".join(
            f"![{self.captions.get(stem, stem)}]({Path(path).name})"
            for stem, path in self.files.items()
        )


Block = Table | Text | Note | Figures


@dataclass
class Page:
    """A report page: title, subtitle, cards and sections of blocks.

    Attributes
    ----------
    title : str
        The page's heading.
    subtitle : str
        One line under it (scenario, command).
    cards : list of Card
        Summary cards.
    sections : list of (str, list of Block)
        Heading and blocks of each section, in order.
    footer : str
        A line shown as code at the end (the command that reruns it).
    """

    title: str
    subtitle: str = ""
    cards: list[Card] = field(default_factory=list)
    sections: list[tuple[str, list[Block]]] = field(default_factory=list)
    footer: str = ""

    def add(self, heading: str, *blocks: Block) -> Page:
        """Append a section; returns the page."""
        self.sections.append((heading, list(blocks)))
        return self

    def to_html(self) -> str:
        """The page as a self-contained HTML document."""
        cards = "".join(
            '<div class="card">'
            f'<div class="k">{_e(c.label)}</div><div class="v">'
            + (
                f'<span class="{"pass" if c.verdict else "fail"}">{_e(c.value)}</span>'
                if c.verdict is not None
                else _e(c.value)
            )
            + "</div></div>"
            for c in self.cards
        )
        body = f"<h1>{_e(self.title)}</h1>"
        if self.subtitle:
            body += f'<p class="sub">{_e(self.subtitle)}</p>'
        if cards:
            body += f'<div class="summary">{cards}</div>'
        for heading, blocks in self.sections:
            body += f"<h2>{_e(heading)}</h2>" + "".join(b.html() for b in blocks)
        if self.footer:
            body += f"<p><code>{_e(self.footer)}</code></p>"
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{_e(self.title)}</title><style>{CSS}</style></head>"
            f"<body><main>{body}</main></body></html>\n"
        )

    def to_markdown(self, *, figures: bool = False) -> str:
        """The page as Markdown (figures left out unless asked for)."""
        lines = [f"# {self.title}", ""]
        if self.subtitle:
            lines += [self.subtitle, ""]
        if self.cards:
            lines += [f"- {c.label}: {c.value}" for c in self.cards] + [""]
        for heading, blocks in self.sections:
            shown = [b for b in blocks if figures or not isinstance(b, Figures)]
            if not shown:
                continue
            lines += [f"## {heading}", ""]
            for block in shown:
                lines += [block.markdown(), ""]
        if self.footer:
            lines += [f"`{self.footer}`", ""]
        return "\n".join(lines).rstrip() + "\n"

    def write(self, folder: Path, stem: str = "report", *, markdown: str | None = None) -> None:
        """Write ``report.html`` (and ``<markdown>.md`` when named) into ``folder``."""
        (folder / f"{stem}.html").write_text(self.to_html(), encoding="utf-8")
        if markdown is not None:
            (folder / f"{markdown}.md").write_text(self.to_markdown(), encoding="utf-8")


def parameter_table(params: Mapping[str, Any], *, key_header: str = "parameter") -> Table:
    """A nested mapping as a two-column table of dotted keys and TOML-style values.

    Parameters
    ----------
    params : Mapping
        E.g. a scenario's ``to_dict()``.
    key_header : str, optional
        Header of the key column.

    Returns
    -------
    Table
    """
    rows = [[key, format_param(value)] for key, value in flatten(params)]
    return Table([key_header, "value"], rows, kinds=("mono", "num"))
