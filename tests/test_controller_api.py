"""The robot-builder API: ``omnictrl._core.Controller`` in a user's own loop.

``Controller(config)`` builds the paper's controller from a config dict (its
``controller`` section and the nominal model, ``model`` or else ``plant``).
``init_state(q, v, qr, qr_dot, beta1=None, beta2=None)`` returns the initial
controller state (W = 0, xi1 = alpha(0), xi2 = 0); ``step(state, t, q, v,
qr, qr_dot, dt)`` computes the torque of one control period from the
measurement and the reference at ``t``, advances ``state`` in place and
returns a dict of the torque and the step report.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

core = pytest.importorskip("omnictrl._core")

TESTS_DIR = Path(__file__).resolve().parent
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import oracle  # noqa: E402 - after the sys.path entry above

DT = 1e-3
ARRAY_KEYS = (
    "tau_cmd",
    "tau",
    "e1",
    "e2",
    "alpha",
    "alpha_dot",
    "lambda1",
    "lambda2",
    "nn",
    "beta1",
    "beta2",
    "dtau",
    "margin1",
    "margin2",
    "unmet",
    "b1_upper",
    "b1_lower",
    "b2_upper",
    "b2_lower",
    "b1_before",
    "b2_before",
)
FLAG_KEYS = ("constraint_ok", "clipped", "input_ok", "finite_ok", "bounds_nominal")
INPUTS = ("q", "v", "qr", "qr_dot")


def paper_config(**controller: Any) -> dict[str, Any]:
    """The resolved ``paper`` config, with optional controller overrides."""
    config: dict[str, Any] = omnictrl.load_scenario("paper").to_config()
    config["controller"].update(controller)
    return config


@pytest.fixture(scope="module")
def config() -> dict[str, Any]:
    """The ``paper`` config dict."""
    return paper_config()


@pytest.fixture(scope="module")
def controller(config: dict[str, Any]) -> Any:
    """The paper's controller."""
    return core.Controller(config)


@pytest.fixture(scope="module")
def inputs(config: dict[str, Any]) -> dict[str, np.ndarray]:
    """The measurement and reference of the paper's run at t = 0."""
    q_r, q_r_dot = oracle.reference(0.0, config["reference"])
    return {
        "q": np.asarray(config["initial"]["q"], dtype=np.float64),
        "v": np.asarray(config["initial"]["V"], dtype=np.float64),
        "qr": q_r,
        "qr_dot": q_r_dot,
    }


def fresh_state(controller: Any, inputs: dict[str, np.ndarray]) -> Any:
    """A controller state initialised from ``inputs``."""
    return controller.init_state(inputs["q"], inputs["v"], inputs["qr"], inputs["qr_dot"])


def step(controller: Any, state: Any, t: float, inputs: dict[str, Any]) -> dict[str, Any]:
    """One ``Controller.step`` with the named inputs."""
    out: dict[str, Any] = controller.step(
        state, t, inputs["q"], inputs["v"], inputs["qr"], inputs["qr_dot"], DT
    )
    return out


def assert_same_output(a: dict[str, Any], b: dict[str, Any]) -> None:
    """Two step outputs are bit-identical."""
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert a[key] == b[key], key


def state_tuple(state: Any) -> tuple[Any, ...]:
    """The visible part of a controller state: beta1, beta2, xi1, xi2."""
    return (*state.beta, *state.xi)


# --------------------------------------------------------------------------
# Construction and signatures
# --------------------------------------------------------------------------


def parameters(method: Any) -> list[str]:
    """Parameter names (with defaults) of a native method, from its text signature."""
    text = str(method.__text_signature__)
    assert text.startswith("(") and text.endswith(")"), text
    names = [p.strip() for p in text[1:-1].split(",")]
    return [p for p in names if p not in ("$self", "/")]


def test_signatures() -> None:
    assert parameters(core.Controller.init_state) == [
        *INPUTS,
        "beta1=None",
        "beta2=None",
    ]
    assert parameters(core.Controller.step) == ["state", "t", *INPUTS, "dt", "qr_ddot=None"]


def test_builds_from_the_paper_config(config: dict[str, Any]) -> None:
    assert isinstance(core.Controller(config), core.Controller)
    # Without a model section the plant is the nominal model.
    without_model = {k: v for k, v in config.items() if k != "model"}
    assert isinstance(core.Controller(without_model), core.Controller)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda c: c.pop("controller"), "controller"),
        (lambda c: c["controller"].update(k1=[-1.0, 0.5, 0.5]), "controller.k1"),
        (lambda c: c["controller"].update(b2=[0.5, 0.5]), "controller.b2"),
        (lambda c: c["controller"].update(compensation="eq8"), "controller.compensation"),
        (lambda c: c["controller"].update(cross_term="exact"), "controller.cross_term"),
    ],
)
def test_invalid_config_raises_config_error(
    edit: Callable[[dict[str, Any]], object], field: str
) -> None:
    config = paper_config()
    edit(config)
    with pytest.raises(core.ConfigError) as excinfo:
        core.Controller(config)
    assert isinstance(excinfo.value, ValueError)
    message, err_field = excinfo.value.args
    assert err_field == field
    assert message.startswith(field)


def test_init_state(controller: Any, inputs: dict[str, np.ndarray]) -> None:
    state = fresh_state(controller, inputs)
    beta1, beta2 = state.beta
    xi1, xi2 = state.xi
    assert list(beta1) == [0.0, 0.0, 0.0]
    assert list(beta2) == [0.0, 0.0, 0.0]
    assert list(xi2) == [0.0, 0.0, 0.0]
    out = step(controller, fresh_state(controller, inputs), 0.0, inputs)
    np.testing.assert_array_equal(xi1, out["alpha"])  # xi1(0) = alpha(0)
    given_state = controller.init_state(
        inputs["q"], inputs["v"], inputs["qr"], inputs["qr_dot"], beta1=[0.1, 0.0, -0.1]
    )
    assert list(given_state.beta[0]) == [0.1, 0.0, -0.1]
    assert list(given_state.beta[1]) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("name", INPUTS)
def test_wrong_length_raises_value_error(
    controller: Any, inputs: dict[str, np.ndarray], name: str
) -> None:
    bad = {**inputs, name: [1.0, 2.0]}
    with pytest.raises(ValueError, match=name):
        step(controller, fresh_state(controller, inputs), 0.0, bad)
    with pytest.raises(ValueError, match=name):
        controller.init_state(bad["q"], bad["v"], bad["qr"], bad["qr_dot"])


def test_step_output(controller: Any, inputs: dict[str, np.ndarray]) -> None:
    out = step(controller, fresh_state(controller, inputs), 0.0, inputs)
    assert set(out) == {*ARRAY_KEYS, *FLAG_KEYS, "saturated", "reopened1", "reopened2"}
    for key in ARRAY_KEYS:
        assert isinstance(out[key], np.ndarray), key
        assert out[key].shape == (3,), key
        assert out[key].dtype == np.float64, key
        assert np.all(np.isfinite(out[key])), key
    for key in FLAG_KEYS:
        assert out[key] in (True, False), key
    assert out["saturated"] == [False, False, False]
    assert out["reopened1"] == out["reopened2"] == [False, False, False]
    assert out["constraint_ok"] and out["input_ok"] and out["finite_ok"]
    assert not out["clipped"]
    np.testing.assert_array_equal(out["e1"], inputs["q"] - inputs["qr"])  # beta1 = 0
    # The paper's run at t = 0 (row 0 of its log): tau = (2.216, -2.051, -1.488) N m.
    np.testing.assert_allclose(out["tau"], [2.21644037, -2.05117647, -1.48793119], atol=1e-8)
    np.testing.assert_array_equal(out["tau"], out["tau_cmd"])


def test_keyword_arguments(controller: Any, inputs: dict[str, np.ndarray]) -> None:
    state = controller.init_state(
        q=inputs["q"], v=inputs["v"], qr=inputs["qr"], qr_dot=inputs["qr_dot"]
    )
    out = controller.step(state=state, t=0.0, dt=DT, **inputs)
    positional = step(controller, fresh_state(controller, inputs), 0.0, inputs)
    assert_same_output(out, positional)


# --------------------------------------------------------------------------
# Invalid measurements and states outside the constraint set
# --------------------------------------------------------------------------


@pytest.mark.parametrize("bad_value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", INPUTS)
def test_non_finite_input_gives_zero_torque_and_keeps_the_state(
    controller: Any, inputs: dict[str, np.ndarray], name: str, bad_value: float
) -> None:
    bad = {**inputs, name: inputs[name].copy()}
    bad[name][1] = bad_value
    state = fresh_state(controller, inputs)
    before = state_tuple(state)
    out = step(controller, state, 0.0, bad)
    assert out["input_ok"] is False
    assert out["constraint_ok"] is False
    np.testing.assert_array_equal(out["tau"], np.zeros(3))
    np.testing.assert_array_equal(out["tau_cmd"], np.zeros(3))
    assert state_tuple(state) == before
    # The next valid step is the one a fresh state would take.
    after = step(controller, state, DT, inputs)
    reference = step(controller, fresh_state(controller, inputs), DT, inputs)
    assert_same_output(after, reference)


def test_nan_after_warm_up_leaves_the_state_unchanged(
    controller: Any, inputs: dict[str, np.ndarray]
) -> None:
    # Two states through the same 200 valid steps (W, beta, xi all non-trivial),
    # then a NaN measurement for one of them only.
    clean, hit = fresh_state(controller, inputs), fresh_state(controller, inputs)
    q = inputs["q"].copy()
    for k in range(200):
        point = {**inputs, "q": q + 0.001 * k}
        step(controller, clean, k * DT, point)
        step(controller, hit, k * DT, point)
    out = step(controller, hit, 0.2, {**inputs, "v": np.array([0.1, math.nan, 0.1])})
    assert out["input_ok"] is False
    np.testing.assert_array_equal(out["tau"], np.zeros(3))
    assert state_tuple(hit) == state_tuple(clean)
    point = {**inputs, "q": q + 0.2}
    assert_same_output(step(controller, hit, 0.2, point), step(controller, clean, 0.2, point))


def test_failsafe_torque_is_zero_clamped_into_the_limits(inputs: dict[str, np.ndarray]) -> None:
    # Limits that exclude zero: the failsafe torque is sat(0).
    controller = core.Controller(paper_config(tau_min=[0.5, -2.0, -1.0], tau_max=[1.0, -1.0, 1.0]))
    bad = {**inputs, "q": np.array([math.nan, 0.0, 0.0])}
    out = step(controller, fresh_state(controller, inputs), 0.0, bad)
    assert out["input_ok"] is False
    np.testing.assert_array_equal(out["tau"], [0.5, -1.0, 0.0])


@pytest.mark.parametrize(
    ("offset_q", "offset_v"),
    [
        (np.array([2.0, 1.2, 2.0]), np.zeros(3)),  # |e1| > b1 on every axis
        (np.zeros(3), np.array([0.0, 5.0, 0.0])),  # |e2_y| > b2
        (np.array([-1e6, 1e6, 0.0]), np.array([1e3, -1e3, 1e3])),  # far outside
    ],
)
def test_state_outside_the_constraint_set(
    controller: Any,
    config: dict[str, Any],
    inputs: dict[str, np.ndarray],
    offset_q: np.ndarray,
    offset_v: np.ndarray,
) -> None:
    lo = np.asarray(config["controller"]["tau_min"], dtype=np.float64)
    hi = np.asarray(config["controller"]["tau_max"], dtype=np.float64)
    outside = {**inputs, "q": inputs["q"] + offset_q, "v": inputs["v"] + offset_v}
    state = fresh_state(controller, inputs)
    for k in range(3):
        out = step(controller, state, k * DT, outside)
        assert out["constraint_ok"] is False
        assert out["clipped"] is True
        assert out["input_ok"] is True
        assert out["finite_ok"] is True
        margins = np.concatenate([out["margin1"], out["margin2"]])
        assert margins.min() < 0.0
        for key in ARRAY_KEYS:
            assert np.all(np.isfinite(out[key])), key
        tau = out["tau"]
        assert np.all(tau >= lo) and np.all(tau <= hi)
        np.testing.assert_array_equal(tau, np.clip(out["tau_cmd"], lo, hi))


# --------------------------------------------------------------------------
# A loop written in Python reproduces omnictrl.simulate
# --------------------------------------------------------------------------


def python_loop(config: dict[str, Any]) -> np.ndarray:
    """The sampled-data loop of the core, with Controller.step and a numpy RK4 plant.

    Parameters
    ----------
    config : dict
        Config dict (sinusoidal reference and disturbance, one substep).

    Returns
    -------
    ndarray, shape (n_steps + 1, n_columns)
        Rows in the order of ``omnictrl._core.columns()``.
    """
    controller = core.Controller(config)
    dt = float(config["sim"]["dt"])
    n_steps = round(float(config["sim"]["duration"]) / dt)
    coeffs = oracle.plant_coefficients(config["plant"])
    B = coeffs.B
    ref, dist = config["reference"], config["disturbance"]
    x = np.concatenate([config["initial"]["q"], config["initial"]["V"]]).astype(np.float64)
    q_r, q_r_dot = oracle.reference(0.0, ref)
    state = controller.init_state(x[:3], x[3:], q_r, q_r_dot)
    rows = []
    for k in range(n_steps + 1):
        t = k * dt
        q, v = x[:3].copy(), x[3:].copy()
        q_r, q_r_dot = oracle.reference(t, ref)
        out = controller.step(state, t, q, v, q_r, q_r_dot, dt)
        v_r = oracle.rotation(q[2]).T @ q_r_dot
        flags = [float(out["constraint_ok"]), float(out["input_ok"])]
        rows.append(
            np.concatenate(
                [
                    [t],
                    q,
                    v,
                    q_r,
                    q_r_dot,
                    v_r,
                    *(out[key] for key in ("e1", "e2", "alpha", "alpha_dot")),
                    *(out[key] for key in ("lambda1", "lambda2", "nn", "beta1", "beta2")),
                    out["margin1"],
                    out["margin2"],
                    out["tau_cmd"],
                    out["tau"],
                    np.asarray(out["saturated"], dtype=np.float64),
                    oracle.disturbance(t, dist),
                    flags,
                    out["unmet"],
                    *(out[key] for key in ("b1_upper", "b1_lower", "b2_upper", "b2_lower")),
                    np.asarray(out["reopened1"] + out["reopened2"], dtype=np.float64),
                    [float(out["bounds_nominal"])],
                ]
            )
        )
        if k < n_steps:
            x = oracle.rk4_step(t, x, dt, out["tau"], coeffs, B, dist)
    return np.array(rows)


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        # saturation and the auxiliary system at work
        ["controller.tau_min=[-1,-1,-1]", "controller.tau_max=[1,1,1]"],
        ["controller.compensation=eq21", "controller.tau_min=[-0.5,-0.5,-0.5]"],
        # Not the literal cross term: (S e2) / lambda2 amplifies rounding
        # differences near every zero of e2 (measured: 2e-12 at t = 0.104 s
        # grows to 203 N m in tau_cmd within 1 s), so two correct
        # implementations do not agree to 1e-9 with it.
    ],
)
def test_python_loop_reproduces_simulate(overrides: list[str]) -> None:
    scenario = omnictrl.load_scenario("paper", overrides=["sim.duration=1", *overrides])
    result = omnictrl.simulate(scenario)
    assert tuple(core.columns()) == result.columns == oracle.COLUMNS
    mine = python_loop(scenario.to_config())
    assert mine.shape == result.data.shape == (1001, len(result.columns))
    # Measured: largest difference 6.6e-14 (tau_cmd_3) on the paper run.
    diff = np.abs(mine - result.data)
    worst = int(np.argmax(diff.max(axis=0)))
    assert diff.max() <= 1e-9, f"{result.columns[worst]}: {diff.max():.3g}"


# --------------------------------------------------------------------------
# Property: any input gives a finite, limited torque and never raises
# --------------------------------------------------------------------------

LIMIT_SETS = (
    ([-300.0, -300.0, -300.0], [300.0, 300.0, 300.0]),
    ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]),
    ([-0.3, 0.2, -5.0], [2.0, 0.7, -4.0]),
)
CONTROLLERS = tuple(
    (core.Controller(paper_config(tau_min=lo, tau_max=hi)), np.array(lo), np.array(hi))
    for lo, hi in LIMIT_SETS
)

non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
# Mostly moderate values, some huge ones, rarely a non-finite one.
component = st.one_of(
    st.floats(-10.0, 10.0),
    st.floats(-10.0, 10.0),
    st.floats(-1e4, 1e4),
    st.floats(-1e12, 1e12),
    st.floats(allow_nan=False, allow_infinity=False),
    non_finite,
)
vector = st.lists(component, min_size=3, max_size=3)
sample = st.fixed_dictionaries({name: vector for name in INPUTS})


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    which=st.integers(0, len(CONTROLLERS) - 1),
    initial=sample,
    samples=st.lists(sample, min_size=1, max_size=8),
    dt=st.sampled_from([1e-4, 1e-3, 1e-2]),
)
def test_any_input_gives_finite_limited_torque(
    which: int, initial: dict[str, list[float]], samples: list[dict[str, list[float]]], dt: float
) -> None:
    controller, lo, hi = CONTROLLERS[which]
    state = controller.init_state(initial["q"], initial["v"], initial["qr"], initial["qr_dot"])
    for k, point in enumerate(samples):
        out = controller.step(
            state, k * dt, point["q"], point["v"], point["qr"], point["qr_dot"], dt
        )
        tau = out["tau"]
        assert np.all(np.isfinite(tau))
        assert np.all(tau >= lo) and np.all(tau <= hi)
        assert np.all(np.isfinite(out["tau_cmd"]))
        finite_input = all(np.all(np.isfinite(point[name])) for name in INPUTS)
        assert out["input_ok"] is finite_input
        if not finite_input:
            np.testing.assert_array_equal(tau, np.clip(0.0, lo, hi))
