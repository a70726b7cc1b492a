"""``docs/scenarios.md``, generated from the schema.

Every table of keys (type, unit, default, allowed values, meaning) is read
from the pydantic models of the scenario (:mod:`.sections`,
:mod:`.reference`); the text around the tables is the Markdown template
``scenarios.md`` of this package, where a line ``<!-- table: NAME -->``
marks the place of a table.

Usage::

    python -m omnictrl.cli.docs            # write docs/scenarios.md
    python -m omnictrl.cli.docs --check    # exit 1 if it is out of date
    python -m omnictrl.cli.docs --stdout   # print it
"""

from __future__ import annotations

import importlib.resources
import re
from collections.abc import Callable, Sequence
from pathlib import Path

from .faults import Faults
from .fields import FieldSpec, toml_text
from .messages import specs
from .reference import (
    CircleReference,
    LemniscateReference,
    SinusoidReference,
    WaypointsReference,
)
from .robot import Robot
from .sections import (
    CONTROLLER_GROUPS,
    ControllerParams,
    Disturbance,
    InitialState,
    MeasurementNoise,
    PlantParams,
    Section,
    SimSettings,
)
from .tables import file_table

__all__ = ["DOCS_PATH", "render"]

#: Where the file is, relative to the repository's root.
DOCS_PATH = Path("docs") / "scenarios.md"

_TYPES: dict[str, str] = {
    "float": "number",
    "int": "integer",
    "vec2": "2 numbers",
    "vec3": "3 numbers",
    "wheels": "one number per wheel",
    "interval": "2 numbers",
    "rows": "3 numbers or rows of 3",
    "centres": '`"uniform"` or list',
    "poses": "list of `[x, y, theta]`",
    "times": "list of numbers",
    "samples": "list of `[t, factor]`",
    "weights": '`"zeros"`, file or rows',
    "enum": "string",
    "text": "string",
    "bool": "boolean",
}


def _cell(text: str) -> str:
    """Text for a table cell: ``|`` escaped, ``^2`` as a superscript."""
    return text.replace("|", "\\|").replace("^2", "²")


def _allowed(spec: FieldSpec) -> str:
    if spec.kind == "enum":
        text = ", ".join(f'`"{c}"`' for c in spec.choices)
    elif spec.kind == "bool":
        text = "`true`, `false`"
    elif spec.kind in ("float", "vec2", "vec3", "wheels"):
        text = spec.allowed()
        text = text if text == "finite" else text.removesuffix(" and finite")
    else:
        text = spec.allowed()
    return _cell(text + (f"; {spec.note}" if spec.note else ""))


def _table(model: type[Section], keys: Sequence[str] | None = None) -> str:
    """The table of a section's keys: key, type, unit, default, allowed, meaning."""
    all_specs = specs(model)
    if keys is None:
        keys = [k for k in all_specs if k != "type" or model is SinusoidReference]
    defaults = file_table(model())
    rows = [
        "| key | type | unit | default | allowed | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for key in keys:
        spec = all_specs[key]
        rows.append(
            f"| `{key}` | {_TYPES[spec.kind]} | {_cell(spec.unit) or '–'}"
            f" | `{_cell(toml_text(defaults[key]))}` | {_allowed(spec)} | {_cell(spec.doc)} |"
        )
    return "\n".join(rows)


def _controller() -> str:
    parts: list[str] = []
    for group, title in CONTROLLER_GROUPS:
        keys = [k for k in ControllerParams.model_fields if ControllerParams.group_of(k) == group]
        parts.append(f"#### Keys of {title}\n\n{_table(ControllerParams, keys)}")
    return "\n\n".join(parts)


#: The tables, by the name of their mark in the template.
TABLES: dict[str, Callable[[], str]] = {
    "plant": lambda: _table(PlantParams),
    "robot": lambda: _table(Robot),
    "controller": _controller,
    "sinusoid": lambda: _table(SinusoidReference),
    "circle": lambda: _table(CircleReference),
    "lemniscate": lambda: _table(LemniscateReference),
    "waypoints": lambda: _table(WaypointsReference),
    "disturbance": lambda: _table(Disturbance),
    "noise": lambda: _table(MeasurementNoise),
    "initial": lambda: _table(InitialState),
    "sim": lambda: _table(SimSettings),
    "faults": lambda: _table(Faults),
}


def render() -> str:
    """The text of ``docs/scenarios.md``: the template with its tables filled in.

    Returns
    -------
    str
    """
    template = importlib.resources.files("omnictrl.scenario") / "scenarios.md"
    text = template.read_text(encoding="utf-8").split("\n", 1)[1]  # without its own comment
    return re.sub(r"^<!-- table: (\w+) -->$", lambda m: TABLES[m[1]](), text, flags=re.M)
