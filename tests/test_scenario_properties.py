"""Properties of scenario loading, checked on generated input (hypothesis, derandomized).

* Random valid scenarios (every reference type, random physical parameters,
  gains, noise and initial states inside the barrier bounds) load, keep their
  values and survive a TOML round trip.
* Random text mutations of valid files (a deleted key, a value of another
  type, a perturbed number, a renamed key, a truncated text) either load or
  raise ``ConfigError``, never another exception.
* The command line answers such files with status 0 or 2, never a traceback.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from conftest import dump_toml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omnictrl import ConfigError, Scenario, list_scenarios, load_scenario
from omnictrl import references as _references
from omnictrl.cli import main
from omnictrl.scenario import _initial_errors

SETTINGS: dict[str, Any] = dict(
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# --------------------------------------------------------------------------
# Random valid scenarios
# --------------------------------------------------------------------------


def _pos(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Positive floats spread over [lo, hi] on a log scale."""
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


def _vec(strategy: st.SearchStrategy[float]) -> st.SearchStrategy[list[float]]:
    return st.lists(strategy, min_size=3, max_size=3)


_real = st.floats(-3.0, 3.0, allow_nan=False)
_plant = st.fixed_dictionaries(
    {
        "m": _pos(1.0, 50.0),
        "L": _pos(0.1, 1.0),
        "r": _pos(0.02, 0.2),
        "Iv": _pos(0.5, 50.0),
        "Iw": _pos(0.005, 0.5),
        "c": _pos(0.001, 1.0),
        "n": _pos(0.5, 50.0),
    }
)

_waypoints = st.integers(2, 6).flatmap(
    lambda n: st.fixed_dictionaries(
        {
            "type": st.just("waypoints"),
            "poses": st.lists(_vec(st.floats(-2.0, 2.0)), min_size=n, max_size=n),
            "times": st.lists(_pos(0.5, 5.0), min_size=n, max_size=n).map(
                lambda gaps: [float(x) for x in np.cumsum(gaps) - gaps[0]]
            ),
        }
    )
)
_reference = st.one_of(
    st.fixed_dictionaries(
        {
            "type": st.just("sinusoid"),
            "amplitude": _vec(_real),
            "omega": _vec(st.floats(-1.0, 1.0)),
            "phase": _vec(_real),
            "offset": _vec(_real),
            "rate": _vec(st.floats(-0.2, 0.2)),
        }
    ),
    st.fixed_dictionaries(
        {
            "type": st.just("circle"),
            "radius": _pos(0.1, 5.0),
            "omega": st.floats(-0.5, 0.5),
            "centre": st.lists(_real, min_size=2, max_size=2),
            "phase": _real,
            "heading": st.sampled_from(["tangent", "fixed"]),
            "theta0": _real,
        }
    ),
    st.fixed_dictionaries(
        {
            "type": st.just("lemniscate"),
            "a": _pos(0.1, 3.0),
            "omega": st.floats(-0.5, 0.5),
            "centre": st.lists(_real, min_size=2, max_size=2),
            "phase": _real,
            "theta0": _real,
            "theta_amplitude": st.floats(-1.0, 1.0),
        }
    ),
    _waypoints,
)
_controller = st.fixed_dictionaries(
    {
        "k1": _vec(_pos(0.05, 5.0)),
        "k2": _vec(_pos(0.05, 5.0)),
        "b1": _vec(_pos(0.2, 2.0)),
        "b2": _vec(_pos(0.5, 3.0)),
        "L1": _vec(_pos(1.0, 40.0)),
        "L2": _vec(_pos(1.0, 40.0)),
        "rho": _pos(0.1, 10.0),
        "rho_w": st.floats(0.0, 5.0),
        "rbf_nodes": st.integers(1, 64),
        "rbf_width": _pos(0.1, 5.0),
        "compensation": st.sampled_from(["eq7", "eq21", "off"]),
        "cross_term": st.sampled_from(["nonsingular", "paper"]),
    }
).flatmap(
    lambda c: st.tuples(st.just(c), _vec(st.floats(0.1, 300.0)), _vec(st.floats(0.1, 300.0))).map(
        lambda t: {**t[0], "tau_min": [-x for x in t[1]], "tau_max": t[2]}
    )
)
_noise = st.fixed_dictionaries(
    {"q_std": _vec(st.floats(0.0, 0.01)), "V_std": _vec(st.floats(0.0, 0.05))}
)
_disturbance = st.fixed_dictionaries(
    {
        "amplitude": _vec(st.floats(-0.1, 0.1)),
        "bias": _vec(st.floats(-0.05, 0.05)),
        "noise_std": _vec(st.floats(0.0, 0.2)),
        # below the Nyquist frequency of the longest dt (100 Hz): exp(log(100)) is
        # 100.00000000000004, out of range when sim.dt = 5e-3
        "noise_bandwidth": _pos(0.1, 99.0),
    }
)
_sim = st.fixed_dictionaries(
    {
        "duration": _pos(0.01, 20.0),
        "dt": st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3, 5e-3]),
        "substeps": st.integers(1, 8),
        "seed": st.integers(0, 2**64 - 1),
    }
)


@st.composite
def valid_documents(draw: st.DrawFn) -> dict[str, Any]:
    """A scenario document that must validate, with its initial state inside the bounds."""
    doc: dict[str, Any] = {
        "name": draw(st.text(max_size=12)),
        "description": draw(st.text(max_size=40)),
        "plant": draw(_plant),
        "controller": draw(_controller),
        "reference": draw(_reference),
        "disturbance": draw(_disturbance),
        "noise": draw(_noise),
        "sim": draw(_sim),
    }
    if draw(st.booleans()):
        doc["model"] = {k: v * draw(st.floats(0.7, 1.3)) for k, v in draw(_plant).items()}
    draft = Scenario.from_dict({**doc, "initial": {"V": [0.0, 0.0, 0.0]}}, core_checks=False)
    q_r0 = _references.evaluate(draft.reference, 0.0)[0][0]
    b1 = np.asarray(draft.controller.b1)
    start = q_r0 + np.asarray(draw(_vec(st.floats(-0.8, 0.8)))) * b1
    draft = Scenario.from_dict(
        {**doc, "initial": {"q": start.tolist(), "V": [0.0, 0.0, 0.0]}}, core_checks=False
    )
    alpha = _initial_errors(draft)[2]
    b2 = np.asarray(draft.controller.b2)
    V = alpha + np.asarray(draw(_vec(st.floats(-0.8, 0.8)))) * b2
    doc["initial"] = {"q": start.tolist(), "V": V.tolist()}
    nodes = doc["controller"]["rbf_nodes"]
    if draw(st.booleans()):
        row = st.lists(st.floats(-1.0, 1.0), min_size=nodes, max_size=nodes)
        doc["initial"]["W"] = [draw(row) for _ in range(3)]
    return doc


@settings(**SETTINGS, max_examples=60)
@given(doc=valid_documents())
def test_random_valid_scenarios_load(doc: dict[str, Any]) -> None:
    s = Scenario.from_toml(dump_toml(doc))
    assert s.name == doc["name"] and s.description == doc["description"]
    assert s.plant.m == doc["plant"]["m"] and s.controller.b1 == tuple(doc["controller"]["b1"])
    assert s.reference.type == doc["reference"]["type"]
    assert s.sim.seed == doc["sim"]["seed"] and s.sim.substeps == doc["sim"]["substeps"]
    assert s.initial.q == tuple(doc["initial"]["q"])
    if "model" in doc:
        assert s.model is not None and s.model.Iv == doc["model"]["Iv"]
    assert Scenario.from_toml(s.to_toml()) == s
    assert Scenario.from_dict(s.to_dict()) == s


# --------------------------------------------------------------------------
# Random text mutations of valid files
# --------------------------------------------------------------------------

#: The canonical text of every built-in scenario, and a few sparse files.
BASE_TEXTS: list[str] = [load_scenario(name).to_toml() for name in list_scenarios()] + [
    "",
    '[reference]\ntype = "waypoints"\nposes = [[0, 0, 0], [0.5, 0.2, 0.1], [1, 1, 0.5]]\n'
    "times = [0, 8, 20]\n",
    '[reference]\ntype = "circle"\nradius = 0.5\ncentre = [0.0, 0.5]\n'
    "[controller]\nrbf_nodes = 3\nrbf_centres = [[0, 0, 0], [0.5, 0.5, 0.5], [-1, -1, -1]]\n"
    "[initial]\nW = [[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3]]\n",
]

_ASSIGNMENT = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_]*)\s*=\s*(?P<value>.*?)\s*(#.*)?$")
_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
_OTHER_TYPES = [
    '"text"',
    "true",
    "1",
    "-1",
    "0",
    "2.5",
    "[]",
    "[1, 2]",
    "[1, 2, 3]",
    "[1, 2, 3, 4]",
    '["a", "b", "c"]',
    "[[1, 2, 3]]",
    "{ a = 1 }",
    "1979-05-27",
    "nan",
    "-inf",
    '"uniform"',
    '"zeros"',
    '"missing.npy"',
]


def _assignment_lines(lines: list[str]) -> list[int]:
    return [i for i, line in enumerate(lines) if _ASSIGNMENT.match(line)]


def _rename(key: str, how: int, char: str) -> str:
    if how == 0 and len(key) > 1:
        return key[1:]  # drop a character
    if how == 1:
        return key + char  # append one
    if how == 2 and len(key) > 1:
        return key[1] + key[0] + key[2:]  # swap two
    if how == 3:
        return key.swapcase()
    return char + key


@st.composite
def mutated_texts(draw: st.DrawFn) -> str:
    """A valid file with one to three text mutations applied."""
    text = draw(st.sampled_from(BASE_TEXTS))
    for _ in range(draw(st.integers(1, 3))):
        lines = text.split("\n")
        kind = draw(st.sampled_from(["delete", "retype", "perturb", "rename", "truncate"]))
        candidates = _assignment_lines(lines)
        if kind == "truncate" or not candidates:
            text = text[: draw(st.integers(0, len(text)))]
            continue
        i = draw(st.sampled_from(candidates))
        match = _ASSIGNMENT.match(lines[i])
        assert match is not None
        key, value = match.group("key"), match.group("value")
        if kind == "delete":
            del lines[i]
        elif kind == "retype":
            lines[i] = f"{key} = {draw(st.sampled_from(_OTHER_TYPES))}"
        elif kind == "rename":
            char = draw(st.sampled_from(["s", "_", "1", "x"]))
            lines[i] = lines[i].replace(key, _rename(key, draw(st.integers(0, 4)), char), 1)
        else:  # perturb one number of the value
            numbers = list(_NUMBER.finditer(value))
            if not numbers:
                lines[i] = f"{key} = {draw(st.sampled_from(_OTHER_TYPES))}"
            else:
                m = draw(st.sampled_from(numbers))
                x = float(m.group(0))
                new = draw(
                    st.sampled_from(
                        [
                            -x,
                            0.0,
                            x * 10.0,
                            x * 1e-6,
                            x + 1.0,
                            x - 1.0,
                            x * 1e300,
                            x + 0.5,
                        ]
                    )
                )
                token = repr(float(new)) if "." in m.group(0) or "e" in m.group(0) else None
                if token is None:
                    token = str(int(new)) if math.isfinite(new) and new == int(new) else repr(new)
                token = {"inf": "inf", "-inf": "-inf", "nan": "nan"}.get(token, token)
                value = value[: m.start()] + token + value[m.end() :]
                lines[i] = f"{key} = {value}"
        text = "\n".join(lines)
    return text


@settings(**SETTINGS, max_examples=250)
@given(text=mutated_texts())
def test_mutated_text_loads_or_raises_config_error(text: str) -> None:
    try:
        s = Scenario.from_toml(text)
    except ConfigError as exc:
        assert isinstance(exc.field, str) and str(exc)
        return
    # what loads is a complete scenario: its canonical text loads to the same value
    assert Scenario.from_toml(s.to_toml()) == s


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@settings(**SETTINGS, max_examples=120)
@given(text=mutated_texts(), command=st.sampled_from(["validate", "show"]))
def test_cli_answers_mutated_files_with_0_or_2(text: str, command: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mutated.toml"
        path.write_text(text, encoding="utf-8")
        code, out, err = _cli(command, str(path))
        assert code in (0, 2), err
        assert "Traceback" not in err
        if code == 2:
            assert out == "" and err.startswith("omnictrl: error: ")
        elif command == "validate":
            assert out.startswith("ok\n")
        else:
            assert Scenario.from_toml(out) == load_scenario(path)


@settings(**SETTINGS, max_examples=60)
@given(
    override=st.tuples(
        st.sampled_from(
            [
                "plant.m",
                "controller.k1",
                "controller.rbf_nodes",
                "reference.type",
                "reference.radius",
                "initial.W",
                "sim.dt",
                "sim.seed",
                "noise.q_std",
                "disturbance.noise_bandwidth",
            ]
        ),
        st.sampled_from([*_OTHER_TYPES, "0.05", "[0.1, 0.1, 0.1]", "circle", "waypoints"]),
    )
)
def test_cli_answers_random_overrides_with_0_or_2(override: tuple[str, str]) -> None:
    key, value = override
    code, _, err = _cli("validate", "paper", "--set", f"{key}={value}")
    assert code in (0, 2), err
    assert "Traceback" not in err
