"""Finding and reading scenarios: built-in names, files, TOML text."""

from __future__ import annotations

import importlib.resources
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

from ..errors import ConfigError
from .messages import suggest
from .model import Scenario
from .toml import parse_toml

__all__ = [
    "MAX_SCENARIO_BYTES",
    "builtin_scenarios",
    "list_scenarios",
    "load_scenario",
    "parse_toml",
]

#: Largest scenario file read, bytes (the built-in files are under 2 kB; the
#: limit keeps a wrong name from reading a huge file into memory).
MAX_SCENARIO_BYTES: int = 1 << 20


def scenario_dir() -> Any:
    """The directory of the built-in scenario files (an importlib resource)."""
    return importlib.resources.files("omnictrl") / "scenarios"


def builtin_scenarios() -> dict[str, str]:
    """The built-in scenarios and their descriptions.

    Returns
    -------
    dict of str to str
        Name -> one-line description, sorted by name.
    """
    out: dict[str, str] = {}
    for name in list_scenarios():
        text = (scenario_dir() / f"{name}.toml").read_text(encoding="utf-8")
        desc = tomllib.loads(text).get("description", "")
        out[name] = desc if isinstance(desc, str) else ""
    return out


def list_scenarios() -> list[str]:
    """Names of the built-in scenarios.

    Returns
    -------
    list of str
        Sorted names, e.g. ``["paper", "paper-tight"]``.
    """
    names = [
        entry.name[: -len(".toml")]
        for entry in scenario_dir().iterdir()
        if entry.name.endswith(".toml") and entry.is_file()
    ]
    return sorted(names)


def load_scenario(name_or_path: str | Path, *, overrides: Sequence[str] = ()) -> Scenario:
    """Load, override and validate a scenario.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in scenario name (see :func:`list_scenarios`) or the path of
        a TOML file. A ``str`` that names a built-in scenario is the
        built-in one; anything else is read as a path.
    overrides : sequence of str
        ``section.key=value`` strings with TOML value syntax, applied in
        order, e.g. ``"plant.m=9.5"``, ``"controller.k1=[1, 1, 1]"``,
        ``"controller.compensation=eq21"`` (a bare word is a string).

    Returns
    -------
    Scenario
        The validated scenario (:attr:`Scenario.core_checked` when the native
        core is built). Its name is the file's ``name`` key, else the
        built-in name or the file's stem. Relative file names in the
        scenario (``initial.W``) are relative to the file's directory (to the
        current directory for a built-in scenario).

    Raises
    ------
    ConfigError
        If the scenario does not exist, is not valid TOML, or any section,
        key or value is invalid (every problem of the file at once; ``field``
        names the first).
    OSError
        If an existing file cannot be read.
    """
    text, source, default_name, base_dir = locate(name_or_path)
    return Scenario.from_toml(
        text, name=default_name, overrides=overrides, source=source, base_dir=base_dir
    )


def locate(name_or_path: str | Path) -> tuple[str, str, str, Path | None]:
    """The text, source, default name and base directory of a built-in name or a file.

    Parameters
    ----------
    name_or_path : str or Path

    Returns
    -------
    text, source, default_name : str
    base_dir : Path or None
        ``None`` for a built-in scenario.

    Raises
    ------
    ConfigError
        If there is no such built-in scenario or file.
    """
    if isinstance(name_or_path, str) and name_or_path in list_scenarios():
        path = scenario_dir() / f"{name_or_path}.toml"
        return (
            path.read_text(encoding="utf-8"),
            f"built-in scenario {name_or_path}",
            name_or_path,
            None,
        )
    path = Path(name_or_path)
    if not path.exists():
        text = str(name_or_path)
        looks_like_name = isinstance(name_or_path, str) and not path.suffix and len(path.parts) == 1
        if looks_like_name:
            names = list_scenarios()
            hint = suggest(text, names)
            did = f"; did you mean {hint}?" if hint else ""
            raise ConfigError(
                f"scenario {text!r}: no built-in scenario and no file of that name{did}"
                f" (built-in: {', '.join(names)})",
                "scenario",
            )
        raise ConfigError(f"scenario {text!r}: no such file", "scenario")
    if path.is_dir():
        raise ConfigError(f"scenario {str(path)!r}: is a directory, not a TOML file", "scenario")
    size = path.stat().st_size
    if size > MAX_SCENARIO_BYTES:
        raise ConfigError(
            f"scenario {str(path)!r}: {size} bytes: allowed: at most {MAX_SCENARIO_BYTES} bytes"
            " (a scenario file is a few kilobytes)",
            "scenario",
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"scenario {str(path)!r}: not UTF-8 text ({exc.reason})", "scenario"
        ) from None
    return text, str(path), path.stem, path.parent
