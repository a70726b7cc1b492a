"""Fuzz targets of the scenario loader, through the path a run takes.

A scenario file (bytes) is loaded (:func:`omnictrl.load_scenario`: TOML, the
schema, the model checks, the core's check of the config dict), then the
core's objects are built from it as a run builds them (:class:`omnictrl.Controller`,
whose config dict ``omnictrl._core.Controller`` deserialises) and used: one
controller step, and a short closed-loop run through
:func:`omnictrl.run.simulate.run_in_core`. The outcome must be success or
:class:`omnictrl.ConfigError` naming a field; any other exception is a
finding. On success the torques must be finite and within the limits.

Two targets:

``scenario_bytes``
    The input is the file's bytes (seeded with the built-in scenarios).
``scenario_toml``
    Structure-aware: the input's bytes choose a seed scenario (a built-in
    one, sparse or fully resolved, or one of a few extra ones) and a few
    mutations of it (values of other types, special floats, huge integers,
    lists of other lengths, keys removed, added, renamed or moved), and the
    result is written as TOML. Its corpus is these choice bytes; the TOML a
    failing input makes is what goes into ``regressions/scenario_toml/``.

Run with atheris (coverage-guided libFuzzer)::

    python fuzz/scenario_fuzz.py scenario_toml fuzz/corpus/scenario_toml -max_total_time=60

The same functions replay the checked-in corpus and regressions as
ordinary tests (``tests/test_fuzz_scenarios.py``), without atheris.
"""

from __future__ import annotations

import hashlib
import math
import shlex
import struct
import sys
import tempfile
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "TARGETS",
    "ByteSource",
    "check_file",
    "check_text",
    "mutated_toml",
    "scenario_bytes",
    "scenario_toml",
    "seeds",
    "to_toml",
]

#: Longest closed-loop run tried on an accepted scenario, controller periods.
RUN_STEPS = 20


class ByteSource:
    """Choices read from bytes, deterministically; zeros once they run out.

    Parameters
    ----------
    data : bytes
        The fuzz input.
    """

    def __init__(self, data: bytes) -> None:
        self._data = data
        self._pos = 0

    def take(self, n: int) -> bytes:
        """The next ``n`` bytes (zero-padded past the end)."""
        chunk = self._data[self._pos : self._pos + n]
        self._pos += n
        return chunk + bytes(n - len(chunk))

    def below(self, n: int) -> int:
        """An integer in ``[0, n)`` (0 when ``n <= 1``)."""
        if n <= 1:
            self._pos += 1
            return 0
        width = 1 if n <= 256 else 2 if n <= 65536 else 4
        return int.from_bytes(self.take(width), "little") % n

    def flag(self) -> bool:
        """A boolean."""
        return self.below(2) == 1

    def pick(self, items: Sequence[Any]) -> Any:
        """One of ``items``."""
        return items[self.below(len(items))]

    def f64(self) -> float:
        """Any ``float`` bit pattern."""
        value: float = struct.unpack("<d", self.take(8))[0]
        return value


# -- seeds ------------------------------------------------------------------

#: Extra seeds: what the built-in scenarios do not show (a custom robot, the
#: waypoint reference, the baselines, f32, inline weights, a limited
#: compensation, a known fault).
_EXTRA_SEEDS: tuple[dict[str, Any], ...] = (
    {
        "name": "custom5",
        "robot": {
            "preset": "custom",
            "position_x": [0.3, 0.1, -0.25, -0.25, 0.1],
            "position_y": [0.0, 0.3, 0.2, -0.2, -0.3],
            "drive_angle_deg": [90.0, 162.0, 234.0, 306.0, 18.0],
            "radius": [0.05, 0.05, 0.05, 0.05, 0.05],
            "roller_angle_deg": [0.0, 0.0, 0.0, 0.0, 0.0],
        },
        "controller": {
            "tau_min": [-5.0] * 5,
            "tau_max": [5.0] * 5,
            "allocation": "optimal",
            "cascade_kp": [2.0] * 5,
            "cascade_ki": [4.0] * 5,
            "dtau_max": [0.1] * 5,
        },
        "sim": {"duration": 0.05},
    },
    {
        "name": "waypoints",
        "reference": {
            "type": "waypoints",
            "poses": [[0.0, 0.0, 0.0], [1.0, 0.5, 0.3], [2.0, 0.0, 0.0]],
            "times": [0.0, 10.0, 20.0],
        },
        "initial": {"q": [0.1, 0.0, 0.0], "V": [0.0, 0.0, 0.0]},
        "sim": {"duration": 0.05},
    },
    {
        "name": "sliding",
        "controller": {"law": "sliding-mode", "smc_phi": [0.2, 0.2, 0.2]},
        "sim": {"duration": 0.05},
    },
    {
        "name": "cascade",
        "controller": {"law": "cascade-pi", "cascade_ki": [0.0, 1.0, 2.0]},
        "sim": {"duration": 0.05},
    },
    {
        "name": "computed",
        "controller": {"law": "computed-torque"},
        "sim": {"duration": 0.05},
    },
    {
        "name": "f32",
        "controller": {
            "precision": "f32",
            "surface": "first-order",
            "compensation": "limited",
            "rbf_nodes": 2,
            "rbf_centres": [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]],
            "cross_term": "paper",
            "lyapunov": "quadratic",
        },
        "initial": {"W": [[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]]},
        "sim": {"duration": 0.05, "substeps": 4},
    },
    {
        "name": "known-fault",
        "robot": {"preset": "mecanum4"},
        "controller": {"tau_min": [-300.0] * 4, "tau_max": [300.0] * 4},
        "faults": {
            "wheel": 2,
            "wheel_effectiveness": 0.5,
            "wheel_start": 0.01,
            "wheel_known": True,
        },
        "disturbance": {"noise_std": [0.01, 0.01, 0.01], "noise_bandwidth": 5.0},
        "noise": {"q_std": [0.001, 0.001, 0.001], "V_std": [0.01, 0.01, 0.01]},
        "sim": {"duration": 0.05, "seed": 7},
    },
)


@cache
def seeds() -> tuple[dict[str, Any], ...]:
    """The seed scenarios of ``scenario_toml``, as TOML-shaped dicts.

    Returns
    -------
    tuple of dict
        Each built-in scenario as its file has it and fully resolved
        (``Scenario.to_dict``), then the extra seeds.
    """
    from omnictrl import load_scenario
    from omnictrl.scenario.io import list_scenarios, scenario_dir

    out: list[dict[str, Any]] = []
    for name in list_scenarios():
        text = (scenario_dir() / f"{name}.toml").read_text(encoding="utf-8")
        out.append(tomllib.loads(text))
        out.append(load_scenario(name).to_dict())
    out.extend(_EXTRA_SEEDS)
    return tuple(out)


@cache
def vocabulary() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The keys and the string values of the seeds (and a few more)."""
    keys: set[str] = {"unknown_key", "Plant", "m ", ""}
    words: set[str] = {"", "custom", "waypoints", "nan", "1.0", "\x00", "é", "a" * 300}

    def walk(value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                keys.add(k)
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)
        elif isinstance(value, str):
            words.add(value)

    for seed in seeds():
        walk(seed)
    return tuple(sorted(keys)), tuple(sorted(words))


# -- mutation -----------------------------------------------------------------

_SPECIAL_FLOATS = (
    0.0,
    -0.0,
    1.0,
    -1.0,
    math.nan,
    math.inf,
    -math.inf,
    5e-324,
    2.2250738585072014e-308,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    1e-300,
    1e300,
    1e-9,
    0.5,
    3.0,
    8.0,
    80.0,
    90.0,
    2.0e7,
    0.001,
)
_SPECIAL_INTS = (0, 1, -1, 2, 3, 4, 8, 9, 64, 65, 2**31, 2**53 + 1, 2**63 - 1, -(2**63), 10**30)


def _scalar(src: ByteSource) -> Any:
    kind = src.below(9)
    if kind == 0:
        return src.pick(_SPECIAL_FLOATS)
    if kind == 1:
        return src.f64()
    if kind == 2:
        return src.pick(_SPECIAL_INTS)
    if kind == 3:
        return int.from_bytes(src.take(2), "little", signed=True)
    if kind == 4:
        return src.pick(vocabulary()[1])
    if kind == 5:
        return src.flag()
    if kind == 6:
        return _DATE
    if kind == 7:
        return float(int.from_bytes(src.take(1), "little", signed=True)) / 16.0
    return src.pick(vocabulary()[0])


class _Date:
    """A TOML local date, written bare."""

    def __repr__(self) -> str:
        return "1979-05-27"


_DATE = _Date()


def _value(src: ByteSource, depth: int = 0) -> Any:
    kind = src.below(6) if depth < 2 else 0
    if kind <= 2:
        return _scalar(src)
    if kind == 3:
        return [_scalar(src) for _ in range(src.below(12))]
    if kind == 4:
        return [_value(src, depth + 1) for _ in range(src.below(4))]
    return {src.pick(vocabulary()[0]): _value(src, depth + 1) for _ in range(src.below(3))}


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.extend(_paths(v, (*prefix, i)))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


def _mutate_once(doc: dict[str, Any], src: ByteSource) -> None:
    paths = _paths(doc)
    path = src.pick(paths[1:]) if len(paths) > 1 else ()
    parent = _get(doc, path[:-1]) if path else doc
    key = path[-1] if path else None
    here = _get(doc, path)
    op = src.below(10)
    if op == 0 and key is not None:  # remove
        del parent[key]
    elif op == 1 and isinstance(here, dict):  # add a key
        here[src.pick(vocabulary()[0])] = _value(src)
    elif op == 2 and isinstance(here, list):  # another length
        n = src.below(12)
        if here and src.flag():
            here[:] = (here * (n // len(here) + 1))[:n]
        else:
            del here[n:]
    elif op == 3 and isinstance(here, (int, float)) and not isinstance(here, bool):
        factor = src.pick((-1.0, 0.0, 1e-300, 1e-6, 0.999, 1.001, 10.0, 1e6, 1e300, math.nan))
        parent[key] = here * factor
    elif op == 4 and key is not None:  # move or copy to another place
        other = src.pick(paths)
        target = _get(doc, other)
        if isinstance(target, dict):
            target[key if isinstance(key, str) else "moved"] = _copy(here)
            if src.flag():
                del parent[key]
    elif op == 5 and isinstance(parent, dict) and isinstance(key, str):  # rename
        parent[src.pick(vocabulary()[0])] = parent.pop(key)
    elif op == 6 and key is not None:
        parent[key] = src.pick(_SPECIAL_FLOATS)
    elif op == 7 and key is not None:
        parent[key] = src.pick(vocabulary()[1])
    elif key is not None:
        parent[key] = _value(src)


def mutated_toml(src: ByteSource) -> str:
    """A seed scenario mutated as ``src`` chooses, as TOML text.

    Parameters
    ----------
    src : ByteSource
        The choices.

    Returns
    -------
    str
        TOML text (not necessarily valid TOML: a mutation can make a key
        both a table and a value, or an array of mixed types).
    """
    doc: dict[str, Any] = _copy(src.pick(seeds()))
    for _ in range(1 + src.below(6)):
        _mutate_once(doc, src)
    return to_toml(doc)


# -- TOML text ----------------------------------------------------------------


def _key(k: Any) -> str:
    k = str(k)
    if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k):
        return k
    return _string(k)


def _string(s: str) -> str:
    out = ['"']
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        elif 0xD800 <= ord(c) <= 0xDFFF:
            out.append("\\ufffd")
        else:
            out.append(c)
    out.append('"')
    return "".join(out)


def _inline(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_inline(x)}" for k, x in v.items()) + "}"
    return repr(v)


def to_toml(doc: dict[str, Any]) -> str:
    """A TOML document of a dict: top-level values, then one table per dict.

    Parameters
    ----------
    doc : dict
        Values: dicts (tables; nested ones inline), lists, strings, numbers
        (NaN and the infinities as TOML has them), booleans, dates.

    Returns
    -------
    str
    """
    lines = [f"{_key(k)} = {_inline(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"\n[{_key(k)}]")
            lines.extend(f"{_key(kk)} = {_inline(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


# -- the check ------------------------------------------------------------------


def _build_and_run(scenario: Any) -> None:
    """Build the core's objects from an accepted scenario, step, run briefly."""
    import numpy as np
    from omnictrl import Controller
    from omnictrl.run.simulate import run_in_core

    short = scenario
    if scenario.n_steps > RUN_STEPS:
        # The noise tables of a long run would take the time; the
        # controller and the run do not depend on the duration otherwise.
        short = scenario.with_values({"sim.duration": RUN_STEPS * scenario.sim.dt})
    ctrl = Controller(short)
    lo = np.asarray(short.controller.tau_min, dtype=np.float64)
    hi = np.asarray(short.controller.tau_max, dtype=np.float64)
    init = short.initial
    state = ctrl.init_state(list(init.q), list(init.V))
    out = ctrl.step(state, 0.0, list(init.q), list(init.V))
    tau = np.asarray(out["tau"], dtype=np.float64)
    assert np.all(np.isfinite(tau)), f"step: torque not finite: {tau}"
    assert np.all((lo <= tau) & (tau <= hi)), f"step: torque {tau} outside [{lo}, {hi}]"
    result, _ = run_in_core(short)
    assert len(result) == short.n_steps + 1, "run: not one row per period"
    wheels = len(tau)
    run_tau = np.stack([result[f"tau_{i + 1}"] for i in range(wheels)], axis=1)
    assert np.all(np.isfinite(run_tau)), "run: torque not finite"
    assert np.all((lo <= run_tau) & (run_tau <= hi)), "run: torque outside the limits"


def _has_empty_key(value: Any) -> bool:
    if isinstance(value, dict):
        return any(k == "" or _has_empty_key(v) for k, v in value.items())
    if isinstance(value, list):
        return any(_has_empty_key(v) for v in value)
    return False


def check_file(path: Path) -> str:
    """Load the scenario file ``path`` and build and run what it describes.

    Parameters
    ----------
    path : Path
        A scenario file.

    Returns
    -------
    str
        ``"accepted"`` or ``"refused"`` (a :class:`omnictrl.ConfigError`
        naming a field, or ``""`` for no single field).

    Raises
    ------
    AssertionError
        If a torque is not finite or not within the limits, or an error
        names no field although the file is TOML (with no key named "").
    Exception
        Anything else the loader or the core raised: a finding.
    """
    from omnictrl import ConfigError, load_scenario

    try:
        scenario = load_scenario(path)
        _build_and_run(scenario)
    except ConfigError as exc:
        assert isinstance(exc.field, str), f"ConfigError.field is {exc.field!r}"
        assert str(exc), "ConfigError without a message"
        if not exc.field:
            # Only a file that is no TOML (or no UTF-8 text) names no field,
            # or one whose offending key is itself named "".
            try:
                doc = tomllib.loads(path.read_bytes().decode("utf-8"))
            except (UnicodeDecodeError, tomllib.TOMLDecodeError):
                pass
            else:
                assert _has_empty_key(doc), f"a ConfigError naming no field: {exc}"
        return "refused"
    return "accepted"


def check_text(data: bytes | str, folder: Path | None = None) -> str:
    """:func:`check_file` of a file holding ``data``.

    Parameters
    ----------
    data : bytes or str
        The file's content (``str`` written as UTF-8).
    folder : Path, optional
        Where to write it (default: a new temporary folder).

    Returns
    -------
    str
        As :func:`check_file`.
    """
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    if folder is None:
        with tempfile.TemporaryDirectory() as tmp:
            return check_text(raw, Path(tmp))
    path = folder / "scenario.toml"
    path.write_bytes(raw)
    return check_file(path)


def scenario_bytes(data: bytes, folder: Path | None = None) -> str:
    """Target ``scenario_bytes``: ``data`` is the scenario file."""
    return check_text(data, folder)


def scenario_toml(data: bytes, folder: Path | None = None) -> str:
    """Target ``scenario_toml``: ``data`` chooses a mutated seed scenario."""
    return check_text(mutated_toml(ByteSource(data)), folder)


TARGETS: dict[str, Callable[[bytes, Path | None], str]] = {
    "scenario_bytes": scenario_bytes,
    "scenario_toml": scenario_toml,
}


def main(argv: list[str]) -> None:
    """Fuzz one target with atheris: ``scenario_fuzz.py TARGET [libFuzzer args]``."""
    import atheris

    if len(argv) < 2 or argv[1] not in TARGETS:
        raise SystemExit(f"usage: {argv[0]} {{{','.join(TARGETS)}}} [libFuzzer options] [corpus]")
    target = TARGETS[argv[1]]
    with atheris.instrument_imports(include=["omnictrl"]):
        import omnictrl.cli
        import omnictrl.run.simulate  # noqa: F401

        seeds()  # loads the scenario modules the loader imports lazily
        check_text(b'name = "warm-up"\n[sim]\nduration = 0.01\n')
    folder = Path(tempfile.mkdtemp(prefix="omnictrl-fuzz-"))
    prefixes = [a.split("=", 1)[1] for a in argv if a.startswith("-artifact_prefix=")]
    prefix = prefixes[-1] if prefixes else "./"

    def one(data: bytes) -> None:
        try:
            target(data, folder)
        except BaseException:
            # Saved here too: a Python exception can end the process before
            # libFuzzer writes its own copy.
            name = hashlib.sha1(data).hexdigest()
            Path(f"{prefix}crash-{name}").write_bytes(data)
            raise

    # libFuzzer runs argv[0] again through the shell (to merge, to fork): a
    # command that starts this Python on this file for this target.
    command = (sys.executable, str(Path(__file__).resolve()), argv[1])
    again = " ".join(shlex.quote(a) for a in command)
    atheris.Setup([again, *argv[2:]], one)
    atheris.Fuzz()


if __name__ == "__main__":
    main(sys.argv)
