"""The model's maths exposed by ``omnictrl._core``, against the numpy oracle.

Each function of the native core's maths API is compared with the
independent transcription in ``tests/oracle.py`` or with hand-computed
values, and with the core's own closed loop where the two must agree exactly.
"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
import pytest
from omnictrl.scenario import ControllerParams

core = pytest.importorskip("omnictrl._core")

TESTS_DIR = Path(__file__).resolve().parent
if str(TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(TESTS_DIR))

import oracle  # noqa: E402 - after the sys.path entry above

PLANT = oracle.paper_config()["plant"]


def paper() -> dict[str, Any]:
    """The resolved ``paper`` config of the Python package."""
    config: dict[str, Any] = omnictrl.load_scenario("paper").to_config()
    return config


# --------------------------------------------------------------------------
# Plant: coefficients, B, drift, RK4
# --------------------------------------------------------------------------


def test_model_coefficients_match_the_oracle() -> None:
    got = core.model_coefficients(PLANT)
    want = oracle.plant_coefficients(PLANT)
    for key in ("a1", "a2", "a3", "b1", "b2"):
        assert got[key] == pytest.approx(getattr(want, key), rel=1e-15), key
    # and the values the simulator reports
    _, _, info = core.simulate({**paper(), "sim": {"duration": 0.01, "dt": 1e-3, "substeps": 1}})
    for key in ("a1", "a2", "a3", "b1", "b2"):
        assert got[key] == info[key]


def test_input_matrix_and_its_inverse() -> None:
    got = core.input_matrix(PLANT)
    B = oracle.plant_coefficients(PLANT).B
    np.testing.assert_allclose(got["B"], B, rtol=1e-15)
    assert got["invertible"] is True
    assert got["det"] == pytest.approx(np.linalg.det(B), rel=1e-12)
    np.testing.assert_allclose(got["B_inv"] @ got["B"], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(got["B_inv"], np.linalg.inv(B), rtol=1e-12, atol=1e-15)
    _, _, info = core.simulate({**paper(), "sim": {"duration": 0.01, "dt": 1e-3, "substeps": 1}})
    np.testing.assert_array_equal(got["B"], np.asarray(info["B"]))


def test_a_singular_input_matrix_is_reported_as_the_core_decides() -> None:
    # n = 1e-200 makes B numerically singular: the core refuses such a model.
    tiny = {**PLANT, "n": 1e-200}
    got = core.input_matrix(tiny)
    assert got["invertible"] is False and got["B_inv"] is None
    assert abs(got["det"]) < 1e-300
    config = paper()
    config["model"] = tiny
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args[1] == "model"
    with pytest.raises(core.ConfigError) as bad:
        core.input_matrix({**PLANT, "m": -1.0})
    assert bad.value.args[1] == "plant.m"


def test_drift_for_one_and_many_velocities() -> None:
    coeffs = oracle.plant_coefficients(PLANT)
    rng = np.random.default_rng(3)
    V = rng.normal(size=(7, 3))
    got = core.drift(PLANT, V)
    assert got.shape == (7, 3)
    for k in range(7):
        np.testing.assert_allclose(got[k], oracle.drift(V[k], coeffs), rtol=1e-14, atol=1e-17)
    one = core.drift(PLANT, [0.1, -0.2, 0.3])
    assert one.shape == (3,)
    np.testing.assert_allclose(one, oracle.drift(np.array([0.1, -0.2, 0.3]), coeffs), rtol=1e-14)


def test_plant_step_matches_the_oracles_rk4() -> None:
    coeffs = oracle.plant_coefficients(PLANT)
    q, V, tau = np.array([0.4, -0.4, 0.3]), np.array([0.1, 0.1, 0.1]), np.array([1.0, -2.0, 0.5])
    dist = oracle.paper_config()["disturbance"]
    h = 1e-3
    want = np.concatenate([q, V])
    for k in range(5):
        want = oracle.rk4_step(k * h, want, h, tau, coeffs, coeffs.B, dist)
    got_q, got_v = core.plant_step(PLANT, q, V, tau, h, n=5, disturbance=oracle.paper_config())
    np.testing.assert_allclose(got_q, want[:3], rtol=0, atol=1e-13)
    np.testing.assert_allclose(got_v, want[3:], rtol=0, atol=1e-13)
    # a held disturbance: d = bias, no sinusoid
    held = {
        "amplitude": [0.0] * 3,
        "omega": [0.0] * 3,
        "phase": [0.0] * 3,
        "bias": [0.1, 0.0, -0.1],
    }
    want = oracle.rk4_step(0.0, np.concatenate([q, V]), h, tau, coeffs, coeffs.B, held)
    got_q, got_v = core.plant_step(PLANT, q, V, tau, h, d=[0.1, 0.0, -0.1])
    np.testing.assert_allclose(np.concatenate([got_q, got_v]), want, rtol=0, atol=1e-14)


def test_plant_step_replays_the_simulator_exactly() -> None:
    config = paper()
    config["sim"]["duration"] = 0.05
    data, columns, _ = core.simulate(config)
    col = {name: i for i, name in enumerate(columns)}
    q_cols = [col[c] for c in ("x", "y", "theta")]
    v_cols = [col[c] for c in ("vx", "vy", "omega")]
    tau_cols = [col[f"tau_{w}"] for w in (1, 2, 3)]
    dt = config["sim"]["dt"]
    for k in range(len(data) - 1):
        q, v = core.plant_step(
            config["plant"],
            data[k, q_cols],
            data[k, v_cols],
            data[k, tau_cols],
            dt,
            t=k * dt,
            disturbance=config,
        )
        # the simulator carries sin/cos of the heading between RK4 stages by
        # the addition theorem; a fresh step agrees to rounding
        np.testing.assert_allclose(q, data[k + 1, q_cols], rtol=0, atol=1e-14)
        np.testing.assert_allclose(v, data[k + 1, v_cols], rtol=0, atol=1e-14)


# --------------------------------------------------------------------------
# Barrier terms and the virtual control
# --------------------------------------------------------------------------


def test_barrier_terms_match_the_oracle() -> None:
    b = np.array([0.5, 0.3, 1.0])
    e = np.array([[0.0, 1e-9, -0.2], [0.1, -0.29, 0.7], [0.49, 0.0, -0.999]])
    got = core.barrier_terms(e, b)
    assert got["h"].shape == e.shape
    bb = np.broadcast_to(b, e.shape)
    np.testing.assert_allclose(got["h"], oracle.barrier_h(e, bb), rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(got["lambda"], oracle.barrier_lambda(e, bb), rtol=1e-10)
    np.testing.assert_allclose(got["cos2"], np.cos(np.pi * e**2 / (2 * bb**2)) ** 2, rtol=1e-12)
    np.testing.assert_array_equal(got["margin"], bb - np.abs(e))
    assert not got["clipped"].any()


def test_barrier_terms_at_the_clipped_error() -> None:
    got = core.barrier_terms([0.7, -0.2], [0.5, 0.5], clip=1e-3)
    assert list(got["clipped"]) == [True, False]
    clipped = oracle.clip_to_set(np.array([0.7, -0.2]), np.array([0.5, 0.5]), 1e-3)
    np.testing.assert_allclose(
        got["lambda"], oracle.barrier_lambda(clipped, np.array([0.5, 0.5])), rtol=1e-9
    )
    assert got["margin"][0] == pytest.approx(-0.2)
    with pytest.raises(core.ConfigError):
        core.barrier_terms([0.1], [0.5], clip=1.5)


def test_virtual_control_matches_the_oracle_and_the_step() -> None:
    config = paper()
    p = oracle.ControllerParams.from_config(config)
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.2, 0.2, size=(6, 3))
    q_r = rng.uniform(-0.2, 0.2, size=(6, 3))
    q_r_dot = rng.uniform(-0.2, 0.2, size=(6, 3))
    beta1 = rng.uniform(-0.01, 0.01, size=(6, 3))
    got = core.virtual_control(config, q, q_r, q_r_dot, beta1)
    for k in range(6):
        want = oracle.virtual_control(q[k], q_r[k], q_r_dot[k], beta1[k], p)
        np.testing.assert_allclose(got["alpha"][k], want["alpha"], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(got["e1"][k], want["e1"], rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(got["lambda1"][k], want["lambda1"], rtol=1e-12, atol=1e-15)
    # the same alpha as the controller's step reports, bit for bit
    ctrl = core.Controller(config)
    qv, v = [0.4, -0.4, 0.3], [0.1, 0.1, 0.1]
    qr, dqr = [0.0, 0.0, 0.0], [0.15, 0.2, 0.1]
    out = ctrl.step(ctrl.init_state(qv, v, qr, dqr), 0.0, qv, v, qr, dqr, 1e-3)
    one = core.virtual_control(config, qv, qr, dqr)
    assert one["alpha"].shape == (3,)
    np.testing.assert_array_equal(one["alpha"], out["alpha"])
    np.testing.assert_array_equal(one["lambda1"], out["lambda1"])


# --------------------------------------------------------------------------
# Reference, log layout, defaults
# --------------------------------------------------------------------------


def test_reference_matches_the_oracle_and_the_log() -> None:
    config = paper()
    t = np.linspace(0.0, 20.0, 41)
    got = core.eval_reference(config, t)
    assert got["q"].shape == (41, 3)
    for k, tk in enumerate(t):
        q_r, q_r_dot = oracle.reference(float(tk), config["reference"])
        np.testing.assert_allclose(got["q"][k], q_r, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(got["dq"][k], q_r_dot, rtol=1e-13, atol=1e-15)
    a = np.asarray(config["reference"]["amplitude"])
    w = np.asarray(config["reference"]["omega"])
    np.testing.assert_allclose(
        got["ddq"], -a * w**2 * np.sin(np.outer(t, w)), rtol=1e-12, atol=1e-15
    )
    config["sim"]["duration"] = 0.01
    data, columns, _ = core.simulate(config)
    ref_cols = [columns.index(c) for c in ("x_ref", "y_ref", "theta_ref")]
    times = data[:, columns.index("t")]
    np.testing.assert_array_equal(core.eval_reference(config, times)["q"], data[:, ref_cols])
    assert core.eval_reference(config, 1.0)["q"].shape == (3,)


def test_log_columns_are_the_oracles() -> None:
    assert tuple(core.columns()) == oracle.COLUMNS
    data, columns, _ = core.simulate(
        {**paper(), "sim": {"duration": 0.01, "dt": 1e-3, "substeps": 1}}
    )
    assert columns == core.columns() and data.shape[1] == len(columns)


def test_defaults_are_the_paper_scenario() -> None:
    got = core.defaults()
    want = paper()
    assert set(got) == set(want)
    for section in want:
        assert got[section] == want[section], section
    # and they run, bit for bit as the package's config
    short = {"duration": 0.2, "dt": 1e-3, "substeps": 1}
    a = core.simulate({**got, "sim": short})[0]
    b = core.simulate({**want, "sim": short})[0]
    np.testing.assert_array_equal(a, b)


def _lists(value: Any) -> Any:
    """Tuples as lists, recursively (the schema's vectors in the core's layout)."""
    if isinstance(value, (tuple, list)):
        return [_lists(v) for v in value]
    return value


def test_schema_defaults_are_the_cores() -> None:
    # Every [controller] key of the schema is one of the core's (its laws'
    # and blocks' parameter structs), with the same default, and back.
    core_keys = core.defaults()["controller"]
    schema = ControllerParams()
    assert set(core_keys) == set(type(schema).model_fields)
    for key in type(schema).model_fields:
        assert _lists(getattr(schema, key)) == core_keys[key], f"controller.{key}"


def test_defaults_agree_with_the_oracle_config() -> None:
    got = core.defaults()
    for section, values in oracle.paper_config().items():
        for key, value in values.items():
            assert got[section][key] == value, f"{section}.{key}"


# --------------------------------------------------------------------------
# Config errors of the serde layer name the field
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("section", "key", "value", "field", "prefix"),
    [
        (
            "controller",
            "k2",
            [0.1, "a", 0.1],
            "controller.k2",
            "controller.k2[1]: expected a number",
        ),
        (
            "controller",
            "k1",
            [1.0, 1.0],
            "controller.k1",
            "controller.k1: expected 3 numbers, got 2",
        ),
        ("controller", "k1", 1.0, "controller.k1", "controller.k1: expected a list of 3 numbers"),
        ("plant", "m", "heavy", "plant.m", "plant.m: expected a number"),
        ("sim", "substeps", 2.5, "sim.substeps", "sim.substeps: expected an integer"),
        ("controller", "rbf", "yes", "controller.rbf", "controller.rbf: expected true or false"),
    ],
)
def test_type_errors_name_the_field(
    section: str, key: str, value: Any, field: str, prefix: str
) -> None:
    config = paper()
    config[section][key] = value
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    message, err_field = info.value.args
    assert err_field == field
    assert message.startswith(prefix), message


@pytest.mark.parametrize(
    ("changes", "args"),
    [
        (
            {"surface": "x"},
            (
                'controller.surface = "x": allowed values: "levant", "first-order", "exact"',
                "controller.surface",
            ),
        ),
        (
            {"surface": "first-order", "tau_f": None},
            ("controller.tau_f: missing", "controller.tau_f"),
        ),
        (
            {"rbf_centres": [[0.0, 0.0, 0.0]] * 3},
            (
                "controller.rbf_centres: 3 centres given for rbf_nodes = 11",
                "controller.rbf_centres",
            ),
        ),
        (
            {"law": "sliding-mode", "smc_phi": [0.1, 0.0, 0.1]},
            ("controller.smc_phi[1] = 0: allowed range: > 0 and finite", "controller.smc_phi"),
        ),
        (
            {"law": "cascade-pi", "cascade_ki": "a"},
            ("controller.cascade_ki: expected a list", "controller.cascade_ki"),
        ),
    ],
)
def test_block_keys_errors_name_the_field(changes: dict[str, Any], args: tuple[str, str]) -> None:
    config = paper()
    config["controller"].update(changes)
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args == args


def test_missing_keys_and_sections_name_the_field() -> None:
    config = paper()
    del config["controller"]["k1"]
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args == ("controller.k1: missing", "controller.k1")
    config = paper()
    config["controller"]["law"] = "sliding-mode"
    del config["controller"]["smc_phi"]
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args == ("controller.smc_phi: missing", "controller.smc_phi")
    config = paper()
    config["plant"] = 9
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args[1] == "plant" and info.value.args[0].startswith("plant")
    config = copy.deepcopy(paper())
    del config["sim"]
    with pytest.raises(core.ConfigError) as info:
        core.validate(config)
    assert info.value.args[1] == "sim"


def test_unknown_keys_and_numpy_values_are_accepted() -> None:
    config = paper()
    config["controller"]["not_a_key"] = object()
    config["controller"]["k1"] = np.array([0.5, 0.5, 0.5])
    config["plant"]["m"] = np.float64(9.0)
    config["sim"]["duration"] = 0.01
    data, _, _ = core.simulate(config)
    assert np.isfinite(data).all() and math.isfinite(float(data[-1, 1]))
