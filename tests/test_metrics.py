"""Metrics against values computed by hand on a five-row synthetic run.

The run has t = 0, 0.5, 1, 1.5, 2 s. Row k holds the state at t_k and the
torque applied over [t_k, t_k + 0.5 s); the last row's torque is never
applied, so torque integrals and time fractions use rows 0..3 only, while
state-error integrals use the trapezoid rule over all five rows.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from omnictrl.analysis import metrics

AXES = ("x", "y", "theta")


@dataclass(frozen=True)
class TinyResult:
    """Minimal object satisfying ``metrics.ResultLike``."""

    columns: dict[str, NDArray[np.float64]]
    params: Mapping[str, Any]
    name: str = "tiny"

    @property
    def t(self) -> NDArray[np.float64]:
        return self.columns["t"]

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.columns[name]

    def vec(self, prefix: str) -> NDArray[np.float64]:
        return np.column_stack([self.columns[f"{prefix}_{a}"] for a in AXES])


B1 = np.array([0.5, 0.5, 0.5])
B2 = np.array([1.0, 1.0, 1.0])

# Hand-chosen samples (rows 0..4).
T = [0.0, 0.5, 1.0, 1.5, 2.0]
E1 = {
    "x": [0.4, -0.45, 0.1, 0.0, 0.2],
    "y": [0.1, 0.1, -0.3, 0.1, 0.0],
    "theta": [0.0, 0.0, 0.0, 0.0, 0.05],
}
E2 = {
    "x": [0.2, -1.1, 0.3, 0.0, 0.0],  # crosses b2 = 1 at row 1 (t = 0.5 s)
    "y": [0.5, 0.2, 0.0, -0.6, 0.1],
    "theta": [0.0, 0.0, 0.1, 0.0, 0.0],
}
# True errors q - q_r per axis.
ERR = {
    "x": [0.4, 0.2, -0.2, 0.1, 0.1],
    "y": [-0.4, -0.2, 0.0, 0.0, 0.0],
    "theta": [0.3, 0.3, 0.3, 0.3, 0.3],
}
TAU = {
    1: [1.0, 2.0, 2.0, -1.0, -2.0],
    2: [0.0, 0.0, 0.0, -2.0, 0.0],
    3: [0.5, 0.5, 0.5, 0.5, 0.5],
}
SAT = {
    1: [0.0, 1.0, 1.0, 0.0, 1.0],  # the last row is never applied
    2: [0.0, 0.0, 0.0, 1.0, 0.0],
    3: [0.0, 0.0, 0.0, 0.0, 0.0],
}


def make_tiny(**replace: list[float]) -> TinyResult:
    t = np.array(T)
    refs = {"x": t.copy(), "y": np.ones(5), "theta": np.zeros(5)}
    cols: dict[str, NDArray[np.float64]] = {"t": t}
    for a in AXES:
        cols[f"{a}_ref"] = refs[a]
        cols[a] = refs[a] + np.array(ERR[a])
        cols[f"e1_{a}"] = np.array(E1[a])
        cols[f"e2_{a}"] = np.array(E2[a])
    cols["margin1_x"], cols["margin1_y"], cols["margin1_theta"] = B1[:, None] - np.abs(
        np.array([E1[a] for a in AXES])
    )
    cols["margin2_x"], cols["margin2_y"], cols["margin2_theta"] = B2[:, None] - np.abs(
        np.array([E2[a] for a in AXES])
    )
    for w in (1, 2, 3):
        cols[f"tau_{w}"] = np.array(TAU[w])
        cols[f"sat_{w}"] = np.array(SAT[w])
    cols["constraint_ok"] = np.array([1.0, 0.0, 1.0, 1.0, 1.0])
    cols["input_ok"] = np.ones(5)
    for name in ("vx", "vy", "omega", "vr_x", "vr_y", "vr_theta"):
        cols[name] = np.zeros(5)  # V = V_r: no velocity error
    for key, values in replace.items():
        cols[key] = np.array(values, dtype=np.float64)
    params = {
        "controller": {
            "b1": B1.tolist(),
            "b2": B2.tolist(),
            "tau_min": [-2.0, -2.0, -2.0],
            "tau_max": [2.0, 2.0, 2.0],
        }
    }
    return TinyResult(columns=cols, params=params)


@pytest.fixture
def tiny() -> TinyResult:
    return make_tiny()


def approx(values: Any) -> Any:
    return pytest.approx(values, rel=1e-12, abs=1e-12)


def test_keys_documented_and_json(tiny: TinyResult) -> None:
    m = metrics.compute(tiny)
    assert set(m) == set(metrics.METRIC_DOCS)
    for desc, unit in metrics.METRIC_DOCS.values():
        assert desc and unit
    text = json.dumps(m, allow_nan=False)  # strict JSON: no NaN, no numpy types
    assert json.loads(text) == m
    for value in m.values():
        assert value is None or type(value) in (float, bool, list, int)
        if isinstance(value, list):
            assert len(value) == 3
            assert all(type(v) is float for v in value)


def test_error_peaks_and_margins(tiny: TinyResult) -> None:
    m = metrics.compute(tiny)
    assert m["e1_max_abs"] == approx([0.45, 0.3, 0.05])
    assert m["e2_max_abs"] == approx([1.1, 0.6, 0.1])
    assert m["margin1_min"] == approx([0.05, 0.2, 0.45])
    assert m["margin2_min"] == approx([-0.1, 0.4, 0.9])
    assert m["margin_min"] == approx(-0.1)
    assert m["duration_s"] == 2.0


def test_constraint_flags(tiny: TinyResult) -> None:
    m = metrics.compute(tiny)
    assert m["constraint_held"] is False
    assert m["first_violation_t"] == 0.5
    assert m["first_invalid_t"] is None

    ok = metrics.compute(make_tiny(constraint_ok=[1.0] * 5))
    assert ok["constraint_held"] is True
    assert ok["first_violation_t"] is None

    bad_input = metrics.compute(
        make_tiny(constraint_ok=[1.0] * 5, input_ok=[1.0, 1.0, 1.0, 0.0, 1.0])
    )
    assert bad_input["constraint_held"] is False
    assert bad_input["first_violation_t"] is None
    assert bad_input["first_invalid_t"] == 1.5


def test_true_tracking_error(tiny: TinyResult) -> None:
    m = metrics.compute(tiny)
    assert m["tracking_error_max_abs"] == approx([0.4, 0.4, 0.3])
    # trapezoid, dt = 0.5: x |e| = .4 .2 .2 .1 .1 -> 0.5 * (.3 + .2 + .15 + .1)
    assert m["iae"] == approx([0.375, 0.2, 0.6])


def test_rms_window(tiny: TinyResult) -> None:
    # default 10 s window is longer than the 2 s run: whole run
    m = metrics.compute(tiny)
    assert m["rms_window_s"] == 2.0
    # x: e^2 = .16 .04 .04 .01 .01, trapezoid = 0.0875, / 2 s
    # y: e^2 = .16 .04 0 0 0, trapezoid = 0.5 * (0.1 + 0.02) = 0.06, / 2 s
    assert m["rms_error_last"] == approx([math.sqrt(0.04375), math.sqrt(0.03), 0.3])

    # last 1 s: rows t = 1, 1.5, 2; x: e^2 = .04 .01 .01 -> 0.0175 / 1 s
    m1 = metrics.compute(tiny, rms_window=1.0)
    assert m1["rms_window_s"] == 1.0
    assert m1["rms_error_last"] == approx([math.sqrt(0.0175), 0.0, 0.3])

    # a window that does not fall on a sample starts at the next one
    m2 = metrics.compute(tiny, rms_window=0.75)
    assert m2["rms_window_s"] == 0.5
    assert m2["rms_error_last"] == approx([0.1, 0.0, 0.3])

    with pytest.raises(ValueError, match="rms_window"):
        metrics.compute(tiny, rms_window=0.0)


def test_torque_and_saturation(tiny: TinyResult) -> None:
    m = metrics.compute(tiny)
    assert m["tau_max_abs"] == approx([2.0, 2.0, 0.5])
    assert m["tau_min_observed"] == approx([-2.0, -2.0, 0.5])
    assert m["tau_max_observed"] == approx([2.0, 0.0, 0.5])
    # rows 0..3, 0.5 s each over 2 s; wheel 1 saturated on rows 1, 2 (row 4 not applied)
    assert m["sat_fraction_wheel"] == approx([0.5, 0.25, 0.0])
    assert m["sat_fraction"] == approx(0.75)  # rows 1, 2, 3
    # sum_i tau_i^2 on rows 0..3: 1.25 + 4.25 + 4.25 + 5.25 = 15, times 0.5 s
    assert m["control_energy"] == approx(7.5)


def test_non_uniform_steps() -> None:
    # rectangle rule uses each row's own interval; trapezoid weights both ends
    res = make_tiny(t=[0.0, 0.1, 0.5, 1.5, 2.0])
    res.columns["x_ref"] = res.columns["t"].copy()
    res.columns["x"] = res.columns["x_ref"] + np.array(ERR["x"])
    m = metrics.compute(res)
    dt = np.array([0.1, 0.4, 1.0, 0.5])
    energy = np.array([1.25, 4.25, 4.25, 5.25]) @ dt
    assert m["control_energy"] == approx(energy)
    assert m["sat_fraction_wheel"] == approx([(0.4 + 1.0) / 2.0, 0.5 / 2.0, 0.0])
    e = np.abs(np.array(ERR["x"]))
    assert m["iae"][0] == approx(float(np.sum(0.5 * (e[1:] + e[:-1]) * dt)))


def test_non_finite_samples() -> None:
    # a non-finite measurement at row 3: peaks skip it, integrals become None
    x = (np.array(T) + np.array(ERR["x"])).tolist()
    x[3] = math.nan
    res = make_tiny(x=x, input_ok=[1.0, 1.0, 1.0, 0.0, 1.0])
    m = metrics.compute(res)
    assert m["tracking_error_max_abs"] == approx([0.4, 0.4, 0.3])
    assert m["iae"][0] is None
    assert m["iae"][1:] == approx([0.2, 0.6])
    assert m["rms_error_last"][0] is None
    assert m["first_invalid_t"] == 1.5
    json.dumps(m, allow_nan=False)


def test_single_row() -> None:
    cols = {k: v[:1] for k, v in make_tiny().columns.items()}
    res = TinyResult(columns=cols, params=make_tiny().params)
    m = metrics.compute(res)
    assert m["duration_s"] == 0.0
    assert m["control_energy"] == 0.0
    assert m["iae"] == approx([0.0, 0.0, 0.0])
    assert m["rms_error_last"] == approx([0.4, 0.4, 0.3])
    assert m["sat_fraction_wheel"] == approx([0.0, 0.0, 0.0])
    assert m["rms_window_s"] == 0.0


def test_empty_result_raises() -> None:
    cols = {k: v[:0] for k, v in make_tiny().columns.items()}
    with pytest.raises(ValueError, match="no rows"):
        metrics.compute(TinyResult(columns=cols, params=make_tiny().params))


def test_controller_limits_broadcast() -> None:
    res = make_tiny()
    lim = metrics.controller_limits(res)
    assert lim["b1"].shape == (3,)
    assert lim["tau_max"].tolist() == [2.0, 2.0, 2.0]


def test_sim_result_satisfies_protocol(tiny: TinyResult) -> None:
    """The package's own result class gives the same metrics."""
    simulate = pytest.importorskip("omnictrl.run.simulate")
    names = list(tiny.columns)
    data = np.column_stack([tiny.columns[n] for n in names])
    result = simulate.SimResult(
        data=data, columns=tuple(names), params=dict(tiny.params), name="tiny", info={}
    )
    assert metrics.compute(result) == metrics.compute(tiny)


def test_gathered_columns_give_the_same_metrics_as_column_by_column_reads() -> None:
    # compute() gathers the columns it needs from a result's row-major log in
    # one pass; a result that offers only __getitem__ goes column by column.
    # Both must give the same numbers.
    pytest.importorskip("omnictrl._core")
    from omnictrl import simulate

    result = simulate("paper-tight", overrides=["sim.duration=3"])
    columns = {name: np.array(result[name]) for name in result.columns}
    duck = TinyResult(columns=columns, params=result.params)
    assert metrics.compute(result) == metrics.compute(duck)
