"""Scenario files: defaults, round trips, overrides, validation; SimResult and simulate."""

from __future__ import annotations

import contextlib
import math
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
import pytest
from conftest import CORE_COLUMNS, dump_toml, toml_value
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omnictrl import ConfigError, Scenario, SimResult, list_scenarios, load_scenario
from omnictrl.scenario import (
    ControllerParams,
    PlantParams,
    apply_overrides,
    builtin_scenarios,
    parse_override,
)

BUILTINS = tuple(list_scenarios())


def python_checks(overrides: list[str], *, base: str = "paper") -> Scenario:
    """Load with the Python checks only (independent of the native core)."""
    raw = load_scenario(base).to_dict()
    return Scenario.from_dict(raw, overrides=overrides, core_checks=False)


# --------------------------------------------------------------------------
# Built-ins and defaults
# --------------------------------------------------------------------------


def test_builtins_are_listed_with_descriptions() -> None:
    names = list_scenarios()
    assert set(BUILTINS) <= set(names)
    assert names == sorted(names)
    descriptions = builtin_scenarios()
    assert list(descriptions) == names
    assert all(d.strip() for d in descriptions.values())


def test_defaults_are_the_paper_values() -> None:
    s = Scenario()
    assert tuple(s.plant.model_dump().values()) == (9.0, 0.4, 0.05, 11.0, 0.05, 0.02, 1.0)
    assert s.model is None and s.nominal_model == s.plant
    c = s.controller
    assert c.k1 == (0.5,) * 3 and c.k2 == (0.1,) * 3
    assert c.b1 == c.b2 == (0.5,) * 3
    assert c.L1 == c.L2 == (20.0,) * 3
    assert (c.r1, c.r2, c.rho, c.rho_w) == (1.1, 1.1, 2.0, 2.0)
    assert (c.rbf_nodes, c.rbf_centres, c.rbf_centre_range, c.rbf_width) == (
        11,
        None,
        (-1.0, 1.0),
        2.0,
    )
    assert c.tau_min == (-300.0,) * 3 and c.tau_max == (300.0,) * 3
    assert (c.cross_term, c.compensation) == ("nonsingular", "eq7")
    assert (c.cross_eps, c.barrier_clip) == (1e-6, 1e-3)
    r = s.reference
    assert (r.type, r.amplitude, r.omega, r.phase, r.offset) == (
        "sinusoid",
        (1.5, 1.0, 1.0),
        (0.1, 0.2, 0.1),
        (0.0,) * 3,
        (0.0,) * 3,
    )
    d = s.disturbance
    assert (d.amplitude, d.omega, d.phase, d.bias) == (
        (0.01,) * 3,
        (1.0, 2.0, 3.0),
        (0.0,) * 3,
        (0.0,) * 3,
    )
    i = s.initial
    assert (i.q, i.V, i.beta1, i.beta2) == ((0.4, -0.4, 0.3), (0.1,) * 3, (0.0,) * 3, (0.0,) * 3)
    assert tuple(s.sim.model_dump().values()) == (60.0, 1e-3, 1, 0)
    assert s.n_steps == 60_000


def test_paper_is_the_defaults_and_paper_tight_only_tightens_tau() -> None:
    paper = load_scenario("paper")
    assert paper.name == "paper"
    assert paper.model_copy(update={"name": "custom", "description": ""}) == Scenario()
    tight = load_scenario("paper-tight")
    assert tight.name == "paper-tight"
    assert tight.controller.tau_min == (-1.0,) * 3 and tight.controller.tau_max == (1.0,) * 3
    same = tight.with_values(
        {
            "name": paper.name,
            "description": paper.description,
            "controller.tau_min": paper.controller.tau_min,
            "controller.tau_max": paper.controller.tau_max,
        }
    )
    assert same == paper


def test_minimal_file_takes_every_default(write_scenario: Callable[..., Path]) -> None:
    path = write_scenario("[sim]\nduration = 5\n", name="short.toml")
    s = load_scenario(path)
    assert s.name == "short"  # the file's stem when there is no name key
    assert s.sim.duration == 5.0 and isinstance(s.sim.duration, float)
    assert s.plant == PlantParams() and s.controller == ControllerParams()
    assert load_scenario(write_scenario("", name="empty.toml")) == Scenario(name="empty")


def test_name_key_wins_over_the_file_stem(write_scenario: Callable[..., Path]) -> None:
    path = write_scenario('name = "mine"\ndescription = "d"\n', name="other.toml")
    s = load_scenario(path)
    assert (s.name, s.description) == ("mine", "d")


def test_integers_are_accepted_for_floats() -> None:
    s = python_checks(["plant.m=9", "controller.k1=[1, 2, 3]"])
    assert s.plant.m == 9.0 and type(s.plant.m) is float
    assert s.controller.k1 == (1.0, 2.0, 3.0)
    assert all(type(x) is float for x in s.controller.k1)


# --------------------------------------------------------------------------
# Round trips and the core config
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTINS)
def test_show_file_load_round_trip(name: str, write_scenario: Callable[..., Path]) -> None:
    original = load_scenario(name)
    text = original.to_toml()
    path = write_scenario(text, name="copy.toml")
    again = load_scenario(path)
    assert again == original
    assert again.to_toml() == text


def test_round_trip_of_every_kind_of_value(write_scenario: Callable[..., Path]) -> None:
    centres = [[0.1 * j, -0.1 * j, 0.05 * j] for j in range(4)]
    s = python_checks(
        [
            "model.m=10.5",
            "controller.rbf_nodes=4",
            f"controller.rbf_centres={centres}",
            "controller.rbf_centre_range=[-2, 3]",
            "controller.compensation=eq21",
            "controller.cross_term=paper",
            "controller.tau_min=[-1.5, -2, -0.25]",
            "controller.k1=[0.1, 1e-07, 12345.678]",
            "sim.seed=18446744073709551615",
            "sim.substeps=4",
            'description="quotes \\" and \\\\ backslash, tab\\t, unicode θ"',
        ]
    )
    assert s.model is not None and s.model.m == 10.5 and s.model.L == s.plant.L
    assert s.controller.rbf_centres is not None and len(s.controller.rbf_centres) == 4
    again = Scenario.from_toml(s.to_toml(), core_checks=False)
    assert again == s
    path = write_scenario(s.to_toml())
    assert Scenario.from_toml(path.read_text(encoding="utf-8"), core_checks=False) == s


def test_to_config_has_every_key_of_the_core() -> None:
    config = load_scenario("paper").to_config()
    assert set(config) == {
        "plant",
        "model",
        "controller",
        "reference",
        "disturbance",
        "initial",
        "sim",
    }
    assert set(config["plant"]) == {"m", "L", "r", "Iv", "Iw", "c", "n"}
    assert config["model"] == config["plant"]
    assert set(config["controller"]) == {
        "k1",
        "k2",
        "b1",
        "b2",
        "L1",
        "L2",
        "r1",
        "r2",
        "rho",
        "rho_w",
        "rbf_nodes",
        "rbf_centres",
        "rbf_centre_range",
        "rbf_width",
        "tau_min",
        "tau_max",
        "cross_term",
        "cross_eps",
        "compensation",
        "barrier_clip",
        "law",
        "precision",
        "surface",
        "tau_f",
        "lyapunov",
        "rbf",
        "dtau_max",
        "beta2_max",
        "ct_kp",
        "ct_kd",
        "smc_lambda",
        "smc_k",
        "smc_phi",
        "cascade_kp_pose",
        "cascade_kp",
        "cascade_ki",
        "allocation",
        "allocation_regularisation",
        "allocation_max_iterations",
        "frontend_gate",
        "frontend_gate_bound",
        "frontend_gate_periods",
        "frontend_observer",
        "frontend_observer_bandwidth",
        *(
            f"b{g}_{k}"
            for g in (1, 2)
            for k in ("shape", "final", "rate", "time", "table", "lower_ratio")
        ),
        "recovery",
        *(f"recovery_{k}" for k in ("trigger", "margin", "rate", "dwell", "settle")),
    }
    assert config["controller"]["rbf_centres"] is None
    assert config["controller"]["k1"] == [0.5, 0.5, 0.5]
    assert set(config["reference"]) == {"type", "amplitude", "omega", "phase", "offset", "rate"}
    assert set(config["disturbance"]) == {"amplitude", "omega", "phase", "bias"}
    assert set(config["initial"]) == {"q", "V", "beta1", "beta2"}
    assert config["sim"] == {"duration": 60.0, "dt": 0.001, "substeps": 1}
    mismatch = python_checks(["model.m=12"]).to_config()
    assert mismatch["model"]["m"] == 12.0 and mismatch["plant"]["m"] == 9.0


#: Schema keys with no counterpart in the core's defaults: generated signals
#: (noise), their seed, and initial RBF weights (None, zeros in the core).
PYTHON_ONLY_KEYS: dict[str, set[str]] = {
    "disturbance": {"noise_std", "noise_bandwidth"},
    "initial": {"W"},
    "sim": {"seed"},
}


def _plain(value: Any) -> Any:
    """Tuples as lists, recursively (the schema keeps tuples, the core gives lists)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def test_schema_defaults_are_the_cores_defaults() -> None:
    """Every default of the schema, section by section, is the core's (``_core.defaults()``)."""
    core = pytest.importorskip("omnictrl._core")
    from omnictrl.scenario import Disturbance, InitialState, SimSettings, SinusoidReference

    want = core.defaults()
    schema: dict[str, dict[str, Any]] = {
        "plant": PlantParams().model_dump(),
        "model": PlantParams().model_dump(),
        "controller": ControllerParams().model_dump(),
        "reference": SinusoidReference().to_core(),
        "disturbance": Disturbance().model_dump(),
        "initial": InitialState().model_dump(),
        "sim": SimSettings().model_dump(),
    }
    assert set(schema) == set(want)
    for section, values in schema.items():
        ours = {k: _plain(v) for k, v in values.items()}
        extra = PYTHON_ONLY_KEYS.get(section, set())
        assert set(ours) - extra == set(want[section]), section
        for key, value in want[section].items():
            assert ours[key] == value, f"{section}.{key}: schema {ours[key]!r}, core {value!r}"
    # the default reference type is the core's sinusoid
    assert Scenario.from_dict({}, core_checks=False).reference == SinusoidReference()


def test_the_schema_imports_without_the_core_and_its_defaults_are_the_cores() -> None:
    """The schema restates no default of the core: it reads them when a section is built."""
    code = (
        "import sys; sys.modules['omnictrl._core'] = None\n"
        "from omnictrl.scenario import ControllerParams\n"
        "try:\n    ControllerParams()\nexcept ImportError:\n    print('needs the core')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout == "needs the core\n", run.stderr
    core = pytest.importorskip("omnictrl._core")
    k1 = ControllerParams.model_fields["k1"]
    assert k1.default_factory is not None and k1.get_default(call_default_factory=True) == tuple(
        core.defaults()["controller"]["k1"]
    )


def test_h_peak_is_the_peak_of_the_cores_barrier_term() -> None:
    """The feasibility bound on alpha uses max |h(e, b)| / b over |e| < b, from the core's h."""
    core = pytest.importorskip("omnictrl._core")
    from omnictrl.scenario import H_PEAK

    x = np.linspace(-0.999, 0.999, 200_001)
    h = core.barrier_terms(x, 1.0)["h"]
    assert float(np.max(np.abs(h))) == pytest.approx(H_PEAK, rel=1e-7)


# --------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "path", "value"),
    [
        ("plant.m=9.5", ("plant", "m"), 9.5),
        ("controller.k1=[1,1,1]", ("controller", "k1"), [1, 1, 1]),
        (" controller.k1 = [1, 2, 3] ", ("controller", "k1"), [1, 2, 3]),
        ('controller.compensation="eq21"', ("controller", "compensation"), "eq21"),
        ("controller.compensation=eq21", ("controller", "compensation"), "eq21"),
        ("controller.cross_term=nonsingular", ("controller", "cross_term"), "nonsingular"),
        ("sim.substeps=3", ("sim", "substeps"), 3),
        ("sim.dt=1e-4", ("sim", "dt"), 1e-4),
        ("description=a=b", ("description",), "a=b"),
        ("plant.m=inf", ("plant", "m"), math.inf),
        ("plant.m=true", ("plant", "m"), True),
    ],
)
def test_parse_override(text: str, path: tuple[str, ...], value: Any) -> None:
    assert parse_override(text) == (path, value)


@pytest.mark.parametrize(
    "text",
    [
        "plant.m",
        "plant.m=",
        "=3",
        "plant..m=1",
        "a.b.c=1",
        "plant.m=[1,",
        'plant.m="9',
        "plant.m={",
    ],
)
def test_malformed_overrides_are_config_errors(text: str) -> None:
    with pytest.raises(ConfigError):
        parse_override(text)


@pytest.mark.parametrize("text", ["plant.m=1 2", "plant.m=9,5", "plant.m=1\nx=2"])
def test_non_toml_text_is_a_string_and_fails_as_a_type(text: str) -> None:
    with pytest.raises(ConfigError, match="expected a number") as info:
        python_checks([text])
    assert info.value.field == "plant.m"


def test_overrides_apply_in_order_and_leave_the_input_alone() -> None:
    raw = load_scenario("paper").to_dict()
    before = dump_toml(raw)
    out = apply_overrides(raw, ["plant.m=1", "plant.m=2", "model.L=0.5"])
    assert out["plant"]["m"] == 2 and out["model"] == {"L": 0.5}
    assert dump_toml(raw) == before
    s = load_scenario("paper", overrides=["controller.k1=[1,1,1]", "controller.compensation=eq21"])
    assert s.controller.k1 == (1.0, 1.0, 1.0) and s.controller.compensation == "eq21"
    assert s.with_overrides(["plant.m=9.5"]).plant.m == 9.5
    assert load_scenario("paper", overrides=["controller.compensation=eq21"]) == s.with_overrides(
        ["controller.k1=[0.5,0.5,0.5]"]
    )


def test_model_override_falls_back_to_plant_per_key() -> None:
    s = python_checks(["model.m=10", "plant.L=0.3"])
    assert s.model == s.plant.model_copy(update={"m": 10.0})
    assert s.model.L == 0.3


# --------------------------------------------------------------------------
# Validation (Python side): table driven
# --------------------------------------------------------------------------

# (override, field, fragments that must all be in the message)
VALIDATION_CASES: list[tuple[str, str, tuple[str, ...]]] = [
    # unknown sections and keys, with the nearest valid name
    (
        "controller.k3=1",
        "controller.k3",
        ("unknown key controller.k3; did you mean controller.k1?",),
    ),
    ("controller.l1=[1,1,1]", "controller.l1", ("did you mean controller.L1?",)),
    ("plant.mass=9", "plant.mass", ("unknown key plant.mass; did you mean plant.m",)),
    ("controller.zzzzzz=1", "controller.zzzzzz", ("unknown key controller.zzzzzz", "valid keys")),
    (
        "contoller.k1=[1,1,1]",
        "contoller",
        ("unknown section [contoller]; did you mean [controller]?",),
    ),
    ("nmae=x", "nmae", ("unknown key nmae; did you mean name?",)),
    ("seed=3", "seed", ("unknown key seed; did you mean sim.seed?",)),
    ("plant.dt=0.01", "plant.dt", ("unknown key plant.dt; did you mean sim.dt?",)),
    ("reference.amplitdue=[1,1,1]", "reference.amplitdue", ("did you mean reference.amplitude?",)),
    # wrong types
    ('plant.m="heavy"', "plant.m", ('plant.m = "heavy"', "expected a number", "> 0")),
    ("plant.m=true", "plant.m", ("plant.m = true", "expected a number")),
    ("plant.m=[9]", "plant.m", ("expected a number",)),
    ("controller.k1=1", "controller.k1", ("controller.k1 = 1", "expected a list of 3 numbers")),
    ('controller.k1=[1,"a",1]', "controller.k1", ('controller.k1[1] = "a"', "expected a number")),
    ("sim.substeps=1.5", "sim.substeps", ("sim.substeps = 1.5", "expected an integer")),
    ("controller.rbf_nodes=11.0", "controller.rbf_nodes", ("expected an integer",)),
    ("controller.compensation=7", "controller.compensation", ("allowed values",)),
    ("name=3", "name", ("name = 3", "expected a string")),
    ("description=[1]", "description", ("expected a string",)),
    ("plant=3", "plant", ("plant = 3", "expected a table [plant]")),
    # wrong vector lengths
    ("controller.k1=[1,1]", "controller.k1", ("controller.k1 = [1, 1]", "3 numbers", "got 2")),
    ("initial.q=[0,0,0,0]", "initial.q", ("got 4",)),
    ("disturbance.omega=[]", "disturbance.omega", ("got 0",)),
    # non-positive physical parameters
    ("plant.m=-1", "plant.m", ("plant.m = -1: allowed range: > 0",)),
    ("plant.L=0", "plant.L", ("plant.L = 0", "> 0")),
    ("plant.r=0.0", "plant.r", ("plant.r = 0.0", "> 0")),
    ("plant.Iv=-11", "plant.Iv", ("> 0",)),
    ("plant.Iw=0", "plant.Iw", ("> 0",)),
    ("plant.c=-0.02", "plant.c", ("> 0",)),
    ("plant.n=0", "plant.n", ("> 0",)),
    ("model.m=-1", "model.m", ("model.m = -1: allowed range: > 0",)),
    # non-positive bounds and gains
    (
        "controller.b1=[0,0.5,0.5]",
        "controller.b1",
        ("controller.b1[0] = 0", "> 0", "[0, 0.5, 0.5]"),
    ),
    ("controller.b2=[0.5,0.5,-1]", "controller.b2", ("controller.b2[2] = -1", "> 0")),
    ("controller.k1=[0.5,0,0.5]", "controller.k1", ("controller.k1[1] = 0",)),
    ("controller.k2=[-0.1,0.1,0.1]", "controller.k2", ("> 0",)),
    ("controller.L1=[0,20,20]", "controller.L1", ("> 0",)),
    ("controller.L2=[20,20,0]", "controller.L2", ("> 0",)),
    ("controller.r1=0", "controller.r1", ("controller.r1 = 0", "> 0")),
    ("controller.r2=-1.1", "controller.r2", ("> 0",)),
    ("controller.rho=0", "controller.rho", ("controller.rho = 0", "> 0")),
    ("controller.rho_w=-1", "controller.rho_w", (">= 0",)),
    ("controller.rbf_width=0", "controller.rbf_width", ("> 0",)),
    ("controller.cross_eps=0", "controller.cross_eps", ("> 0",)),
    ("controller.barrier_clip=0", "controller.barrier_clip", ("> 0 and < 1",)),
    ("controller.barrier_clip=1", "controller.barrier_clip", ("> 0 and < 1",)),
    # not finite
    ("plant.m=nan", "plant.m", ("plant.m = nan", "finite")),
    ("plant.m=inf", "plant.m", ("plant.m = inf", "finite")),
    ("controller.k1=[1,inf,1]", "controller.k1", ("controller.k1[1] = inf",)),
    (
        "controller.tau_max=[1,1,inf]",
        "controller.tau_max",
        ("controller.tau_max[2] = inf", "finite"),
    ),
    ("reference.amplitude=[nan,0,0]", "reference.amplitude", ("finite",)),
    ("disturbance.bias=[0,-inf,0]", "disturbance.bias", ("finite",)),
    ("initial.q=[nan,0,0]", "initial.q", ("initial.q[0] = nan",)),
    ("initial.beta2=[0,0,inf]", "initial.beta2", ("finite",)),
    ("plant.m=1" + "0" * 400, "plant.m", ("finite",)),
    # simulation settings
    ("sim.dt=0.5", "sim.dt", ("sim.dt = 0.5: allowed range: > 0 and <= 0.1",)),
    ("sim.dt=0", "sim.dt", ("> 0",)),
    ("sim.dt=-1e-3", "sim.dt", ("> 0",)),
    ("sim.duration=0", "sim.duration", ("sim.duration = 0", "> 0")),
    ("sim.duration=1e-4", "sim.duration", ("0 controller periods", "allowed range")),
    ("sim.duration=1e9", "sim.duration", ("controller periods", "allowed range")),
    ("sim.substeps=0", "sim.substeps", ("sim.substeps = 0: allowed range: 1..1000",)),
    ("sim.substeps=1001", "sim.substeps", ("1..1000",)),
    ("sim.seed=-1", "sim.seed", ("sim.seed = -1",)),
    ("sim.seed=18446744073709551616", "sim.seed", ("allowed range",)),
    # torque limits
    (
        "controller.tau_min=[400,-300,-300]",
        "controller.tau_min",
        ("controller.tau_min[0] = 400 > controller.tau_max[0] = 300", "tau_min <= tau_max"),
    ),
    # RBF network
    (
        "controller.rbf_nodes=0",
        "controller.rbf_nodes",
        ("controller.rbf_nodes = 0: allowed range: 1..64",),
    ),
    ("controller.rbf_nodes=65", "controller.rbf_nodes", ("1..64",)),
    ("controller.rbf_centres=[[0,0,0]]", "controller.rbf_centres", ("1 centres", "rbf_nodes = 11")),
    (
        "controller.rbf_centres=[[0,0]]",
        "controller.rbf_centres",
        ("controller.rbf_centres[0]", "3 numbers"),
    ),
    ("controller.rbf_centres=random", "controller.rbf_centres", ('"uniform"',)),
    ("controller.rbf_centres=[[0,nan,0]]", "controller.rbf_centres", ("finite",)),
    ("controller.rbf_centre_range=[1,-1]", "controller.rbf_centre_range", ("lo < hi",)),
    ("controller.rbf_centre_range=[0]", "controller.rbf_centre_range", ("[lo, hi]", "got 1")),
    # enums, with the allowed values listed
    (
        "controller.compensation=eq8",
        "controller.compensation",
        ('controller.compensation = "eq8": allowed values: "eq7", "eq21", "off"',),
    ),
    ("controller.cross_term=singular", "controller.cross_term", ('"nonsingular", "paper"',)),
    ("reference.type=spline", "reference.type", ('reference.type = "spline"', '"sinusoid"')),
]


@pytest.mark.parametrize(
    ("override", "field", "fragments"),
    VALIDATION_CASES,
    ids=[case[0][:40] for case in VALIDATION_CASES],
)
def test_validation_rules(override: str, field: str, fragments: tuple[str, ...]) -> None:
    with pytest.raises(ConfigError) as info:
        python_checks([override])
    err = info.value
    assert err.field == field
    message = str(err)
    if not message.startswith(("unknown", "override")):
        assert message.startswith(field)
    for fragment in fragments:
        assert fragment in message


@pytest.mark.parametrize(
    ("text", "field", "fragment"),
    [
        ("[plant]\nm = -1\n", "plant.m", "plant.m = -1"),
        ("[controler]\nk1 = [1, 1, 1]\n", "controler", "did you mean [controller]"),
        ("plant = 9\n", "plant", "expected a table"),
        ("[plant\nm = 1\n", "", "not valid TOML"),
        ("[plant]\nm = 1\nm = 2\n", "", "not valid TOML"),
        ("[sim]\nduration = 2024-01-01\n", "sim.duration", "expected a number"),
    ],
)
def test_validation_of_files(
    text: str, field: str, fragment: str, write_scenario: Callable[..., Path]
) -> None:
    path = write_scenario(text)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == field
    assert fragment in str(info.value)


def test_scenario_lookup_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="did you mean paper") as info:
        load_scenario("papr")
    assert info.value.field == "scenario"
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="directory"):
        load_scenario(tmp_path)


def test_validate_rechecks_a_replaced_scenario() -> None:
    s = load_scenario("paper")
    bad = s.model_copy(update={"plant": s.plant.model_copy(update={"m": -1.0})})
    with pytest.raises(ConfigError) as info:
        bad.validate()
    assert info.value.field == "plant.m"
    assert s.validate() is s


def test_config_error_is_a_value_error() -> None:
    err = ConfigError("plant.m = -1: allowed range: > 0 and finite", "plant.m")
    assert isinstance(err, ValueError)
    assert str(err) == err.message and err.field == "plant.m"
    again = pickle.loads(pickle.dumps(err))
    assert (str(again), again.field) == (str(err), err.field)


# --------------------------------------------------------------------------
# Property: any mutation of a valid file loads or raises ConfigError
# --------------------------------------------------------------------------

SECTIONS = ("plant", "model", "controller", "reference", "disturbance", "initial", "sim")
KEYS = sorted(
    {
        k
        for table in load_scenario("paper").to_dict().values()
        if isinstance(table, dict)
        for k in table
    }
    | {"name", "description", "bogus", "M", "K1"}
)

scalars = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-3, 0.1, 0.5, 64, 65, 1e300, -0.0]),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["uniform", "eq7", "eq21", "off", "paper", "nonsingular", "sinusoid"]),
)
toml_values = st.recursive(
    scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=5),
        st.dictionaries(st.sampled_from(KEYS), children, max_size=3),
    ),
    max_leaves=12,
)
mutation = st.tuples(
    st.sampled_from([*SECTIONS, "bogus", "name", "description"]),
    st.sampled_from(KEYS),
    st.one_of(st.none(), toml_values),  # None deletes the key
)


@settings(
    derandomize=True,
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(base=st.sampled_from(BUILTINS), mutations=st.lists(mutation, min_size=1, max_size=4))
def test_mutated_files_load_or_raise_config_error(
    base: str, mutations: list[tuple[str, str, Any]]
) -> None:
    doc: dict[str, Any] = load_scenario(base).to_dict()
    for section, key, value in mutations:
        if section in ("name", "description"):
            if value is None:
                doc.pop(section, None)
            else:
                doc[section] = value
            continue
        table = doc.setdefault(section, {})
        if not isinstance(table, dict):
            continue
        if value is None:
            table.pop(key, None)
        else:
            table[key] = value
    text = dump_toml(doc)
    try:
        s = Scenario.from_toml(text)
    except ConfigError as exc:
        assert isinstance(exc.field, str) and str(exc)
        return
    assert Scenario.from_toml(s.to_toml()) == s


@settings(derandomize=True, max_examples=200, deadline=None)
@given(position=st.integers(min_value=0, max_value=10**6), junk=st.text(min_size=1, max_size=6))
def test_corrupted_text_loads_or_raises_config_error(position: int, junk: str) -> None:
    text = load_scenario("paper").to_toml()
    i = position % (len(text) + 1)
    with contextlib.suppress(ConfigError):
        Scenario.from_toml(text[:i] + junk + text[i:])


@settings(derandomize=True, max_examples=200, deadline=None)
@given(override=st.text(max_size=30))
def test_random_overrides_load_or_raise_config_error(override: str) -> None:
    with contextlib.suppress(ConfigError):
        load_scenario("paper", overrides=[override])


# --------------------------------------------------------------------------
# Checks of the native core and their consistency with the Python ones
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("override", "field", "fragment"),
    [
        ("initial.q=[0.6, 0, 0]", "initial.q", "initial.q[0]"),
        ("initial.beta1=[0, 0, -0.3]", "initial.q", "initial.q[2]"),
        ("initial.V=[5, 0, 0]", "initial.V", "initial.V"),
        ("plant.n=1e-200", "plant", "singular"),
        ("model.n=1e-200", "model", "singular"),
    ],
)
def test_model_checks_of_the_core(override: str, field: str, fragment: str) -> None:
    pytest.importorskip("omnictrl._core")
    python_checks([override])  # the Python layer lets it through ...
    with pytest.raises(ConfigError) as info:  # ... and the core refuses it
        load_scenario("paper", overrides=[override])
    assert type(info.value) is ConfigError
    assert info.value.field == field
    assert fragment in str(info.value)


# (section, key, bad value) that the Python layer and the core both refuse
COMMON_RULES: list[tuple[str, str, Any]] = [
    ("plant", "m", -1.0),
    ("plant", "c", 0.0),
    ("model", "Iv", 0.0),
    ("controller", "k1", [0.5, 0.0, 0.5]),
    ("controller", "k2", [-1.0, 0.1, 0.1]),
    ("controller", "b1", [0.0, 0.5, 0.5]),
    ("controller", "b2", [0.5, 0.5, 0.0]),
    ("controller", "L1", [0.0, 20.0, 20.0]),
    ("controller", "L2", [20.0, -1.0, 20.0]),
    ("controller", "r1", 0.0),
    ("controller", "r2", -1.0),
    ("controller", "rho", 0.0),
    ("controller", "rho_w", -1.0),
    ("controller", "rbf_width", 0.0),
    ("controller", "rbf_nodes", 0),
    ("controller", "rbf_nodes", 65),
    ("controller", "tau_min", [400.0, -300.0, -300.0]),
    ("controller", "tau_max", [300.0, math.inf, 300.0]),
    ("controller", "barrier_clip", 1.0),
    ("controller", "compensation", "eq8"),
    ("controller", "cross_term", "singular"),
    ("reference", "type", "helix"),
    ("reference", "omega", [math.nan, 0.1, 0.1]),
    ("disturbance", "amplitude", [math.inf, 0.0, 0.0]),
    ("initial", "q", [math.nan, 0.0, 0.0]),
    ("sim", "dt", 0.0),
    ("sim", "duration", -1.0),
    ("sim", "substeps", 0),
]


@pytest.mark.parametrize(("section", "key", "value"), COMMON_RULES)
def test_python_and_core_agree_on_field_names(section: str, key: str, value: Any) -> None:
    core = pytest.importorskip("omnictrl._core")
    field = f"{section}.{key}"
    with pytest.raises(ConfigError) as ours:
        python_checks([f"{field}={_toml(value)}"])
    assert ours.value.field == field
    config = load_scenario("paper").to_config()
    config[section][key] = value
    with pytest.raises(core.ConfigError) as theirs:
        core.validate(config)
    assert theirs.value.args[1] == field
    assert theirs.value.args[0].startswith(field)


def _toml(value: Any) -> str:
    return toml_value(value)


# --------------------------------------------------------------------------
# SimResult (synthetic data) and simulate (native core)
# --------------------------------------------------------------------------


def test_sim_result_access(synthetic_result: SimResult) -> None:
    r = synthetic_result
    n = len(r)
    assert r.n_rows == n == r.data.shape[0] and r.columns == CORE_COLUMNS
    assert r["e1_x"].shape == (n,)
    np.testing.assert_array_equal(r.t, np.arange(n) * 0.01)
    assert r.dt == 0.01
    e1 = r.vec("e1")
    assert e1.shape == (n, 3)
    np.testing.assert_array_equal(e1[:, 1], r["e1_y"])
    assert r.vec("tau").shape == (n, 3)
    np.testing.assert_array_equal(r.vec("tau")[:, 2], r["tau_3"])
    np.testing.assert_array_equal(r.vec("q"), r.data[:, 1:4])
    np.testing.assert_array_equal(r.vec("V")[:, 2], r["omega"])
    np.testing.assert_array_equal(r.vec("q_ref")[:, 0], r["x_ref"])
    np.testing.assert_array_equal(r.vec("alpha_dot")[:, 0], r["alpha_dot_x"])
    assert "e1_x" in r and "e9_x" not in r
    with pytest.raises(KeyError, match="did you mean"):
        r["e1_z"]
    with pytest.raises(KeyError):
        r.vec("nothing")
    with pytest.raises(ValueError):
        r.data[0, 0] = 1.0  # read-only
    frame = r.to_pandas()
    assert list(frame.columns) == list(CORE_COLUMNS) and frame.shape == r.data.shape
    frame.iloc[0, 0] = 5.0  # a copy, writable
    assert r.t[0] == 0.0


def test_sim_result_rejects_mismatched_shapes() -> None:
    with pytest.raises(ValueError):
        SimResult(data=np.zeros((3, 2)), columns=("t",), params={}, name="x", info={})
    with pytest.raises(ValueError):
        SimResult(data=np.zeros((3, 2)), columns=("t", "t"), params={}, name="x", info={})


def test_sim_result_metrics_delegates(synthetic_result: SimResult) -> None:
    pytest.importorskip("omnictrl.analysis.metrics")
    m = synthetic_result.metrics()
    assert m["constraint_held"] is True


def test_import_does_not_need_matplotlib() -> None:
    code = "import sys, omnictrl; assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
    assert omnictrl.__version__


def test_simulate_runs_the_core(write_scenario: Callable[..., Path]) -> None:
    core = pytest.importorskip("omnictrl._core")
    s = load_scenario("paper", overrides=["sim.duration=0.5"])
    r = omnictrl.simulate(s)
    assert r.data.shape == (s.n_steps + 1, len(core.columns()))
    assert r.columns == tuple(core.columns()) == CORE_COLUMNS
    assert r.params == s.to_config() and r.name == "paper" and r.scenario == s
    assert r.info["n_steps"] == s.n_steps == 500
    np.testing.assert_allclose(r.t, np.arange(501) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.vec("q")[0], s.initial.q)
    assert np.all(r["constraint_ok"] == 1.0)
    by_name = omnictrl.simulate("paper", overrides=["sim.duration=0.5"])
    np.testing.assert_array_equal(by_name.data, r.data)
    by_path = omnictrl.simulate(write_scenario(s.to_toml()))
    np.testing.assert_array_equal(by_path.data, r.data)
    tight = omnictrl.simulate(s, overrides=["controller.tau_max=[1,1,1]"])
    assert tight.params["controller"]["tau_max"] == [1.0, 1.0, 1.0]


def test_simulate_refuses_invalid_scenarios() -> None:
    pytest.importorskip("omnictrl._core")
    with pytest.raises(ConfigError) as info:
        omnictrl.simulate("paper", overrides=["plant.m=-1"])
    assert info.value.field == "plant.m"
    s = load_scenario("paper")
    bad = s.model_copy(update={"initial": s.initial.model_copy(update={"q": (0.6, 0.0, 0.0)})})
    with pytest.raises(ConfigError) as info:
        omnictrl.simulate(bad)
    assert info.value.field == "initial.q"


def test_docs_list_every_field_with_its_default() -> None:
    docs = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
    text = docs.read_text(encoding="utf-8")
    resolved = Scenario().to_dict()
    for section, table in resolved.items():
        if not isinstance(table, dict):
            continue
        start = text.index(f"### `[{section}]`")
        end = text.find("\n### ", start + 1)
        chunk = text[start : end if end >= 0 else None]
        for key, value in table.items():
            rows = [line for line in chunk.splitlines() if line.startswith(f"| `{key}` |")]
            assert len(rows) == 1, f"{section}.{key} is not documented"
            assert f"`{toml_value(value)}`" in rows[0], f"default of {section}.{key}"
