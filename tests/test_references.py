"""Reference trajectories: derivatives, geometry, the waypoint spline, and the core's q_r.

Every reference type is checked twice: the Python evaluation
(``omnictrl.references.evaluate``) and the native core's, which a run logs
in the columns ``x_ref .. theta_ref`` and ``dx_ref .. dtheta_ref``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import omnictrl
import pytest
from conftest import toml_value
from numpy.typing import NDArray
from omnictrl import references
from omnictrl.scenario import (
    CircleReference,
    LemniscateReference,
    SinusoidReference,
    WaypointsReference,
    load_scenario,
)

#: Step of the central finite differences of the Python evaluation, s.
H = 1e-4
#: Tolerance of q_r' against a central finite difference of q_r.
FD_TOL = 1e-6

WAYPOINTS = WaypointsReference(
    poses=(
        (0.0, 0.0, 0.0),
        (0.3, 0.2, 0.25),
        (0.5, -0.1, -0.2),
        (0.2, -0.3, 0.1),
        (0.6, 0.4, 0.3),
    ),
    times=(1.0, 3.0, 4.5, 7.0, 9.0),
)

#: One reference of every type, some with unusual parameters (clockwise
#: circle, fixed heading, non-zero phases and offsets, uneven knot spacing).
REFERENCES: dict[str, Any] = {
    "sinusoid-paper": SinusoidReference(),
    "sinusoid-rate": SinusoidReference(
        amplitude=(0.4, -0.3, 0.2),
        omega=(0.7, 1.3, -0.5),
        phase=(0.1, -2.0, 3.0),
        offset=(1.0, -2.0, 0.5),
        rate=(0.05, -0.02, 0.1),
    ),
    "circle-tangent": CircleReference(
        radius=1.2, omega=0.3, centre=(0.5, -1.0), phase=0.4, theta0=0.2
    ),
    "circle-clockwise": CircleReference(radius=0.8, omega=-0.25, phase=-1.0, theta0=-0.3),
    "circle-fixed": CircleReference(radius=2.0, omega=0.1, heading="fixed", theta0=0.7),
    "lemniscate": LemniscateReference(
        a=1.5, omega=0.15, centre=(0.2, -0.1), phase=0.3, theta0=0.1, theta_amplitude=0.5
    ),
    "lemniscate-fixed": LemniscateReference(a=0.7, omega=-0.4),
    "waypoints": WAYPOINTS,
}


def _times(ref: Any) -> NDArray[np.float64]:
    """Sample times covering the reference, avoiding the spline's breaks by more than H."""
    t = np.linspace(0.0, 12.0, 1201) + 0.5e-3
    if isinstance(ref, WaypointsReference):
        breaks = np.asarray(ref.times)
        t = t[np.min(np.abs(t[:, None] - breaks[None, :]), axis=1) > 2 * H]
    return t


# --------------------------------------------------------------------------
# Python evaluation
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(REFERENCES))
def test_derivative_matches_a_central_difference(name: str) -> None:
    ref = REFERENCES[name]
    t = _times(ref)
    q, dq = references.evaluate(ref, t)
    q_plus, _ = references.evaluate(ref, t + H)
    q_minus, _ = references.evaluate(ref, t - H)
    np.testing.assert_allclose(dq, (q_plus - q_minus) / (2 * H), rtol=0, atol=FD_TOL)
    assert q.shape == dq.shape == (t.size, 3)


@pytest.mark.parametrize("name", list(REFERENCES))
def test_acceleration_matches_a_central_difference(name: str) -> None:
    ref = REFERENCES[name]
    t = _times(ref)
    _, dq_plus = references.evaluate(ref, t + H)
    _, dq_minus = references.evaluate(ref, t - H)
    ddq = references.acceleration(ref, t)
    np.testing.assert_allclose(ddq, (dq_plus - dq_minus) / (2 * H), rtol=0, atol=FD_TOL)


def test_circle_geometry() -> None:
    t = np.linspace(0.0, 40.0, 801)
    for ref in (REFERENCES["circle-tangent"], REFERENCES["circle-clockwise"]):
        q, dq = references.evaluate(ref, t)
        centre = np.asarray(ref.centre)
        np.testing.assert_allclose(np.hypot(*(q[:, :2] - centre).T), ref.radius, atol=1e-12)
        phi = ref.omega * t + ref.phase
        np.testing.assert_allclose(q[:, 0], centre[0] + ref.radius * np.cos(phi), atol=1e-12)
        np.testing.assert_allclose(q[:, 1], centre[1] + ref.radius * np.sin(phi), atol=1e-12)
        # tangent heading: theta_r - theta0 is the direction of travel
        travel = np.arctan2(dq[:, 1], dq[:, 0])
        gap = np.angle(np.exp(1j * (q[:, 2] - ref.theta0 - travel)))
        np.testing.assert_allclose(gap, 0.0, atol=1e-12)
        np.testing.assert_allclose(dq[:, 2], ref.omega, atol=1e-15)
        speed = np.hypot(dq[:, 0], dq[:, 1])
        np.testing.assert_allclose(speed, ref.radius * abs(ref.omega), atol=1e-12)
    fixed = REFERENCES["circle-fixed"]
    q, dq = references.evaluate(fixed, t)
    np.testing.assert_array_equal(q[:, 2], fixed.theta0)
    np.testing.assert_array_equal(dq[:, 2], 0.0)


def test_lemniscate_formula() -> None:
    ref = REFERENCES["lemniscate"]
    t = np.linspace(0.0, 50.0, 501)
    q, _ = references.evaluate(ref, t)
    phi = ref.omega * t + ref.phase
    expected = np.stack(
        [
            ref.centre[0] + ref.a * np.sin(phi),
            ref.centre[1] + 0.5 * ref.a * np.sin(2 * phi),
            ref.theta0 + ref.theta_amplitude * np.sin(phi),
        ],
        axis=1,
    )
    np.testing.assert_allclose(q, expected, atol=1e-12)
    # a closed figure eight: one period later it is back where it started
    period = 2 * math.pi / abs(ref.omega)
    q0, _ = references.evaluate(ref, [1.0, 1.0 + period])
    np.testing.assert_allclose(q0[0], q0[1], atol=1e-12)


def test_sinusoid_formula() -> None:
    ref = REFERENCES["sinusoid-rate"]
    t = np.linspace(0.0, 30.0, 301)
    q, dq = references.evaluate(ref, t)
    a, w, p = (np.asarray(v) for v in (ref.amplitude, ref.omega, ref.phase))
    arg = w * t[:, None] + p
    np.testing.assert_allclose(
        q, a * np.sin(arg) + np.asarray(ref.offset) + np.asarray(ref.rate) * t[:, None], atol=1e-12
    )
    np.testing.assert_allclose(dq, a * w * np.cos(arg) + np.asarray(ref.rate), atol=1e-12)
    # the default is the paper's q_r = (1.5 sin 0.1t, sin 0.2t, sin 0.1t)
    q, _ = references.evaluate(SinusoidReference(), t)
    paper = np.stack([1.5 * np.sin(0.1 * t), np.sin(0.2 * t), np.sin(0.1 * t)], axis=1)
    np.testing.assert_allclose(q, paper, atol=1e-15)


# --------------------------------------------------------------------------
# The waypoint spline
# --------------------------------------------------------------------------


def _segment(coeffs: NDArray[np.float64], j: int, s: float) -> tuple[NDArray[np.float64], ...]:
    """Value, first and second derivative of segment j at local time s."""
    c0, c1, c2, c3 = (coeffs[j, :, k] for k in range(4))
    return (
        c0 + s * (c1 + s * (c2 + s * c3)),
        c1 + s * (2 * c2 + 3 * s * c3),
        2 * c2 + 6 * s * c3,
    )


def test_spline_passes_through_its_waypoints() -> None:
    poses, times = np.asarray(WAYPOINTS.poses), np.asarray(WAYPOINTS.times)
    q, _ = references.evaluate(WAYPOINTS, times)
    np.testing.assert_allclose(q, poses, rtol=0, atol=1e-12)


def test_spline_is_twice_continuously_differentiable_at_the_knots() -> None:
    config = WAYPOINTS.to_core()
    breaks = np.asarray(config["breaks"])
    coeffs = np.asarray(config["coeffs"])
    poses = np.asarray(WAYPOINTS.poses)
    assert coeffs.shape == (len(breaks) - 1, 3, 4)
    for j in range(1, len(breaks) - 1):
        left = _segment(coeffs, j - 1, breaks[j] - breaks[j - 1])  # limit from the left
        right = _segment(coeffs, j, 0.0)  # value from the right
        for order, (lv, rv) in enumerate(zip(left, right, strict=True)):
            scale = 1.0 + float(np.max(np.abs(rv)))
            np.testing.assert_allclose(
                lv, rv, rtol=0, atol=1e-10 * scale, err_msg=f"knot {j}, derivative {order}"
            )
        np.testing.assert_allclose(right[0], poses[j], atol=1e-12)
    # the same through the public evaluation, just either side of each interior knot
    eps = 1e-7
    for knot in breaks[1:-1]:
        q_l, dq_l = references.evaluate(WAYPOINTS, knot - eps)
        q_r, dq_r = references.evaluate(WAYPOINTS, knot + eps)
        np.testing.assert_allclose(q_l, q_r, atol=1e-6)
        np.testing.assert_allclose(dq_l, dq_r, atol=1e-6)
        np.testing.assert_allclose(
            references.acceleration(WAYPOINTS, knot - eps),
            references.acceleration(WAYPOINTS, knot + eps),
            atol=1e-5,
        )


def test_spline_is_clamped_and_holds_outside_its_times() -> None:
    poses, times = np.asarray(WAYPOINTS.poses), np.asarray(WAYPOINTS.times)
    # zero velocity at both ends (clamped)
    _, dq = references.evaluate(WAYPOINTS, [times[0], times[-1]])
    np.testing.assert_allclose(dq, 0.0, atol=1e-12)
    coeffs = np.asarray(WAYPOINTS.to_core()["coeffs"])
    np.testing.assert_allclose(_segment(coeffs, 0, 0.0)[1], 0.0, atol=1e-12)
    end = _segment(coeffs, len(times) - 2, times[-1] - times[-2])[1]
    np.testing.assert_allclose(end, 0.0, atol=1e-12)
    # before the first time and after the last the pose holds, at rest
    q, dq = references.evaluate(WAYPOINTS, [0.0, 0.5, times[0]])
    np.testing.assert_allclose(q, np.repeat(poses[:1], 3, axis=0), atol=1e-12)
    np.testing.assert_array_equal(dq[:2], 0.0)
    q, dq = references.evaluate(WAYPOINTS, [times[-1], times[-1] + 1.0, 100.0])
    np.testing.assert_allclose(q, np.repeat(poses[-1:], 3, axis=0), atol=1e-12)
    np.testing.assert_array_equal(dq, 0.0)


def test_two_waypoints_give_a_smooth_rest_to_rest_move() -> None:
    ref = WaypointsReference(poses=((0.0, 0.0, 0.0), (1.0, -2.0, 0.5)), times=(0.0, 10.0))
    t = np.linspace(0.0, 10.0, 101)
    q, dq = references.evaluate(ref, t)
    # a clamped cubic between two rests: 3 s^2 - 2 s^3 of the move, s = t / T
    s = t / 10.0
    shape = 3 * s**2 - 2 * s**3
    np.testing.assert_allclose(q, shape[:, None] * np.array([1.0, -2.0, 0.5]), atol=1e-12)
    assert np.all(dq[1:-1, 0] > 0)  # monotone, no overshoot


# --------------------------------------------------------------------------
# The core's reference (logged by a run)
# --------------------------------------------------------------------------

#: Scenarios whose references cover every type: (built-in scenario, overrides).
CORE_CASES: dict[str, tuple[str, list[str]]] = {
    "sinusoid": ("paper", ["reference.rate=[0.01, -0.02, 0.03]", "reference.phase=[0.1,0.2,0.3]"]),
    "circle": ("circle", []),
    "circle-clockwise": ("circle", ["reference.omega=-0.2", "reference.phase=1.5707963267948966"]),
    "lemniscate": ("lemniscate", []),
    "waypoints": (
        "paper",
        [
            "reference.type=waypoints",
            f"reference.poses={[list(p) for p in WAYPOINTS.poses]}",
            f"reference.times={list(WAYPOINTS.times)}",
        ],
    ),
}


def _core_run(name: str) -> tuple[Any, Any]:
    pytest.importorskip("omnictrl._core")
    base, overrides = CORE_CASES[name]
    doc = load_scenario(base).to_dict()
    if name == "waypoints":
        doc["reference"] = {}  # the sinusoid's keys are not keys of a spline
    overrides = [*overrides, "sim.duration=10.5"]
    draft = omnictrl.Scenario.from_dict(doc, overrides=overrides, core_checks=False)
    q_r0 = references.evaluate(draft.reference, 0.0)[0][0]
    start = [float(x) for x in q_r0 + np.array([0.1, -0.1, 0.05])]  # inside the bounds b1
    scenario = omnictrl.Scenario.from_dict(doc, overrides=[*overrides, f"initial.q={start}"])
    return scenario, omnictrl.simulate(scenario)


@pytest.mark.parametrize("name", list(CORE_CASES))
def test_core_reference_equals_the_python_evaluation(name: str) -> None:
    scenario, result = _core_run(name)
    q, dq = references.evaluate(scenario.reference, result.t)
    np.testing.assert_allclose(result.vec("q_ref"), q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.vec("dq_ref"), dq, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", list(CORE_CASES))
def test_core_reference_derivative_matches_a_central_difference(name: str) -> None:
    _, result = _core_run(name)
    dt = result.dt
    q, dq = result.vec("q_ref"), result.vec("dq_ref")
    fd, mid, t = (q[2:] - q[:-2]) / (2 * dt), dq[1:-1], result.t[1:-1]
    if name == "waypoints":
        # the spline's second derivative jumps at its first and last time, where it
        # starts and ends at rest: a difference straddling them is off by O(dt)
        ends = np.asarray([WAYPOINTS.times[0], WAYPOINTS.times[-1]])
        keep = np.min(np.abs(t[:, None] - ends[None, :]), axis=1) > 0.5 * dt
        assert np.count_nonzero(~keep) == 2  # the rows at the two ends themselves
        fd, mid = fd[keep], mid[keep]
    np.testing.assert_allclose(mid, fd, rtol=0, atol=FD_TOL)


# --------------------------------------------------------------------------
# Documentation
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cls", "heading"),
    [
        (CircleReference, '### Circle (`type = "circle"`)'),
        (LemniscateReference, '### Figure eight (`type = "lemniscate"`)'),
        (WaypointsReference, '### Waypoints (`type = "waypoints"`)'),
    ],
)
def test_docs_list_every_key_of_every_reference_type(cls: Any, heading: str) -> None:
    docs = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
    text = docs.read_text(encoding="utf-8")
    start = text.index(heading)
    end = text.find("\n### ", start + 1)
    chunk = text[start : end if end >= 0 else None]
    resolved = omnictrl.Scenario(reference=cls()).to_dict()["reference"]
    for name in cls.model_fields:
        if name == "type":
            continue
        rows = [line for line in chunk.splitlines() if line.startswith(f"| `{name}` |")]
        assert len(rows) == 1, f"reference.{name} of {cls.__name__} is not documented"
        assert f"`{toml_value(resolved[name])}`" in rows[0], f"default of reference.{name}"
