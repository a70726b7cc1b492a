"""Typed changes (Scenario.with_values), switching the reference type, every error at once."""

from __future__ import annotations

import pickle
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from omnictrl import ConfigError, Scenario, load_scenario
from omnictrl.scenario import (
    REFERENCE_TYPES,
    CircleReference,
    ControllerParams,
    LemniscateReference,
    SinusoidReference,
    WaypointsReference,
)

# --------------------------------------------------------------------------
# with_values
# --------------------------------------------------------------------------


def test_with_values_takes_python_values() -> None:
    paper = load_scenario("paper")
    s = paper.with_values(
        {
            "controller.k1": (1.0, 2.0, 3.0),
            "plant.m": 9.5,
            "controller.compensation": "eq21",
            "sim.substeps": 2,
            "description": "changed",
            "controller.rbf": False,
        }
    )
    assert s.controller.k1 == (1.0, 2.0, 3.0) and s.plant.m == 9.5
    assert s.controller.compensation == "eq21" and s.sim.substeps == 2
    assert (s.name, s.description, s.controller.rbf) == ("paper", "changed", False)
    assert paper.controller.k1 == (0.5, 0.5, 0.5)  # the original is unchanged
    same = paper.with_overrides(
        [
            "controller.k1=[1, 2, 3]",
            "plant.m=9.5",
            "controller.compensation=eq21",
            "sim.substeps=2",
            "description=changed",
            "controller.rbf=false",
        ]
    )
    assert s == same


def test_with_values_accepts_numpy_values() -> None:
    s = load_scenario("paper").with_values(
        {"controller.k1": np.array([1.0, 1.0, 1.0]), "plant.m": np.float32(9.5)}
    )
    assert s.controller.k1 == (1.0, 1.0, 1.0) and type(s.controller.k1[0]) is float
    assert s.plant.m == 9.5


def test_with_values_creates_the_model_from_the_plant() -> None:
    s = load_scenario("paper").with_values({"plant.L": 0.3, "model.m": 10.0})
    assert s.model is not None and (s.model.m, s.model.L) == (10.0, 0.3)


@pytest.mark.parametrize(
    ("changes", "field", "fragment"),
    [
        ({"plant.m": -1.0}, "plant.m", "plant.m = -1.0: allowed range: > 0 and finite"),
        ({"controller.k1": (1.0, 1.0)}, "controller.k1", "expected a list of 3 numbers, got 2"),
        ({"controller.k3": (1.0, 1.0, 1.0)}, "controller.k3", "did you mean controller.k1?"),
        ({"plant.dt": 0.01}, "plant.dt", "did you mean sim.dt?"),
        ({"contoller.k1": (1.0, 1.0, 1.0)}, "contoller", "did you mean [controller]?"),
        ({"sim.substeps": 1.5}, "sim.substeps", "expected an integer"),
        ({"controller.law": "pid"}, "controller.law", 'allowed values: "blf-dsc"'),
        ({"a.b.c": 1}, "a.b.c", "expected a path section.key"),
    ],
)
def test_with_values_raises_the_errors_of_a_file(
    changes: dict[str, object], field: str, fragment: str
) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario("paper").with_values(changes)
    assert info.value.field == field
    assert fragment in str(info.value)


# --------------------------------------------------------------------------
# Switching the reference type
# --------------------------------------------------------------------------


def _python_checks(base: str, overrides: list[str]) -> Scenario:
    """Load with the schema's checks only (a new reference may not start at the robot)."""
    return Scenario.from_dict(load_scenario(base).to_dict(), overrides=overrides, core_checks=False)


@pytest.mark.parametrize("kind", list(REFERENCE_TYPES))
def test_every_reference_type_is_one_override_away(kind: str) -> None:
    for base in ("paper", "circle", "lemniscate"):
        s = _python_checks(base, [f"reference.type={kind}"])
        if kind == load_scenario(base).reference.type:
            assert s == load_scenario(base)
        else:
            assert s.reference == REFERENCE_TYPES[kind]()
    assert load_scenario("paper").with_values({"reference.type": "lemniscate"}).reference == (
        LemniscateReference()
    )


def test_a_switch_keeps_the_other_reference_changes_of_the_same_call() -> None:
    s = _python_checks(
        "paper", ["reference.radius=2", "reference.type=circle", "reference.omega=0.1"]
    )
    assert s.reference == CircleReference(radius=2.0, omega=0.1)
    t = load_scenario("paper").with_values({"reference.type": "lemniscate", "reference.a": 1.0})
    assert t.reference == LemniscateReference(a=1.0)


def test_a_file_whose_reference_type_is_overridden(
    write_scenario: Callable[..., Path],
) -> None:
    path = write_scenario(
        '[reference]\ntype = "sinusoid"\namplitude = [1, 1, 1]\nomega = [0.1, 0.1, 0.1]\n'
    )
    s = Scenario.from_toml(
        path.read_text(encoding="utf-8"), overrides=["reference.type=waypoints"], core_checks=False
    )
    assert s.reference == WaypointsReference()
    untyped = write_scenario("[reference]\nomega = [0.1, 0.1, 0.1]\n", name="untyped.toml")
    start_at_the_robot = ["reference.centre=[-0.6, -0.4]", "reference.heading=fixed"]
    circle = load_scenario(untyped, overrides=["reference.type=circle", *start_at_the_robot])
    assert circle.reference == CircleReference(centre=(-0.6, -0.4), heading="fixed")
    assert load_scenario(untyped, overrides=["reference.type=sinusoid"]).reference == (
        SinusoidReference(omega=(0.1, 0.1, 0.1))
    )


def test_a_key_of_the_old_type_set_with_the_switch_is_still_an_error() -> None:
    with pytest.raises(ConfigError, match=re.escape('it is a key of reference.type = "sinusoid"')):
        load_scenario("paper", overrides=["reference.amplitude=[1,1,1]", "reference.type=circle"])


# --------------------------------------------------------------------------
# Every error at once
# --------------------------------------------------------------------------


def test_every_error_of_a_file_is_reported(write_scenario: Callable[..., Path]) -> None:
    path = write_scenario(
        'nmae = "x"\n[plant]\nm = -1\nmass = 3\n[controller]\nk1 = [0, 1, "a"]\nk2 = [1, 1]\n'
        'tau_min = [-1, 2, -1]\ntau_max = [1, 1, 1]\n[reference]\ntype = "circle"\n'
        "radius = 0\namplitude = [1, 1, 1]\n[sim]\nsubsteps = 0\n"
    )
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    err = info.value
    assert [e.field for e in err.errors] == [
        "nmae",
        "plant.mass",
        "plant.m",
        "controller.k1",
        "controller.k1",
        "controller.k2",
        "reference.amplitude",
        "reference.radius",
        "sim.substeps",
    ]
    assert [e.location for e in err.errors][3:5] == ["controller.k1[0]", "controller.k1[2]"]
    assert err.field == "nmae" and err.location == "nmae"
    lines = str(err).splitlines()
    assert len(lines) == len(err.errors)
    assert lines[0] == "unknown key nmae; did you mean name?"
    assert lines[3] == (
        'controller.k1[0] = 0: allowed range: > 0 and finite (in controller.k1 = [0, 1, "a"])'
    )
    assert lines[4].startswith('controller.k1[2] = "a": expected a number')
    # tau_min > tau_max is a rule of [controller]: checked once its keys are valid
    assert not any("tau_min" in line for line in lines)
    again = pickle.loads(pickle.dumps(err))
    assert (str(again), again.field, len(again.errors)) == (str(err), err.field, len(err.errors))


def test_rules_of_a_valid_section_are_reported_with_the_errors_of_others() -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario("paper", overrides=["plant.m=0", "controller.tau_min=[400, 0, 0]"])
    assert [e.field for e in info.value.errors] == ["plant.m", "controller.tau_min"]


def test_model_errors_come_from_model_keys_only() -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario("paper", overrides=["plant.m=-1", "model.L=0.3"])
    assert [e.field for e in info.value.errors] == ["plant.m"]


def test_direct_construction_is_validated_too() -> None:
    with pytest.raises(ValueError, match="greater than 0"):
        Scenario(plant={"m": -1.0})
    with pytest.raises(ValueError, match="tau_min"):
        Scenario(controller=ControllerParams(tau_min=(400.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match=r"initial\.W: shape"):
        Scenario(initial={"W": [[0.0], [0.0], [0.0]]})


# --------------------------------------------------------------------------
# Checked once
# --------------------------------------------------------------------------


def test_a_loaded_scenario_is_core_checked_once() -> None:
    pytest.importorskip("omnictrl._core")
    s = load_scenario("paper")
    assert s.core_checked
    assert s.validate() is s
    assert not Scenario().core_checked  # built, schema-checked, but not by the core
    assert Scenario().validate().core_checked
    assert s.with_values({"plant.m": 9.5}).core_checked
    copy = s.model_copy(update={"name": "other"})
    assert not copy.core_checked and copy == s.model_copy(update={"name": "other"})
    assert not Scenario.from_dict(s.to_dict(), core_checks=False).core_checked
    assert s == Scenario.from_dict(s.to_dict(), name="paper", core_checks=False)
