"""One way to show a number, a flag or a parameter in every table and report.

Reports and tables never show Python literals: no ``None``, ``True`` or
``nan``. Missing values are an en dash, flags are ``yes`` / ``no``, numbers
have four significant digits, per-axis triples are ``a / b / c``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["MISSING", "flatten", "format_number", "format_param", "format_value", "labelled"]

#: What a table shows for a value that does not exist (no event, a failed run).
MISSING = "–"


def format_number(value: Any, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; flags as yes/no; missing as an en dash.

    Parameters
    ----------
    value : Any
        A number, a bool, ``None`` or a numpy scalar.
    digits : int, optional
        Significant digits of a float.

    Returns
    -------
    str
        E.g. ``"0.1235"``, ``"12"``, ``"yes"``, ``"–"``; a non-finite float
        is ``"n/a"`` (``"inf"`` / ``"-inf"`` for infinities).

    Examples
    --------
    >>> format_number(0.123456), format_number(None), format_number(True)
    ('0.1235', '–', 'yes')
    >>> format_number(float("nan"))
    'n/a'
    """
    if value is None:
        return MISSING
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def format_value(value: Any, digits: int = 4) -> str:
    """A metric value: a number (see :func:`format_number`) or a list as ``a / b / c``.

    Parameters
    ----------
    value : Any
        A scalar or a sequence of scalars.
    digits : int, optional
        Significant digits of a float.

    Returns
    -------
    str

    Examples
    --------
    >>> format_value([0.5, None, 2])
    '0.5 / – / 2'
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return " / ".join(format_value(v, digits) for v in value)
    return format_number(value, digits)


def format_param(value: Any) -> str:
    """A scenario parameter as it would be written in a scenario file (TOML words).

    Parameters
    ----------
    value : Any
        A number, a string, a bool, ``None`` or a nested list.

    Returns
    -------
    str
        Strings as they are, ``true`` / ``false``, ``not set`` for ``None``,
        lists in brackets, numbers with ``%g``.

    Examples
    --------
    >>> format_param([0.5, 0.5, 0.5]), format_param(None), format_param(True)
    ('[0.5, 0.5, 0.5]', 'not set', 'true')
    """
    if isinstance(value, str):
        return value
    if value is None:
        return "not set"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_param(v) for v in value) + "]"
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return f"{float(value):g}" if math.isfinite(value) else "n/a"
    return str(value)


def flatten(params: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Nested mappings as ``("section.key", value)`` pairs, in order.

    Parameters
    ----------
    params : Mapping
        E.g. a scenario's ``to_dict()``.
    prefix : str, optional
        Prepended to every key.

    Yields
    ------
    (str, Any)
    """
    for key, value in params.items():
        full = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from flatten(value, prefix=f"{full}.")
        else:
            yield full, value


def labelled(values: Sequence[Any], labels: Sequence[str]) -> str:
    """A list as ``label value`` pairs: ``"x 0.1, y 0.2, θ 0.3"``.

    Parameters
    ----------
    values : sequence
        One value per label.
    labels : sequence of str
        Axis or wheel names.

    Returns
    -------
    str
    """
    return ", ".join(f"{lab} {format_number(v)}" for lab, v in zip(labels, values, strict=True))
