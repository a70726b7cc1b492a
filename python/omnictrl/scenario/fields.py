"""Field types of the scenario schema, and what the schema says about each field.

The sections (:mod:`.sections`, :mod:`.reference`) declare their fields with
the annotated types below and :func:`spec`; everything else (error messages,
the comments of a written file, ``docs/scenarios.md``) reads a field's kind,
unit, description, range and choices back from the schema through
:func:`describe`, so each is defined once.

A field is one of these kinds:

``float`` / ``int``
    A finite number (an integer is accepted) / an integer, with an optional range.
``vec2`` / ``vec3``
    A list of two / three numbers, every element in the range.
``interval``
    A list ``[lo, hi]`` with ``lo < hi``.
``rows``
    Three numbers, or a list of 1..:data:`MAX_SINES` rows of three.
``centres``
    ``"uniform"`` or a list of ``[vx, vy, w]`` points.
``poses`` / ``times``
    A list of ``[x, y, theta]`` poses / of numbers, 2..:data:`MAX_WAYPOINTS`.
``weights``
    ``"zeros"``, a ``.npy`` / ``.csv`` file name, or three rows of numbers.
``enum`` / ``text`` / ``bool``
    One of the choices / a string / ``true`` or ``false``.
"""

from __future__ import annotations

import functools
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import annotated_types as at
import numpy as np
import tomlkit
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BeforeValidator,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationInfo,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticKnownError

from .. import _native

__all__ = [
    "CORE",
    "MAX_DT",
    "MAX_RBF_NODES",
    "MAX_SEED",
    "MAX_SINES",
    "MAX_STEPS",
    "MAX_WAYPOINTS",
    "PATH",
    "FieldSpec",
    "FieldValueError",
    "Vec3",
    "describe",
    "spec",
]

#: A vector over the axes (x, y, theta) or over the wheels (1, 2, 3).
Vec3 = tuple[float, float, float]

#: Largest controller period accepted, s (a sanity limit: the paper uses 1 ms).
MAX_DT: float = 0.1
#: Largest number of controller periods in one run (``round(duration / dt)``), as
#: in the core: the trajectory holds ``MAX_STEPS + 1`` rows of float64 columns.
MAX_STEPS: int = 20_000_000 - 1
#: Largest number of RK4 substeps per controller period.
MAX_SUBSTEPS: int = 1000
#: Largest number of RBF nodes.
MAX_RBF_NODES: int = 64
#: Largest seed (an unsigned 64-bit integer).
MAX_SEED: int = 2**64 - 1
#: Largest number of waypoints of a ``"waypoints"`` reference.
MAX_WAYPOINTS: int = 10_000
#: Most sinusoids in the disturbance (rows of ``disturbance.amplitude``).
MAX_SINES: int = 8

#: The default of a field the native core defines (``omnictrl._core.defaults()``):
#: :class:`~.sections.Section` makes it a default factory reading :func:`core_default`
#: (the core is needed to build a section, not to import the schema).
CORE: Any = type("CoreDefault", (), {"__repr__": lambda self: "CORE"})()


def _tuples(value: Any) -> Any:
    """Lists as tuples, recursively (the schema's immutable form of vectors)."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def core_default(section: str, key: str) -> Any:
    """The native core's default of one key (what a field declared with :data:`CORE` takes).

    Parameters
    ----------
    section, key : str
        E.g. ``"controller"``, ``"k1"``.

    Returns
    -------
    Any
        Vectors as tuples.

    Raises
    ------
    ImportError
        If the native core is not built.
    """
    return core_defaults()[section][key]


@functools.cache
def core_defaults() -> dict[str, dict[str, Any]]:
    """The native core's defaults (the paper's scenario), section by section, vectors as tuples.

    Returns
    -------
    dict of str to dict
        ``omnictrl._core.defaults()``: the one registry of the defaults the
        core defines.

    Raises
    ------
    ImportError
        If the native core is not built.
    """
    out: dict[str, dict[str, Any]] = _tuples(_native.core().defaults())
    return out


#: The file's word for uniform RBF centres and for zero initial weights.
UNIFORM = "uniform"
ZEROS = "zeros"

Kind = Literal[
    "float",
    "int",
    "vec2",
    "vec3",
    "wheels",
    "interval",
    "rows",
    "centres",
    "poses",
    "times",
    "samples",
    "weights",
    "enum",
    "text",
    "bool",
]


@dataclass(frozen=True)
class _Marker:
    """The kind of a compound field, carried in its ``Annotated`` metadata."""

    kind: Kind


# --------------------------------------------------------------------------
# Problems found by the validators of compound fields
# --------------------------------------------------------------------------

#: Stands for the field's dotted path in the parts of a :class:`FieldValueError`.
PATH = object()


class FieldValueError(ValueError):
    """A problem with one value, phrased around the (yet unknown) path of its field.

    Parameters
    ----------
    *parts : str or PATH
        The message, in pieces; :data:`PATH` stands for the field's dotted
        path (``"controller.rbf_centres"``), filled in by :meth:`text`.
    """

    def __init__(self, *parts: object) -> None:
        super().__init__("".join("<field>" if p is PATH else str(p) for p in parts))
        self.parts = parts

    def text(self, path: str) -> str:
        """The message for the field at ``path``."""
        return "".join(path if p is PATH else str(p) for p in self.parts)


# --------------------------------------------------------------------------
# Formatting of values in messages
# --------------------------------------------------------------------------


def num(x: float | None) -> str:
    """Short form of a number for messages: ``-1``, ``0.5``, ``1e-06``."""
    if x is None:
        return "none"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(x)


def plain(value: Any) -> Any:
    """Tuples as lists, recursively (the form of a parsed file and of the core's config)."""
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    return value


def toml_text(value: Any) -> str:
    """A value in TOML syntax, on one line (for messages and documentation), by tomlkit.

    Parameters
    ----------
    value : Any
        A number, string, bool, date, list or mapping; anything else is shown
        with ``repr``.

    Returns
    -------
    str
        E.g. ``1e-06``, ``"eq7"``, ``[0.5, 0.5]``, ``{a = 1}``, ``nan``.
    """
    try:
        if isinstance(value, Mapping):
            table = tomlkit.inline_table()
            table.update({str(k): plain(v) for k, v in value.items()})
            return str(table.as_string())
        return str(tomlkit.item(plain(value)).as_string())
    except (TypeError, ValueError):  # tomlkit's ConvertError is a TypeError and a ValueError
        return repr(value)


def shown(value: Any, limit: int = 80) -> str:
    """A value in TOML syntax for an error message, cut to ``limit`` characters."""
    text = toml_text(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------
# Field types
# --------------------------------------------------------------------------

#: A finite float; integers are accepted (and converted), booleans and strings are not.
Real = Annotated[float, Strict(), AllowInfNan(False)]
PositiveReal = Annotated[float, Strict(), AllowInfNan(False), at.Gt(0.0)]
NonNegativeReal = Annotated[float, Strict(), AllowInfNan(False), at.Ge(0.0)]

RealVec2 = Annotated[tuple[Real, Real], _Marker("vec2")]
RealVec3 = Annotated[tuple[Real, Real, Real], _Marker("vec3")]
PositiveVec3 = Annotated[tuple[PositiveReal, PositiveReal, PositiveReal], _Marker("vec3")]
NonNegativeVec3 = Annotated[
    tuple[NonNegativeReal, NonNegativeReal, NonNegativeReal], _Marker("vec3")
]

#: Fewest and most wheels of a robot (the core's fixed capacity).
MIN_WHEELS: int = 3
MAX_WHEELS: int = 8


def count(lo: int, hi: int) -> Any:
    """A list of ``lo..hi`` elements, counted before its elements are checked.

    Pydantic counts a list after validating its elements (those that fail
    are not counted); this counts what was given, raising pydantic's own
    ``too_short`` / ``too_long`` errors.
    """

    def check(value: Any) -> Any:
        if isinstance(value, (list, tuple)) and not lo <= len(value) <= hi:
            ctx = {
                "field_type": "List",
                "min_length": lo,
                "max_length": hi,
                "actual_length": len(value),
            }
            raise PydanticKnownError("too_short" if len(value) < lo else "too_long", ctx)
        return value

    return BeforeValidator(check)


_WHEEL_COUNT = count(MIN_WHEELS, MAX_WHEELS)

#: One value per wheel: 3 to 8 numbers (the count must be the robot's).
WheelValues = Annotated[tuple[Real, ...], _WHEEL_COUNT, _Marker("wheels")]
PositiveWheelValues = Annotated[tuple[PositiveReal, ...], _WHEEL_COUNT, _Marker("wheels")]
NonNegativeWheelValues = Annotated[tuple[NonNegativeReal, ...], _WHEEL_COUNT, _Marker("wheels")]

#: Largest angle of a wheel's rollers from its drive direction, degrees.
MAX_ROLLER_ANGLE_DEG: float = 80.0

#: One roller angle per wheel, degrees.
RollerAngles = Annotated[
    tuple[Annotated[Real, at.Ge(-MAX_ROLLER_ANGLE_DEG), at.Le(MAX_ROLLER_ANGLE_DEG)], ...],
    _WHEEL_COUNT,
    _Marker("wheels"),
]


def _rows_tag(value: Any) -> str:
    """``"rows"`` for a non-empty list of lists, ``"flat"`` for anything else (one row)."""
    lists = isinstance(value, (list, tuple)) and all(isinstance(r, (list, tuple)) for r in value)
    return "rows" if lists and value else "flat"


def _ordered(value: Any) -> Any:
    """``[lo, hi]`` with ``lo < hi`` (its shape and numbers are the type's to check)."""
    if isinstance(value, (list, tuple)) and len(value) == 2:
        lo, hi = value
        finite = all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in value
        )
        if finite and not lo < hi:
            raise FieldValueError(PATH, " = ", shown(value), ": allowed range: lo < hi")
    return value


def _check_weights(value: Any, info: ValidationInfo) -> Any:
    """Initial weights: ``"zeros"`` (``None``), a file name, or 3 equal rows of numbers."""
    if value is None:
        return None
    if isinstance(value, str):
        if value == ZEROS:
            return None
        base = (info.context or {}).get("base_dir") if info.context else None
        return _read_weights(value, Path(base) if base is not None else None)
    rows = value if isinstance(value, (list, tuple)) else None
    if (
        rows is None
        or len(rows) != 3
        or not all(isinstance(r, (list, tuple)) and 1 <= len(r) <= MAX_RBF_NODES for r in rows)
        or len({len(r) for r in rows}) != 1
    ):
        raise FieldValueError(
            PATH,
            " = ",
            shown(value),
            f': expected "{ZEROS}", the name of a .npy or .csv file,'
            " or 3 rows (x, y, theta) of rbf_nodes numbers each",
        )
    return value  # its numbers are the type's to check


#: Largest weights file read, bytes (3 rows of MAX_RBF_NODES numbers take a
#: few kilobytes; the limit keeps a wrong name from reading a huge file).
MAX_WEIGHTS_BYTES: int = 1 << 20


def _read_weights(text: str, base_dir: Path | None) -> tuple[tuple[float, ...], ...]:
    """Initial weights read from a .npy or .csv file of shape (3, rbf_nodes).

    The file must lie in the scenario file's folder or below it (the current
    folder for a scenario that is not a file), once links are followed: a
    scenario cannot make omnictrl read a file elsewhere on the machine.
    """
    folder = (base_dir if base_dir is not None else Path()).resolve()
    file = Path(text)
    if not file.is_absolute():
        file = folder / file
    head = (PATH, " = ", shown(text))
    suffix = file.suffix.lower()
    if suffix not in (".npy", ".csv"):
        raise FieldValueError(
            *head, f': expected "{ZEROS}", the name of a .npy or .csv file, or the values'
        )
    if not file.resolve().is_relative_to(folder):
        raise FieldValueError(
            *head,
            f": outside the scenario's folder ({folder}): allowed: a .npy or .csv file"
            " in that folder or below it",
        )
    if not file.is_file():
        raise FieldValueError(*head, f": no such file ({file.absolute()})")
    size = file.stat().st_size
    if size > MAX_WEIGHTS_BYTES:
        raise FieldValueError(*head, f": {size} bytes: allowed: at most {MAX_WEIGHTS_BYTES} bytes")
    try:
        if suffix == ".npy":
            array = np.load(file, allow_pickle=False)
        else:
            array = np.loadtxt(file, delimiter=",", ndmin=2, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise FieldValueError(*head, f": cannot read {file}: {exc}") from None
    array = np.asarray(array)
    if array.dtype.kind not in "iuf" or array.ndim != 2 or array.shape[0] != 3:
        shape = tuple(int(n) for n in array.shape)
        raise FieldValueError(
            *head,
            f": an array of shape {shape} and dtype {array.dtype}:"
            " allowed: numbers of shape (3, controller.rbf_nodes)",
        )
    if not 1 <= array.shape[1] <= MAX_RBF_NODES:
        raise FieldValueError(
            *head, f": shape (3, {array.shape[1]}): allowed: shape (3, controller.rbf_nodes)"
        )
    values = array.astype(np.float64)
    if not np.all(np.isfinite(values)):
        j, i = (int(k) for k in np.argwhere(~np.isfinite(values))[0])
        raise FieldValueError(
            *head, f": element [{j}][{i}] = {values[j, i]}: allowed range: finite"
        )
    return tuple(tuple(float(x) for x in row) for row in values)


#: One row of three numbers, or up to ``MAX_SINES`` rows (one row is kept as a 3-vector).
Rows = Annotated[
    Annotated[RealVec3, Tag("flat")]
    | Annotated[
        tuple[RealVec3, ...],
        count(1, MAX_SINES),
        AfterValidator(lambda rows: rows[0] if len(rows) == 1 else rows),
        Tag("rows"),
    ],
    Discriminator(_rows_tag),
    _Marker("rows"),
]
#: RBF centres: ``"uniform"`` (``None``) or 1..MAX_RBF_NODES points ``[vx, vy, w]``.
Centres = Annotated[
    Annotated[tuple[RealVec3, ...], count(1, MAX_RBF_NODES)] | None,
    BeforeValidator(lambda v: None if v == UNIFORM else v),
    _Marker("centres"),
]
Interval = Annotated[tuple[Real, Real], BeforeValidator(_ordered), _Marker("interval")]
Poses = Annotated[tuple[RealVec3, ...], count(2, MAX_WAYPOINTS), _Marker("poses")]
Times = Annotated[tuple[Real, ...], count(2, MAX_WAYPOINTS), _Marker("times")]
#: Most samples of a ``table`` bound shape (the core's ``funnel::MAX_SAMPLES``).
MAX_BOUND_SAMPLES = 16
#: Samples ``[t, factor]`` of a bound shape (docs/funnels.md, F7).
Samples = Annotated[
    tuple[Annotated[tuple[Real, Real], _Marker("vec2")], ...],
    count(2, MAX_BOUND_SAMPLES),
    _Marker("samples"),
]
#: Initial RBF weights: one row of ``rbf_nodes`` numbers per axis.
Weights = tuple[tuple[float, ...], ...]
WeightsField = Annotated[
    tuple[tuple[Real, ...], ...] | None, BeforeValidator(_check_weights), _Marker("weights")
]
Integer = Annotated[int, Strict()]
PositiveInt = Annotated[int, Strict(), at.Ge(1)]
Text = Annotated[str, Strict()]
Flag = Annotated[bool, Strict()]


def spec(
    default: Any,
    doc: str,
    unit: str = "",
    *,
    note: str = "",
    law: str = "",
    when: tuple[str, str] | None = None,
) -> Any:
    """A schema field: its default, one-line description and unit.

    Parameters
    ----------
    default : Any
        Default value (the paper's); :data:`CORE` for a key whose default
        the native core defines.
    doc : str
        One-line description.
    unit : str
        SI unit of the value (of every element for vectors), ``""`` if none.
    note : str
        A rule the range does not show (a relation to another field), for
        the documentation.
    law : str
        ``[controller]`` only: the control law that reads the key, or
        ``"all"``.
    when : (str, str), optional
        ``[controller]`` only: the option setting under which the law reads
        the key, e.g. ``("surface", "first-order")`` for ``tau_f``.

    Returns
    -------
    pydantic.fields.FieldInfo
    """
    extra: dict[str, Any] = {"unit": unit}
    if note:
        extra["note"] = note
    if law:
        extra["law"] = law
    if when is not None:
        extra["when"] = list(when)
    return Field(default, description=doc, json_schema_extra=extra)


# --------------------------------------------------------------------------
# Reading the schema back
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FieldSpec:
    """What the schema says about one field.

    Attributes
    ----------
    name : str
        Key of the field in its section.
    kind : str
        See the module documentation.
    unit : str
        SI unit, ``""`` if none.
    doc : str
        One-line description.
    default : Any
        Default value.
    lo, hi : float or None
        Range limits (element-wise for vectors); ``None`` for no limit.
    lo_inclusive, hi_inclusive : bool
        Whether ``lo`` / ``hi`` themselves are allowed.
    choices : tuple of str
        Allowed values of an ``enum`` field.
    note : str
        A rule between fields, for the documentation (``""`` if none).
    """

    name: str
    kind: Kind
    unit: str
    doc: str
    default: Any
    lo: float | None = None
    hi: float | None = None
    lo_inclusive: bool = False
    hi_inclusive: bool = True
    choices: tuple[str, ...] = ()
    note: str = ""

    def allowed(self) -> str:
        """The allowed values in words: ``"> 0 and finite"``, ``"1..64"``, ``'"eq7", "off"'``."""
        kind = self.kind
        if kind == "enum":
            return ", ".join(f'"{c}"' for c in self.choices)
        if kind == "text":
            return "a string"
        if kind == "bool":
            return "true or false"
        if kind == "poses":
            return f"a list of 2..{MAX_WAYPOINTS} poses [x, y, theta] of finite numbers"
        if kind == "times":
            return "a list of finite numbers, strictly increasing, one per pose"
        if kind == "rows":
            return f"3 finite numbers, or 1..{MAX_SINES} rows of 3 (one per sinusoid)"
        if kind == "weights":
            return f'"{ZEROS}", a .npy or .csv file name, or 3 rows of rbf_nodes finite numbers'
        if kind == "centres":
            return f'"{UNIFORM}" or rbf_nodes centres [vx, vy, w] of finite numbers'
        if kind == "interval":
            return "lo < hi, finite"
        return self.range_text()

    def range_text(self) -> str:
        """The allowed numbers in words (of each number for a list): ``"> 0 and finite"``."""
        if self.kind == "int":
            if self.hi is None:
                return f">= {num(self.lo)}"
            return f"{num(self.lo)}..{num(self.hi)}"
        parts: list[str] = []
        if self.lo is not None:
            parts.append(f"{'>=' if self.lo_inclusive else '>'} {num(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<=' if self.hi_inclusive else '<'} {num(self.hi)}")
        else:
            parts.append("finite")
        return " and ".join(parts)

    def comment(self) -> str:
        """``doc [unit]; allowed``: the comment of the field in a written file."""
        text = self.doc + (f" [{self.unit}]" if self.unit else "")
        allowed = self.allowed()
        if self.kind == "enum":
            return f"{text}; one of {allowed}"
        if self.kind in ("float", "int", "vec3", "wheels") and allowed != "finite":
            return f"{text}; {allowed.removesuffix(' and finite')}"
        if self.kind == "weights":
            return f"{text}; {allowed}"
        return text


def _bounds(metadata: Sequence[Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m in metadata:
        if isinstance(m, at.Gt):
            out.update(lo=m.gt, lo_inclusive=False)
        elif isinstance(m, at.Ge):
            out.update(lo=m.ge, lo_inclusive=True)
        elif isinstance(m, at.Lt):
            out.update(hi=m.lt, hi_inclusive=False)
        elif isinstance(m, at.Le):
            out.update(hi=m.le, hi_inclusive=True)
    return out


def _element_metadata(annotation: Any) -> list[Any]:
    """The ``Annotated`` metadata of the first number inside a (nested) tuple type."""
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is Annotated:
        return [*args[1:], *_element_metadata(args[0])]
    for arg in args:
        found = _element_metadata(arg)
        if found:
            return found
    return []


def per_wheel(info: FieldInfo) -> bool:
    """Whether a field holds one value per wheel (its type is one of the ``*WheelValues``)."""
    return _Marker("wheels") in info.metadata


def describe(field_name: str, info: FieldInfo) -> FieldSpec:
    """What the schema says about one field of a section model.

    Parameters
    ----------
    field_name : str
        The field's key.
    info : pydantic.fields.FieldInfo
        Its entry in the model's ``model_fields``.

    Returns
    -------
    FieldSpec
    """
    markers = [m for m in info.metadata if isinstance(m, _Marker)]
    annotation = info.annotation
    choices: tuple[str, ...] = ()
    kind: Kind
    if markers:
        kind = markers[0].kind
    elif typing.get_origin(annotation) is Literal:
        kind, choices = "enum", tuple(str(a) for a in typing.get_args(annotation))
    elif annotation is bool:
        kind = "bool"
    elif annotation is int:
        kind = "int"
    elif annotation is str:
        kind = "text"
    else:
        kind = "float"
    metadata = list(info.metadata)
    if kind in ("vec2", "vec3", "wheels"):
        metadata += _element_metadata(annotation)
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    return FieldSpec(
        name=field_name,
        kind=kind,
        unit=str(extra.get("unit", "")),
        doc=info.description or "",
        default=info.get_default(call_default_factory=True),
        choices=choices,
        note=str(extra.get("note", "")),
        **_bounds(metadata),
    )
