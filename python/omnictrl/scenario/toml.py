"""Scenarios as TOML: reading a file's text, writing commented TOML (with tomlkit)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import tomlkit
from tomlkit.items import Array, Item, Table

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

from ..errors import ConfigError
from .messages import SECTIONS, specs
from .robot import Robot, default_per_wheel
from .sections import CONTROLLER_GROUPS as _GROUPS
from .sections import ControllerParams
from .tables import file_table

if TYPE_CHECKING:
    from .sections import Section

__all__ = ["BUILTIN_HEADER", "parse_toml", "scenario_toml"]

#: The comment lines at the top of a built-in scenario file.
BUILTIN_HEADER: tuple[str, ...] = (
    "omnictrl built-in scenario: only what differs from the defaults.",
    "`omnictrl show NAME` prints it with every field; docs/scenarios.md lists them all.",
)

_RESOLVED = (
    "omnictrl scenario, fully resolved: every field is listed with its value.",
    "Units are SI; vectors are (x, y, theta), except the torque limits (per wheel).",
)
#: Values written one row per line.
_ROW_KINDS = ("centres", "poses", "weights")


def _value(kind: str, value: Any) -> Item:
    if kind in _ROW_KINDS and isinstance(value, list):
        array: Array = tomlkit.array()
        array.extend(value)
        array.multiline(True)
        return array
    return tomlkit.item(value)


def _add(table: Table, rows: Sequence[tuple[str, Item, str]]) -> None:
    """Add ``key = value  # comment`` rows, the comments aligned."""
    width = max((len(key) + 3 + len(item.as_string()) for key, item, _ in rows), default=0)
    for key, item, comment in rows:
        item.comment(comment)
        single = "\n" not in item.as_string()
        pad = width - (len(key) + 3 + len(item.as_string())) if single else 0
        item.trivia.comment_ws = " " * (pad + 2)
        table.add(key, item)


def _rows(model: type[Any], values: dict[str, Any], keys: Sequence[str]) -> list[Any]:
    spec = specs(model)
    return [(k, _value(spec[k].kind, values[k]), spec[k].comment()) for k in keys]


def scenario_toml(scenario: Section, *, header: Sequence[str] = (), minimal: bool = False) -> str:
    """A scenario as a commented TOML document.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    header : sequence of str
        Comment lines written first (without the ``#``).
    minimal : bool
        Write only the keys whose values differ from the defaults (for
        ``[model]``: from ``[plant]``), and only the sections that have
        such keys, after ``header`` alone. Otherwise write every field
        (the resolved scenario; a preset robot without the custom wheel
        lists it does not read, unless they are set), after ``header`` and
        a line saying so.

    Returns
    -------
    str
        TOML text; every key has a comment with its description, unit and
        range. Loading it gives a scenario equal to ``scenario``.
    """

    doc = tomlkit.document()
    for line in (*header, *(() if minimal else _RESOLVED)):
        doc.add(tomlkit.comment(line) if line else tomlkit.nl())
    doc.add("name", tomlkit.item(scenario.name))
    doc.add("description", tomlkit.item(scenario.description))
    for section, (_, doc_line) in SECTIONS.items():
        value = getattr(scenario, section)
        if value is None:
            if not minimal:
                doc.add(tomlkit.nl())
                doc.add(
                    tomlkit.comment(
                        "[model] is not set: the controller's nominal model equals [plant]."
                    )
                )
                doc.add(
                    tomlkit.comment(
                        "Add a [model] section with any [plant] keys to simulate a model mismatch."
                    )
                )
            continue
        values = file_table(value)
        model = type(value)
        keys = list(values)
        if model is Robot and values["preset"] != "custom":
            # a preset's wheels are its own: the custom lists only when set
            unset = file_table(model())
            keys = [k for k in keys if k == "preset" or values[k] != unset[k]]
        if minimal:
            defaults = file_table(scenario.plant if section == "model" else model())
            if model is ControllerParams:  # per-wheel defaults follow the robot's wheels
                defaults.update(default_per_wheel(len(values["tau_min"])))
            keys = [k for k in keys if values[k] != defaults[k]]
            if section == "reference" and values["type"] != "sinusoid":
                keys = ["type", *keys]  # each type's default type is itself
            if not keys and section != "model":  # an empty [model] is the plant's copy
                continue
        table = tomlkit.table()
        if model is ControllerParams:
            for group, title in _GROUPS:
                chosen = [k for k in keys if ControllerParams.group_of(k) == group]
                if chosen:
                    table.add(tomlkit.comment(f"-- {title}"))
                    _add(table, _rows(model, values, chosen))
        else:
            _add(table, _rows(model, values, keys))
        table.trivia.indent = f"\n# {doc_line}\n"  # a blank line, the comment, the header
        doc.add(section, table)
    return tomlkit.dumps(doc)


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """Parse TOML text.

    Parameters
    ----------
    text : str
        The text.
    source : str
        Where it came from, for the message.

    Returns
    -------
    dict

    Raises
    ------
    ConfigError
        With ``field = ""``, if the text is not valid TOML.
    """
    try:
        doc: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}", "") from None
    return doc
