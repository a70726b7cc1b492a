"""Error messages: pydantic's validation errors as :class:`~omnictrl.ConfigError`.

Each error of a :class:`pydantic.ValidationError` becomes one message that
names the field by its dotted path (``plant.m``, ``controller.k1[1]`` for
an element), shows the value given and says what is allowed, in the words of
the schema (:func:`.fields.describe`); an unknown key or section gets the
nearest valid name (``did you mean controller.k1?``), or the section or
reference type it belongs to. All the errors of one validation are
returned together, as one :class:`ConfigError` (see
:meth:`ConfigError.combine`).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import ValidationError

from ..errors import ConfigError
from .faults import Faults
from .fields import (
    MAX_BOUND_SAMPLES,
    MAX_RBF_NODES,
    MAX_SINES,
    MAX_WAYPOINTS,
    MAX_WHEELS,
    MIN_WHEELS,
    FieldSpec,
    FieldValueError,
    describe,
    shown,
)
from .reference import REFERENCE_TYPE_NAMES, REFERENCE_TYPES
from .robot import Robot
from .sections import (
    ControllerParams,
    Disturbance,
    InitialState,
    MeasurementNoise,
    PlantParams,
    SimSettings,
)

__all__ = ["SECTIONS", "TOP_KEYS", "from_validation_error", "specs", "suggest"]

#: Section name -> (models, one-line description), in file order.
SECTIONS: dict[str, tuple[tuple[type[Any], ...], str]] = {
    "plant": ((PlantParams,), "True robot parameters (the simulated plant)."),
    "model": (
        (PlantParams,),
        "The controller's nominal model (any [plant] key; missing keys = [plant]).",
    ),
    "robot": (
        (Robot,),
        "The robot's wheels: a preset, or each wheel's place, direction, radius, rollers.",
    ),
    "controller": ((ControllerParams,), "Controller gains, bounds and options."),
    "reference": (
        tuple(REFERENCE_TYPES[name] for name in REFERENCE_TYPE_NAMES),
        "Reference trajectory q_r(t).",
    ),
    "disturbance": ((Disturbance,), "Disturbance d(t) added to the body acceleration (8)."),
    "noise": ((MeasurementNoise,), "Measurement noise on what the controller reads."),
    "initial": ((InitialState,), "Initial state."),
    "sim": ((SimSettings,), "Simulation settings."),
    "faults": ((Faults,), "Faults injected into the run: sensors, timing, robot, task."),
}

#: The top-level keys that are not sections.
TOP_KEYS: tuple[str, ...] = ("name", "description")


@functools.cache
def specs(model: type[Any]) -> dict[str, FieldSpec]:
    """The schema of every field of a section model, by key, in order.

    The ``type`` of a reference class allows every reference type (the
    class's own field allows its own only).
    """
    out = {name: describe(name, info) for name, info in model.model_fields.items()}
    if model in REFERENCE_TYPES.values():
        out["type"] = dataclasses.replace(out["type"], choices=REFERENCE_TYPE_NAMES)
    return out


def section_keys(section: str) -> list[str]:
    """Every key of a section (of all reference types for ``reference``), in order."""
    names: list[str] = []
    for model in SECTIONS[section][0]:
        names.extend(k for k in model.model_fields if k not in names)
    return names


# --------------------------------------------------------------------------
# Suggestions
# --------------------------------------------------------------------------


def suggest(word: str, candidates: Sequence[str]) -> str | None:
    """The candidate closest to ``word``, or ``None`` if none is close.

    In order: a case-insensitive match; the most similar name (difflib ratio
    >= 0.6, ties: the first); a name that is a prefix of ``word`` or has it
    as a prefix (``mass`` -> ``m``); the most similar name with ratio >= 0.5.
    """
    lowered = word.lower()
    for c in candidates:
        if c.lower() == lowered:
            return c
    best: str | None = None
    best_score = 0.0
    for c in candidates:
        score = difflib.SequenceMatcher(None, lowered, c.lower()).ratio()
        if score > best_score:
            best, best_score = c, score
    if best_score >= 0.6:
        return best
    for c in candidates:
        if lowered.startswith(c.lower()) or c.lower().startswith(lowered):
            return c
    return best if best_score >= 0.5 else None


def elsewhere(key: str, section: str) -> str | None:
    """``other.key`` if ``key`` is a field of another section, else ``None``."""
    for other in SECTIONS:
        if other not in (section, "model") and key in section_keys(other):
            return f"{other}.{key}"
    return None


def unknown_key(section: str, key: str) -> ConfigError:
    """An unknown key of a section other than ``[reference]``."""
    names = section_keys(section)
    field = f"{section}.{key}"
    hint = suggest(key, names)
    if hint is not None:
        return ConfigError(f"unknown key {field}; did you mean {section}.{hint}?", field)
    other = elsewhere(key, section)
    if other is not None:
        return ConfigError(f"unknown key {field}; did you mean {other}?", field)
    return ConfigError(f"unknown key {field}; valid keys of [{section}]: {', '.join(names)}", field)


def unknown_reference_key(kind: str, key: str) -> ConfigError:
    """An unknown key of a reference of type ``kind``."""
    names = list(REFERENCE_TYPES[kind].model_fields)
    field = f"reference.{key}"
    where = f'unknown key {field} for reference.type = "{kind}"'
    owners = [
        other
        for other in REFERENCE_TYPE_NAMES
        if other != kind and key in REFERENCE_TYPES[other].model_fields
    ]
    if owners:
        types = " or ".join(f'"{o}"' for o in owners)
        return ConfigError(
            f"{where}: it is a key of reference.type = {types}; valid keys for"
            f' "{kind}": {", ".join(names)}',
            field,
        )
    hint = suggest(key, names)
    if hint is not None:
        return ConfigError(f"{where}; did you mean reference.{hint}?", field)
    other = elsewhere(key, "reference")
    if other is not None:
        return ConfigError(f"{where}; did you mean {other}?", field)
    return ConfigError(f'{where}; valid keys for "{kind}": {", ".join(names)}', field)


def unknown_section(section: str) -> ConfigError:
    """An unknown table at the top level."""
    hint = suggest(section, list(SECTIONS))
    if hint is not None:
        return ConfigError(f"unknown section [{section}]; did you mean [{hint}]?", section)
    return ConfigError(
        f"unknown section [{section}]; valid sections: {', '.join(SECTIONS)}", section
    )


def unknown_top_key(key: str, value: Any) -> ConfigError:
    """An unknown key at the top level (a table there is an unknown section)."""
    if isinstance(value, Mapping):
        return unknown_section(key)
    hint = suggest(key, [*TOP_KEYS, *SECTIONS]) or elsewhere(key, "")
    did = f"; did you mean {hint}?" if hint else ""
    return ConfigError(f"unknown key {key}{did}", key)


# --------------------------------------------------------------------------
# Mapping pydantic errors
# --------------------------------------------------------------------------

_NOT_A_TABLE = {"model_type", "model_attributes_type", "dict_type", "union_tag_not_found"}
_NOT_A_LIST = {"tuple_type", "list_type", "iterable_type"}
_LENGTH = {"too_short", "too_long", "missing"}
#: What a list field holds, in its messages: the whole value, whether a wrong
#: count is told, and one of its rows (``""``: it has none).
_LISTS: dict[str, tuple[str, bool, str]] = {
    "vec2": ("a list of 2 numbers", True, ""),
    "vec3": ("a list of 3 numbers", True, ""),
    "wheels": (f"a list of {MIN_WHEELS} to {MAX_WHEELS} numbers (one per wheel)", True, ""),
    "interval": ("a list of [lo, hi]", True, ""),
    "rows": (f"a list of 3 numbers or 1..{MAX_SINES} rows of 3", True, "3 numbers"),
    "centres": (
        f'"uniform" or a list of 1..{MAX_RBF_NODES} [vx, vy, w] centres',
        False,
        "3 numbers",
    ),
    "poses": (
        f"a list of 2..{MAX_WAYPOINTS} poses [x, y, theta] of finite numbers",
        False,
        "3 numbers [x, y, theta]",
    ),
    "times": (
        f"a list of 2..{MAX_WAYPOINTS} numbers (one time per pose, strictly increasing)",
        False,
        "",
    ),
    "samples": (
        f"a list of 2..{MAX_BOUND_SAMPLES} samples [t, factor]",
        False,
        "2 numbers [t, factor]",
    ),
    "weights": ("", False, ""),  # its shape is its validator's to check: numbers only here
}
#: The kinds whose first problem alone is reported (the whole value, then a row, then a number).
_FIRST_ONLY = {"rows", "centres", "poses", "times", "samples", "interval", "weights"}


def _lookup(raw: Any, path: Sequence[Any]) -> tuple[bool, Any]:
    """``(found, value)`` at ``path`` of a raw document (keys and list indices)."""
    node = raw
    for part in path:
        if (isinstance(node, Mapping) and part in node) or (
            isinstance(node, (list, tuple)) and isinstance(part, int) and 0 <= part < len(node)
        ):
            node = node[part]
        else:
            return False, None
    return True, node


def _range_message(where: str, value: Any, spec: FieldSpec, tail: str) -> str:
    allowed = spec.allowed() if spec.kind not in _LISTS else spec.range_text()
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            return f"{where} = {shown(value)}: expected an integer (allowed range: {allowed})"
        return f"{where} = {value}: allowed range: {allowed}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{where} = {shown(value)}: expected a number (allowed range: {allowed}){tail}"
    # out of range, or not finite (an integer too large for a float too)
    return f"{where} = {shown(value)}: allowed range: {allowed}{tail}"


def _list_message(path: str, value: Any, what: str, counted: bool) -> str:
    got = f", got {len(value)} elements" if counted and isinstance(value, (list, tuple)) else ""
    return f"{path} = {shown(value)}: expected {what}{got}"


def _field_message(
    error: Mapping[str, Any], section: str, key: str, rest: Sequence[Any], spec: FieldSpec, raw: Any
) -> tuple[ConfigError, int]:
    """The message of one error of one field; and the depth of what it is about (0: all of it)."""
    path = f"{section}.{key}"
    kind, etype = spec.kind, error["type"]
    tag = rest[0] if kind == "rows" and rest else ""
    rest = rest[1:] if tag else rest
    found, whole = _lookup(raw, [section, key])
    if not found:
        whole = error.get("input") if not rest else None
    if kind in _LISTS:
        what, counted, row = _LISTS[kind]
        depth = len(rest) - (etype == "missing")  # a missing element: its list is at fault
        if etype in _NOT_A_LIST | _LENGTH and depth == 0:
            if tag == "rows":  # too many rows
                message = (
                    f"{path}: {len(whole)} rows: allowed range: 1..{MAX_SINES} rows of 3 numbers"
                )
            else:
                message = _list_message(path, whole, what, counted)
            return ConfigError(message, path), 0
        if etype in _NOT_A_LIST | _LENGTH and depth == 1 and row:
            _, value = _lookup(raw, [section, key, rest[0]])
            return ConfigError(
                _list_message(f"{path}[{rest[0]}]", value, f"a list of {row}", True), path
            ), 1
        if rest:
            where = path + "".join(f"[{i}]" for i in rest)
            found, parent = _lookup(raw, [section, key, *rest[:-1]])
            tail = f" (in {path} = {shown(parent)})" if found else ""
            message = _range_message(where, error.get("input"), spec, tail)
            if (
                kind in _FIRST_ONLY
            ):  # the field at fault, not the element (as in a message of a row)
                return ConfigError(message, path), len(rest)
            return ConfigError(message, path, location=where), len(rest)
    if kind == "enum":
        message = f"{path} = {shown(whole)}: allowed values: {spec.allowed()}"
        return ConfigError(message, path), 0
    if kind == "text":
        return ConfigError(f"{path} = {shown(whole)}: expected a string", path), 0
    if kind == "bool":
        return ConfigError(f"{path} = {shown(whole)}: expected true or false", path), 0
    if kind in ("float", "int") and not rest:
        return ConfigError(_range_message(path, whole, spec, ""), path), 0
    return ConfigError(f"{path} = {shown(whole)}: {error['msg']}", path), 0


def _from_value_error(error: Mapping[str, Any], path: str) -> list[ConfigError] | None:
    """The errors a validator raised itself (a :class:`FieldValueError` or a ConfigError)."""
    if error["type"] != "value_error":
        return None
    exc = (error.get("ctx") or {}).get("error")
    if isinstance(exc, ConfigError):
        return list(exc.errors)
    if isinstance(exc, FieldValueError):
        return [ConfigError(exc.text(path), path)]
    return None


def _one(error: Mapping[str, Any], raw: Any) -> tuple[list[ConfigError], str, int, bool]:
    """The errors of one pydantic error, the field, the depth (0: all of it), whether first only."""
    loc = list(error["loc"])
    etype = error["type"]
    if not loc:
        own = _from_value_error(error, "")
        if own is not None:
            return own, "", 0, False
        return [ConfigError(f"scenario: expected a table, got {shown(raw)}", "")], "", 0, False
    head = str(loc[0])
    if len(loc) == 1:
        if etype == "extra_forbidden":
            found, value = _lookup(raw, [head])
            return [unknown_top_key(head, value if found else None)], head, 0, False
        own = _from_value_error(error, head)
        if own is not None:
            return own, head, 0, False
        found, value = _lookup(raw, [head])
        value = value if found else error.get("input")
        if head in SECTIONS and etype in _NOT_A_TABLE:
            message = f"{head} = {shown(value)}: expected a table [{head}]"
            return [ConfigError(message, head)], head, 0, False
        if head == "reference" and etype == "union_tag_invalid":
            _, tag = _lookup(raw, ["reference", "type"])
            allowed = ", ".join(f'"{t}"' for t in REFERENCE_TYPE_NAMES)
            message = f"reference.type = {shown(tag)}: allowed values: {allowed}"
            return [ConfigError(message, "reference.type")], "reference.type", 0, False
        if head in TOP_KEYS:
            return (
                [ConfigError(f"{head} = {shown(value)}: expected a string", head)],
                head,
                0,
                False,
            )
        return [ConfigError(f"{head} = {shown(value)}: {error['msg']}", head)], head, 0, False
    section = head
    model: type[Any] = PlantParams
    if section == "reference":
        kind = str(loc[1])
        loc = [section, *loc[2:]]
        model = REFERENCE_TYPES.get(kind, REFERENCE_TYPES["sinusoid"])
        if len(loc) == 1:  # a rule of the reference type as a whole
            own = _from_value_error(error, section) or [ConfigError(str(error["msg"]), section)]
            return own, section, 0, False
        if etype == "extra_forbidden":
            return [unknown_reference_key(kind, str(loc[1]))], f"reference.{loc[1]}", 0, False
    elif section in SECTIONS:
        model = SECTIONS[section][0][0]
        if etype == "extra_forbidden":
            return [unknown_key(section, str(loc[1]))], f"{section}.{loc[1]}", 0, False
    key = str(loc[1])
    path = f"{section}.{key}"
    own = _from_value_error(error, path)
    if own is not None:
        return own, path, 0, False
    spec = specs(model).get(key)
    if spec is None:
        return [ConfigError(f"{path}: {error['msg']}", path)], path, 0, False
    err, depth = _field_message(error, section, key, loc[2:], spec, raw)
    return [err], path, depth, spec.kind in _FIRST_ONLY


def _rank(err: ConfigError) -> tuple[int, int]:
    """Sort key: top-level keys first, then the sections in file order, unknown keys first."""
    section = err.field.split(".")[0]
    order = list(SECTIONS)
    index = order.index(section) + 1 if section in order else 0
    return (index, 0 if err.message.startswith("unknown") else 1)


def from_validation_error(
    exc: ValidationError, raw: Any, *, ignore: Sequence[str] = ()
) -> ConfigError:
    """Every error of a validation, as one :class:`ConfigError`.

    Parameters
    ----------
    exc : pydantic.ValidationError
        From validating a :class:`~omnictrl.scenario.Scenario`.
    raw : Any
        The document that was validated, to show the values given.
    ignore : sequence of str
        Fields whose errors are left out (``[model]`` keys taken from ``[plant]``,
        which are reported there).

    Returns
    -------
    ConfigError
        Carrying one error per problem, sorted by section (top-level keys
        first); an error about a whole vector (not a list, a wrong length)
        replaces those about its elements.
    """
    entries: list[tuple[ConfigError, str, int, bool]] = []
    for error in exc.errors(include_url=False):
        errs, field, depth, first_only = _one(error, raw)
        if field not in ignore:
            entries.extend((e, field, depth, first_only) for e in errs)
    depths: dict[str, int] = {}
    for _, field, depth, _ in entries:
        depths[field] = min(depth, depths.get(field, depth))
    out: list[ConfigError] = []
    seen: set[str] = set()
    done: set[str] = set()  # the fields whose first problem alone is reported
    for err, field, depth, first_only in entries:
        if depth > depths[field] or err.message in seen or field in done:
            continue
        seen.add(err.message)
        if first_only:
            done.add(field)
        out.append(err)
    out.sort(key=_rank)
    return ConfigError.combine(out or [ConfigError(str(exc), "")])
