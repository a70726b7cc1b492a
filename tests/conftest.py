"""Fixtures and utilities common to the test suite."""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

try:  # an installed (or editable) omnictrl wins; else use the source tree
    import omnictrl  # noqa: F401
except ImportError:  # pragma: no cover - depends on how the tests are run
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from omnictrl.run.simulate import SimResult
from omnictrl.scenario import Scenario

#: The trajectory columns of the native core, in order (3-vectors use the
#: suffixes _x, _y, _theta; per-wheel quantities _1, _2, _3).
AXES = ("x", "y", "theta")
CORE_COLUMNS: tuple[str, ...] = (
    "t",
    "x",
    "y",
    "theta",
    "vx",
    "vy",
    "omega",
    "x_ref",
    "y_ref",
    "theta_ref",
    "dx_ref",
    "dy_ref",
    "dtheta_ref",
    *(
        f"{p}_{a}"
        for p in (
            "vr",
            "e1",
            "e2",
            "alpha",
            "alpha_dot",
            "lambda1",
            "lambda2",
            "nn",
            "beta1",
            "beta2",
            "margin1",
            "margin2",
        )
        for a in AXES
    ),
    *(f"{p}_{w}" for p in ("tau_cmd", "tau", "sat") for w in (1, 2, 3)),
    "d_x",
    "d_y",
    "d_theta",
    "constraint_ok",
    "input_ok",
    "unmet_x",
    "unmet_y",
    "unmet_theta",
    *(
        f"{p}_{a}"
        for p in ("b1_upper", "b1_lower", "b2_upper", "b2_lower", "reopened1", "reopened2")
        for a in AXES
    ),
    "bounds_nominal",
)


# --------------------------------------------------------------------------
# TOML writing (a generic writer for arbitrary, possibly invalid, documents)
# --------------------------------------------------------------------------

_BARE = re.compile(r"[A-Za-z0-9_\-]+")


def toml_string(s: str) -> str:
    """A TOML basic string."""
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_key(key: str) -> str:
    """A TOML key, quoted when it is not a bare key."""
    return key if _BARE.fullmatch(key) else toml_string(key)


def toml_value(value: Any) -> str:
    """A TOML value (inline tables for nested mappings)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{toml_key(str(k))} = {toml_value(v)}" for k, v in value.items())
        return "{" + items + "}"
    raise TypeError(f"not a TOML value: {value!r}")


def dump_toml(doc: Mapping[str, Any]) -> str:
    """Serialise a document: top-level values first, then one [table] per mapping."""
    lines = [
        f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, Mapping)
    ]
    for k, v in doc.items():
        if isinstance(v, Mapping):
            lines.append(f"[{toml_key(k)}]")
            lines.extend(f"{toml_key(str(kk))} = {toml_value(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# Fixtures
# --------------------------------------------------------------------------


@pytest.fixture
def write_scenario(tmp_path: Path) -> Callable[..., Path]:
    """Write TOML text (or a document) to a file under tmp_path; returns its path."""
    counter = iter(range(10**6))

    def write(content: str | Mapping[str, Any], *, name: str | None = None) -> Path:
        text = content if isinstance(content, str) else dump_toml(content)
        path = tmp_path / (name or f"scenario_{next(counter)}.toml")
        path.write_text(text, encoding="utf-8")
        return path

    return write


def make_synthetic_result(*, n: int = 201, dt: float = 0.01) -> SimResult:
    """A SimResult with the core's columns and simple analytic data.

    The robot sits on a reference ``q_r = 0.1 sin(t)`` with an error decaying
    as ``0.2 exp(-t)``; every constraint holds, no wheel saturates.
    """
    t = np.arange(n) * dt
    data = np.zeros((n, len(CORE_COLUMNS)))
    col = {name: i for i, name in enumerate(CORE_COLUMNS)}
    err = 0.2 * np.exp(-t)
    for i, a in enumerate(AXES):
        ref = 0.1 * np.sin(t + i)
        pose = ("x", "y", "theta")[i]
        data[:, col[f"{pose}_ref"]] = ref
        data[:, col[pose]] = ref + err
        data[:, col[f"e1_{a}"]] = err
        data[:, col[f"margin1_{a}"]] = 0.5 - err
        data[:, col[f"margin2_{a}"]] = 0.5
    for w in (1, 2, 3):
        data[:, col[f"tau_{w}"]] = 0.5 * np.cos(t)
        data[:, col[f"tau_cmd_{w}"]] = 0.5 * np.cos(t)
    data[:, col["t"]] = t
    data[:, col["constraint_ok"]] = 1.0
    data[:, col["input_ok"]] = 1.0
    scenario = Scenario(name="synthetic")
    config = scenario.to_config()
    config["sim"]["dt"] = dt
    config["sim"]["duration"] = (n - 1) * dt
    info = {"n_steps": n - 1, "dt": dt, "first_violation_t": math.nan, "first_invalid_t": math.nan}
    return SimResult(data=data, columns=CORE_COLUMNS, params=config, name="synthetic", info=info)


@pytest.fixture
def synthetic_result() -> SimResult:
    """A small synthetic SimResult (no native core needed)."""
    return make_synthetic_result()
