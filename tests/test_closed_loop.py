"""The claims of the paper's simulation, checked on full closed-loop runs.

Every threshold below was chosen from a measurement of this code base; the
value measured is quoted next to each assertion (60 s runs, dt = 1 ms,
RK4 plant, unless said otherwise). The scenarios:

* ``paper``: the paper's simulation (torque limits of +-300 N m, never
  reached);
* the paper's literal cross term ``X = (lambda1 / lambda2) (S e2)``
  (``controller.cross_term = "paper"``), regularised by ``cross_eps``;
* ``paper-tight``: limits of +-1 N m, with the two conventions of the
  saturation error ``dtau`` (eq. 7 and eq. 21);
* limits of +-0.07 N m, where the eq. 7 compensation fails and no
  compensation does not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import omnictrl
import pytest
from omnictrl.run.simulate import SimResult

pytest.importorskip("omnictrl._core")

DURATION = 60.0
LIMIT_007 = ["controller.tau_min=[-0.07,-0.07,-0.07]", "controller.tau_max=[0.07,0.07,0.07]"]


def run(scenario: str, overrides: Sequence[str] = ()) -> tuple[SimResult, dict[str, Any]]:
    """Simulate a built-in scenario and compute its metrics.

    Parameters
    ----------
    scenario : str
        Built-in scenario name.
    overrides : sequence of str, optional
        ``section.key=value`` overrides.

    Returns
    -------
    result : SimResult
        The trajectory.
    metrics : dict
        ``result.metrics()``.
    """
    result = omnictrl.simulate(scenario, overrides=list(overrides))
    return result, result.metrics()


def bounds(result: SimResult, key: str) -> np.ndarray:
    """A per-axis (or per-wheel) controller parameter of a run, shape (3,)."""
    return np.asarray(result.params["controller"][key], dtype=np.float64)


def true_error(result: SimResult) -> np.ndarray:
    """The tracking error ``q - q_r``, shape (n_rows, 3)."""
    return np.asarray(result.vec("q") - result.vec("q_ref"))


def assert_torque_within_limits(result: SimResult) -> None:
    """``sat(tau)`` is finite and inside ``[tau_min, tau_max]`` on every row."""
    tau = result.vec("tau")
    assert np.all(np.isfinite(tau))
    assert np.all(tau <= bounds(result, "tau_max"))
    assert np.all(tau >= bounds(result, "tau_min"))


# --------------------------------------------------------------------------
# The paper's scenario
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper() -> tuple[SimResult, dict[str, Any]]:
    """The full 60 s ``paper`` run and its metrics."""
    return run("paper")


def test_paper_run_spans_60_s(paper: tuple[SimResult, dict[str, Any]]) -> None:
    result, metrics = paper
    assert result.n_rows == 60_001
    assert metrics["duration_s"] == pytest.approx(DURATION)
    assert np.all(np.isfinite(result.data))


def test_paper_constraints_hold_on_every_row(paper: tuple[SimResult, dict[str, Any]]) -> None:
    result, metrics = paper
    e1, e2 = np.abs(result.vec("e1")), np.abs(result.vec("e2"))
    assert np.all(e1 < bounds(result, "b1"))
    assert np.all(e2 < bounds(result, "b2"))
    assert np.all(result["constraint_ok"] == 1.0)
    assert np.all(result["input_ok"] == 1.0)
    assert metrics["constraint_held"] is True
    assert metrics["first_violation_t"] is None
    assert math.isnan(result.info["first_violation_t"])
    # Measured: peak |e1| = (0.400, 0.402, 0.300) (the initial error, barely
    # exceeded in y), peak |e2| = (0.141, 0.217, 0.080); smallest margin 0.098.
    assert metrics["margin_min"] > 0.05


def test_paper_torque_within_limits(paper: tuple[SimResult, dict[str, Any]]) -> None:
    result, metrics = paper
    assert_torque_within_limits(result)
    # Measured: peak |sat(tau)| = (2.22, 2.10, 1.49) N m against limits of
    # 300 N m, so no wheel ever saturates.
    assert max(metrics["tau_max_abs"]) < 3.0
    assert metrics["sat_fraction"] == 0.0
    assert np.array_equal(result.vec("tau"), result.vec("tau_cmd"))


def test_paper_errors_settle(paper: tuple[SimResult, dict[str, Any]]) -> None:
    _, metrics = paper
    assert metrics["rms_window_s"] == pytest.approx(10.0)
    # Measured RMS of q - q_r over the last 10 s: (0.0110 m, 0.0149 m, 0.0046 rad).
    rms = metrics["rms_error_last"]
    assert all(value < 0.05 for value in rms), rms


# --------------------------------------------------------------------------
# The paper's literal cross term
# --------------------------------------------------------------------------


def literal(eps: float) -> list[str]:
    """Overrides selecting the literal cross term with regularisation ``eps``."""
    return ["controller.cross_term=paper", f"controller.cross_eps={eps!r}"]


#: Eight initial poses around the paper's (0.4, -0.4, 0.3): the literal cross
#: term's failure is chaotic (its time, and whether one run fails at all,
#: change with the last bits of the arithmetic), so it is asserted on an
#: ensemble. Measured with cross_eps = 1e-12: all eight leave their set, at
#: 2.6 s to 45 s; the non-singular form: none.
INITIAL_POSES = [[0.4 - 0.02 * i, -0.4 + 0.015 * i, 0.3 - 0.01 * i] for i in range(8)]


def test_literal_cross_term_leaves_the_constraint_set() -> None:
    failed = []
    for pose in INITIAL_POSES:
        result, metrics = run("paper", [f"initial.q={pose}", *literal(1e-12)])
        first = result.info["first_violation_t"]
        if not math.isfinite(first):
            continue
        failed.append(first)
        assert 0.0 < first < DURATION
        assert metrics["first_violation_t"] == pytest.approx(first)
        assert metrics["constraint_held"] is False
        # Reported, not crashed: the flag is set up to the violation, the log,
        # the measurement and the applied torque stay finite and bounded.
        ok = result["constraint_ok"]
        k = round(first / result.dt)
        assert np.all(ok[:k] == 1.0) and ok[k] == 0.0
        assert np.all(np.isfinite(result.data))
        assert np.all(result["input_ok"] == 1.0)
        assert_torque_within_limits(result)
        # the division by lambda2 is what fails: the commanded torque explodes
        assert np.max(np.abs(result.vec("tau_cmd"))) > 1e3
    assert len(failed) >= 6, failed


def test_nonsingular_cross_term_holds_from_the_same_poses() -> None:
    for pose in INITIAL_POSES:
        result, metrics = run("paper", [f"initial.q={pose}"])
        assert metrics["constraint_held"] is True, pose
        assert math.isnan(result.info["first_violation_t"])


def test_literal_cross_term_default_eps_inflates_the_torque(
    paper: tuple[SimResult, dict[str, Any]],
) -> None:
    # With the default cross_eps = 1e-6 the amplification 1 / lambda2 is capped
    # at 1 / (2 eps); on `paper` the run stays inside its set in this build
    # (whether it does is as chaotic as with smaller eps: `paper-tight` leaves
    # it), and the torque peaks are two orders of magnitude above the
    # non-singular form's: measured 207 N m against 2.2 N m.
    result, metrics = run("paper", literal(1e-6))
    assert np.all(np.isfinite(result.data))
    assert_torque_within_limits(result)
    assert max(metrics["tau_max_abs"]) > 50.0
    assert max(metrics["tau_max_abs"]) > 20.0 * max(paper[1]["tau_max_abs"])


# --------------------------------------------------------------------------
# Tight torque limits: the two conventions of dtau
# --------------------------------------------------------------------------


def test_tight_limits_eq21_winds_up() -> None:
    result, metrics = run("paper-tight", ["controller.compensation=eq21"])
    assert metrics["constraint_held"] is True
    assert_torque_within_limits(result)
    # Measured: saturated 99.9 % of the time.
    assert metrics["sat_fraction"] > 0.5
    # Measured: max |q - q_r| = (1.41 m, 1.35 m, 1.53 rad), beyond 0.5 m from
    # t = 7.5 s on.
    position_error = metrics["tracking_error_max_abs"][:2]
    assert all(value > 0.5 for value in position_error), position_error
    # ... while e1 stays inside its bound (measured peak |e1| = 0.491, 0.494,
    # 0.488), because beta1 absorbs the error (measured peak |beta1| =
    # 1.19, 1.18, 1.31).
    b1 = bounds(result, "b1")
    assert np.all(np.abs(result.vec("e1")) < b1)
    assert np.all(np.max(np.abs(result.vec("beta1")), axis=0) > 0.5)
    e1 = true_error(result) - result.vec("beta1")
    np.testing.assert_allclose(result.vec("e1"), e1, rtol=0.0, atol=1e-12)


def test_tight_limits_eq7_tracks() -> None:
    result, metrics = run("paper-tight", ["controller.compensation=eq7"])
    assert metrics["constraint_held"] is True
    assert_torque_within_limits(result)
    # Measured: max |q - q_r| = (0.400 m, 0.404 m, 0.300 rad) (the initial
    # error), saturated 0.7 % of the time, RMS over the last 10 s as in the
    # unsaturated run (0.011 m, 0.015 m).
    position_error = metrics["tracking_error_max_abs"][:2]
    assert all(value < 0.5 for value in position_error), position_error
    assert metrics["sat_fraction"] < 0.05
    assert all(value < 0.05 for value in metrics["rms_error_last"])


# --------------------------------------------------------------------------
# A harsher limit: +-0.07 N m
# --------------------------------------------------------------------------


def test_harsh_limits_eq7_leaves_the_constraint_set() -> None:
    result, metrics = run("paper", [*LIMIT_007, "controller.compensation=eq7"])
    first = result.info["first_violation_t"]
    # Measured: t = 1.049 s, through e2_y (margin2_y = -0.007); lambda2, tau
    # and dtau had grown near the bound and one Euler step of beta2 carried
    # e2 through it.
    assert 1.0 <= first <= 1.1
    assert metrics["first_violation_t"] == pytest.approx(first)
    assert metrics["constraint_held"] is False
    k = round(first / result.dt)
    assert result.vec("margin2")[k].min() < 0.0
    assert np.all(np.isfinite(result.data))
    assert_torque_within_limits(result)


def test_harsh_limits_without_compensation_stays_inside() -> None:
    result, metrics = run("paper", [*LIMIT_007, "controller.compensation=off"])
    # Measured: no violation, smallest margin 0.0196, saturated 97 % of the
    # time, RMS error over the last 10 s (0.055 m, 0.114 m, 0.071 rad).
    assert metrics["constraint_held"] is True
    assert math.isnan(result.info["first_violation_t"])
    assert metrics["margin_min"] > 0.0
    assert metrics["sat_fraction"] > 0.5
    assert_torque_within_limits(result)
