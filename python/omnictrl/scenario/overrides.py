"""Changes to a scenario document: ``section.key=value`` overrides and typed values.

Both go through :func:`apply_changes`: a list of ``(path, value)`` pairs
applied in order to the TOML-shaped document of a scenario, before it is
validated. Setting ``reference.type`` to a type other than the document's
replaces the reference by the new type's defaults (plus the other
``reference.*`` changes of the same list), so that the keys of the old type
do not fail against the new one.
"""

from __future__ import annotations

import copy
import re
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

from ..errors import ConfigError
from .fields import shown
from .messages import SECTIONS, unknown_section

__all__ = ["apply_changes", "apply_overrides", "parse_override", "parse_path"]

#: A value starting with one of these is meant as TOML, never as a bare string.
_TOML_OPENERS = ("[", "{", '"', "'")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")
_USAGE = "expected section.key=value (e.g. plant.m=9.5)"


def parse_path(text: str) -> tuple[str, ...]:
    """Split a dotted path ``"section.key"`` (or a top-level ``"key"``).

    Parameters
    ----------
    text : str
        E.g. ``"controller.k1"``, ``"reference.type"``, ``"description"``.

    Returns
    -------
    tuple of str
        ``(section, key)`` or ``(key,)``.

    Raises
    ------
    ConfigError
        If the path is not one or two keys joined by a dot.
    """
    parts = tuple(p.strip() for p in str(text).split("."))
    if not (1 <= len(parts) <= 2) or not all(_KEY.fullmatch(p) for p in parts):
        raise ConfigError(
            f"{text!r}: expected a path section.key (e.g. plant.m) or a top-level key",
            str(text),
        )
    return parts


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """Split a ``section.key=value`` override into its path and value.

    Parameters
    ----------
    text : str
        E.g. ``"controller.k1=[1, 1, 1]"``, ``"plant.m=9.5"``,
        ``'controller.compensation="eq21"'`` or ``"controller.compensation=eq21"``
        (text that is not a TOML value, and does not start with ``[``, ``{``
        or a quote, is taken as a string), or ``"description=..."`` for a
        top-level key.

    Returns
    -------
    path : tuple of str
        ``(section, key)`` or ``(key,)``.
    value : Any
        The parsed TOML value.

    Raises
    ------
    ConfigError
        If the text has no ``=``, the path is malformed, or the value is not
        a TOML value.
    """
    if "=" not in text:
        raise ConfigError(f"override {text!r}: {_USAGE}", text.strip())
    key_text, _, value_text = text.partition("=")
    key_text, value_text = key_text.strip(), value_text.strip()
    try:
        parts = parse_path(key_text)
    except ConfigError:
        raise ConfigError(f"override {text!r}: {_USAGE}", key_text) from None
    if not value_text:
        raise ConfigError(f"override {text!r}: missing value after '='", key_text)
    try:
        parsed = tomllib.loads(f"__value__ = {value_text}\n")
    except tomllib.TOMLDecodeError:
        parsed = None
    if parsed is not None and list(parsed) == ["__value__"]:
        return parts, parsed["__value__"]
    if not value_text.startswith(_TOML_OPENERS):
        return parts, value_text
    raise ConfigError(
        f"override {text!r}: {value_text!r} is not a TOML value"
        ' (numbers: 9.5, vectors: [1, 1, 1], strings: "eq21" or eq21)',
        key_text,
    )


def _python(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists; tuples as lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_python(v) for v in value]
    return value


def apply_changes(
    raw: Mapping[str, Any], changes: Sequence[tuple[tuple[str, ...], Any]]
) -> dict[str, Any]:
    """Apply ``(path, value)`` changes to a scenario document.

    Parameters
    ----------
    raw : Mapping
        The document (a parsed file, or ``Scenario.to_dict()``); not modified.
    changes : sequence of (tuple of str, Any)
        ``((section, key), value)`` or ``((key,), value)``, applied in order
        (a later one wins).

    Returns
    -------
    dict
        A deep copy of ``raw`` with the changes applied.

    Raises
    ------
    ConfigError
        If a change targets a section that does not exist, or a section of
        the document that is not a table.
    """
    if not isinstance(raw, Mapping):
        raise ConfigError(f"scenario: expected a table, got {shown(raw)}", "")
    out = copy.deepcopy(dict(raw))
    set_here: dict[str, Any] = {}  # the reference keys these changes set
    for path, value in changes:
        value = _python(value)
        if len(path) == 1:
            out[path[0]] = value
            continue
        section, key = path
        if section not in SECTIONS:
            raise unknown_section(section)
        table = out.setdefault(section, {})
        if isinstance(table, Mapping) and not isinstance(table, dict):
            table = out[section] = dict(table)
        if not isinstance(table, dict):
            raise ConfigError(f"{section} = {shown(table)}: expected a table [{section}]", section)
        if section == "reference":
            if key == "type" and value != table.get("type", "sinusoid"):
                table = out["reference"] = dict(set_here)  # the new type's defaults
            set_here[key] = value
        table[key] = value
    return out


def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``section.key=value`` overrides to a parsed scenario mapping.

    Parameters
    ----------
    raw : Mapping
        Parsed scenario file; not modified.
    overrides : sequence of str
        Overrides, applied in order (a later one wins); see :func:`apply_changes`.

    Returns
    -------
    dict
        A deep copy of ``raw`` with the overrides applied.

    Raises
    ------
    ConfigError
        If an override is malformed or targets a section that does not exist.
    """
    if isinstance(overrides, str):
        overrides = [overrides]
    return apply_changes(raw, [parse_override(text) for text in overrides])
