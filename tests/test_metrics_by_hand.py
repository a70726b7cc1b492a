"""The metrics against values computed by hand on tiny trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import AXES, CORE_COLUMNS
from omnictrl.analysis import metrics as cm
from omnictrl.run.simulate import SimResult
from omnictrl.scenario import Scenario

# Four samples at t = 0, 1, 2, 3 s; one error column |e| = 1, 1, 2, 0.
T4 = np.array([0.0, 1.0, 2.0, 3.0])
E4 = np.array([[1.0], [-1.0], [2.0], [0.0]])


def test_iae_ise_itae_by_the_trapezoid_rule() -> None:
    # IAE: (1+1)/2 + (1+2)/2 + (2+0)/2 = 3.5
    assert cm.iae(E4, T4) == pytest.approx([3.5], abs=1e-15)
    # ISE: (1+1)/2 + (1+4)/2 + (4+0)/2 = 5.5
    assert cm.ise(E4, T4) == pytest.approx([5.5], abs=1e-15)
    # ITAE: t|e| = 0, 1, 4, 0 -> 0.5 + 2.5 + 2 = 5
    assert cm.itae(E4, T4) == pytest.approx([5.0], abs=1e-15)


def test_integrals_use_the_actual_intervals() -> None:
    t = np.array([0.0, 0.5, 2.0])
    e = np.array([[2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    # axis 0: 2*0.5 + (2+0)/2*1.5 = 2.5; axis 1: 0.5*0.5 + 1*1.5 = 1.75
    assert cm.iae(e, t) == pytest.approx([2.5, 1.75], abs=1e-15)


def test_rms_tail_over_the_trailing_window() -> None:
    # window 2 s: samples at t = 1, 2, 3, e^2 = 1, 4, 0 -> (2.5 + 2) / 2 = 2.25
    rms, span = cm.rms_tail(E4, T4, window=2.0)
    assert span == 2.0
    assert rms == pytest.approx([1.5], abs=1e-15)
    # longer than the run: the whole run, ISE / 3
    rms, span = cm.rms_tail(E4, T4, window=100.0)
    assert span == 3.0 and rms == pytest.approx([math.sqrt(5.5 / 3.0)], abs=1e-15)
    # a window shorter than one interval holds the last sample only
    rms, span = cm.rms_tail(E4, T4, window=0.5)
    assert span == 0.0 and rms == pytest.approx([0.0])
    with pytest.raises(ValueError, match="window"):
        cm.rms_tail(E4, T4, window=0.0)


def test_violation_mask_and_time() -> None:
    err = np.array([[0.1, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    verr = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [0.0, 0.0, 0.0]])
    mask = cm.violation_mask(err, verr, b1=[0.5, 0.5, 0.5], b2=[0.3, 0.3, 0.3])
    # row 1 reaches b1 exactly, row 2 reaches b2 exactly, row 3 is not finite
    assert mask.tolist() == [False, True, True, True]
    # rows 1 and 2 hold over [1, 2) and [2, 3); the last row has no interval
    assert cm.violation_time(mask, T4) == 2.0


def test_saturated_fraction_energy_and_chattering() -> None:
    sat = np.array([[1, 0, 0], [0, 0, 0], [0, 1, 1], [1, 1, 1]], dtype=bool)
    # rows 0 and 2 saturated, each for 1 s of 3 s
    assert cm.saturated_fraction(sat, T4) == pytest.approx(2.0 / 3.0)
    tau = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [9.0, 9.0, 9.0]])
    # 1^2 * 1 s + 2^2 * 1 s + 3^2 * 1 s; the last row is never applied
    assert cm.control_energy(tau, T4) == pytest.approx(14.0)
    # |(-1, 2, 0)| + |(0, -2, 3)| = 3 + 5 over 3 s
    assert cm.chattering_index(tau, T4) == pytest.approx(8.0 / 3.0)
    assert cm.chattering_index(tau[:2], T4[:2]) == 0.0
    assert cm.saturated_fraction(sat[:1], T4[:1]) == 1.0


def _result(
    *, err: np.ndarray, verr: np.ndarray, tau: np.ndarray, sat: np.ndarray, ok: np.ndarray
) -> SimResult:
    n = len(T4)
    data = np.zeros((n, len(CORE_COLUMNS)))
    col = {name: i for i, name in enumerate(CORE_COLUMNS)}
    data[:, col["t"]] = T4
    for i, (pose, vel, a) in enumerate(
        zip(("x", "y", "theta"), ("vx", "vy", "omega"), AXES, strict=True)
    ):
        data[:, col[f"{pose}_ref"]] = 0.25 * i
        data[:, col[pose]] = 0.25 * i + err[:, i]
        data[:, col[f"vr_{a}"]] = 0.1
        data[:, col[vel]] = 0.1 + verr[:, i]
    for w in range(3):
        data[:, col[f"tau_{w + 1}"]] = tau[:, w]
        data[:, col[f"sat_{w + 1}"]] = sat[:, w]
    data[:, col["constraint_ok"]] = ok
    config = Scenario(name="synthetic").to_config()
    return SimResult(data=data, columns=CORE_COLUMNS, params=config, name="synthetic", info={})


def test_compute_on_a_result() -> None:
    err = np.column_stack([E4[:, 0], np.zeros(4), [0.0, 0.0, 0.0, 0.6]])
    verr = np.zeros((4, 3))
    tau = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [9.0, 9.0, 9.0]])
    sat = np.array([[1, 0, 0], [0, 0, 0], [0, 1, 1], [1, 1, 1]], dtype=float)
    ok = np.array([1.0, 1.0, 0.0, 1.0])
    m = cm.compute(_result(err=err, verr=verr, tau=tau, sat=sat, ok=ok), rms_window=2.0)
    assert set(m) == set(cm.METRIC_DOCS)
    # x: |e| = 1, 1, 2, 0 (b1 = 0.5 so rows 0..2 violate); theta: 0.6 at the last row
    assert m["iae"] == pytest.approx([3.5, 0.0, 0.3])
    assert m["iae_total"] == pytest.approx(3.8)
    assert m["ise"] == pytest.approx([5.5, 0.0, 0.18])
    assert m["itae"] == pytest.approx([5.0, 0.0, 0.9])
    assert m["rms_error_last"] == pytest.approx([1.5, 0.0, math.sqrt(0.18 / 2.0)])
    assert m["rms_window_s"] == 2.0
    assert m["tracking_error_max_abs"] == pytest.approx([2.0, 0.0, 0.6])
    assert m["true_violation_rows"] == 4
    assert m["true_violation_time_s"] == pytest.approx(3.0)
    assert m["first_true_violation_t"] == 0.0
    assert m["own_constraint_held"] is False
    assert m["own_violation_rows"] == 1 and m["first_violation_t"] == 2.0
    assert m["finite"] is True
    assert m["sat_fraction"] == pytest.approx(2.0 / 3.0)
    assert m["control_energy"] == pytest.approx(14.0)
    assert m["chattering"] == pytest.approx(8.0 / 3.0)
    assert m["tau_peak"] == 9.0


def test_compute_reports_non_finite_values_as_none() -> None:
    err = np.zeros((4, 3))
    err[2, 1] = np.nan
    m = cm.compute(
        _result(
            err=err,
            verr=np.zeros((4, 3)),
            tau=np.zeros((4, 3)),
            sat=np.zeros((4, 3)),
            ok=np.ones(4),
        )
    )
    assert m["finite"] is False
    assert m["iae"][1] is None and m["iae"][0] == 0.0
    assert m["true_violation_rows"] == 1 and m["first_true_violation_t"] == 2.0
