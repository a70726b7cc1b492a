"""Robots of N wheels in MuJoCo: layouts, their rigid-body model, MJCF, rollers, identification.

The layout and model checks need no MuJoCo; the rest is skipped without it.
The identifications are made once per module and shared.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import oracle
import pytest
from omnictrl.mujoco import ModelOptions, build_model, model_geometry
from omnictrl.mujoco.layout import (
    DRIVE_DIRECTIONS,
    Wheel,
    rigid_body_model,
    wheel_layout,
    wheel_matrix,
)

PAPER = {"m": 9.0, "L": 0.4, "r": 0.05, "Iv": 11.0, "Iw": 0.05, "c": 0.02, "n": 1.0}
#: sha256 of the kiwi's MJCF for the paper's plant (the text the validated model has had).
KIWI_SHA256 = "dfa39ae3296df12bdf26ffacfb558f12391d99def0bd2f2101b66b2e201949ba"
#: Largest relative error of an entry of the identified B. The mecanum misses 1 %: a roller
#: whose centre is psi past the bottom has its axle tilted out of the floor's plane, so the
#: wheel rolls with tan(gamma) / cos(psi) in place of tan(gamma) (1.027 times it on average
#: over a pitch of 8 rollers), which takes about 2 % off B's lateral row, and the ripple of
#: that angle at the roller-passing frequency, through the heavy wheels (Iw / r^2 = 20 kg
#: each), is most of the fit's residual. More rollers shrink the bias (12: 1.4 %, 16: 1.2 to
#: 1.6 % over 20 to 30 s) but then two rollers share the contact and fight; 16 rollers with
#: stiffer contacts (solref=(0.001, 1.0), timestep=2.5e-4) meet 1 % (0.73 % over 30 s, seed
#: 0), at about four times the cost of this test's run.
B_TOLERANCE = {"omni4": 0.01, "mecanum4": 0.03}


def _oracle(wheels: Any, plant: dict[str, float] = PAPER) -> dict[str, Any]:
    return oracle.robot_model(
        list(wheels), plant["m"], plant["Iv"], plant["Iw"], plant["c"], plant["n"]
    )


# -- layouts ------------------------------------------------------------------


def test_kiwi_layout_is_the_papers() -> None:
    wheels = wheel_layout("kiwi", 0.4, 0.05)
    s3 = math.sqrt(3.0)
    assert [w.direction for w in wheels] == [(-0.5, s3 / 2), (-0.5, -s3 / 2), (1.0, 0.0)]
    assert [w.direction for w in wheels] == list(DRIVE_DIRECTIONS)
    for w, phi in zip(wheels, (30.0, 150.0, 270.0), strict=True):
        c, s = math.cos(math.radians(phi)), math.sin(math.radians(phi))
        np.testing.assert_allclose(w.position, [0.4 * c, 0.4 * s], atol=1e-15)
        np.testing.assert_allclose(w.direction, [-s, c], atol=1e-15)
        assert w.position == (0.4 * w.direction[1], -0.4 * w.direction[0])
        assert (w.radius, w.roller_angle) == (0.05, 0.0)


def test_omni4_layout() -> None:
    wheels = wheel_layout("omni4", 0.3, 0.04)
    assert len(wheels) == 4
    for w, phi in zip(wheels, (45.0, 135.0, 225.0, 315.0), strict=True):
        c, s = math.cos(math.radians(phi)), math.sin(math.radians(phi))
        np.testing.assert_allclose(w.position, [0.3 * c, 0.3 * s], atol=1e-15)
        np.testing.assert_allclose(w.direction, [-s, c], atol=1e-15)
        assert (w.radius, w.roller_angle) == (0.04, 0.0)


def test_mecanum4_layout() -> None:
    wheels = wheel_layout("mecanum4", 0.4, 0.05)
    lx = ly = 0.4 / math.sqrt(2.0)
    corners = [(lx, ly), (lx, -ly), (-lx, ly), (-lx, -ly)]  # FL, FR, RL, RR
    angles = [-45.0, 45.0, 45.0, -45.0]
    for w, corner, gamma in zip(wheels, corners, angles, strict=True):
        np.testing.assert_allclose(w.position, corner, atol=1e-15)
        assert w.direction == (1.0, 0.0)
        assert w.roller_angle == pytest.approx(math.radians(gamma), abs=1e-15)
    # the roller axle u = cos(gamma) d + sin(gamma) a of the front-left wheel
    fl = wheels[0]
    gamma = fl.roller_angle
    u = np.cos(gamma) * np.array(fl.direction) + np.sin(gamma) * np.array(fl.axle)
    np.testing.assert_allclose(u, [math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-15)


def test_layout_refuses_what_it_does_not_know() -> None:
    with pytest.raises(ValueError, match="preset"):
        wheel_layout("tricycle", 0.4, 0.05)
    with pytest.raises(ValueError, match="unit"):
        Wheel((0.1, 0.0), (1.0, 1.0), 0.05)
    with pytest.raises(ValueError, match="roller_angle"):
        Wheel((0.1, 0.0), (1.0, 0.0), 0.05, math.pi / 2)
    with pytest.raises(ValueError, match="wheels"):
        model_geometry(PAPER, wheels=wheel_layout("omni4", 0.4, 0.05)[:2])


# -- the rigid-body model -------------------------------------------------------


def test_oracle_gives_the_kiwis_closed_form() -> None:
    m, ell, r, iv, iw, c, n = (PAPER[k] for k in ("m", "L", "r", "Iv", "Iw", "c", "n"))
    model = _oracle(wheel_layout("kiwi", ell, r))
    d1 = 3 * iw + 2 * m * r**2
    d2 = 3 * iw * ell**2 + iv * r**2
    b1, b2 = n * r / d1, n * r * ell / d2
    s3 = math.sqrt(3.0)
    expected_b = [[-b1, -b1, 2 * b1], [s3 * b1, -s3 * b1, 0.0], [b2, b2, b2]]
    np.testing.assert_allclose(model["B"], expected_b, rtol=1e-12, atol=1e-15)
    a1, a3 = -3 * c / d1, -3 * c * ell**2 / d2
    np.testing.assert_allclose(model["A"], np.diag([a1, a1, a3]), rtol=1e-12, atol=1e-15)
    k = oracle.plant_coefficients(PAPER)  # the paper's eq. (5) in the same oracle
    np.testing.assert_allclose(model["B"], k.B, rtol=1e-12, atol=1e-15)


def test_oracle_gives_the_mecanums_hand_values() -> None:
    m, ell, r, iv, iw, n = (PAPER[k] for k in ("m", "L", "r", "Iv", "Iw", "n"))
    model = _oracle(wheel_layout("mecanum4", ell, r))
    k = 2 * ell / math.sqrt(2.0)  # lx + ly
    jac = np.array([[1, -1, -k], [1, 1, k], [1, 1, -k], [1, -1, k]]) / r
    np.testing.assert_allclose(model["J"], jac, rtol=1e-12, atol=1e-12)
    mass = np.diag([m + 4 * iw / r**2, m + 4 * iw / r**2, iv + 4 * iw * k**2 / r**2])
    np.testing.assert_allclose(model["M"], mass, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(model["B"], n * np.linalg.inv(mass) @ jac.T, rtol=1e-12)


@pytest.mark.parametrize("preset", ["kiwi", "omni4", "mecanum4", "custom"])
def test_library_model_matches_the_oracle(preset: str) -> None:
    if preset == "custom":  # five wheels of mixed radii and roller angles, seeded
        rng = np.random.default_rng(7)
        wheels: tuple[Wheel, ...] = tuple(
            Wheel(
                (float(x), float(y)),
                (math.cos(float(t)), math.sin(float(t))),
                float(rad),
                float(g),
            )
            for x, y, t, rad, g in zip(
                rng.uniform(-0.4, 0.4, 5),
                rng.uniform(-0.4, 0.4, 5),
                rng.uniform(-math.pi, math.pi, 5),
                rng.uniform(0.03, 0.06, 5),
                rng.uniform(-0.8, 0.8, 5),
                strict=True,
            )
        )
    else:
        wheels = wheel_layout(preset, PAPER["L"], PAPER["r"])
    ours, theirs = rigid_body_model(wheels, PAPER), _oracle(wheels)
    for key in ("J", "M", "B", "A"):
        np.testing.assert_allclose(ours[key], theirs[key], rtol=1e-12, atol=1e-12, err_msg=key)
    np.testing.assert_allclose(wheel_matrix(wheels), theirs["J"], rtol=1e-12, atol=1e-12)
    # Coriolis: m M^-1 (vy, -vx, 0) omega
    coriolis = PAPER["m"] * np.linalg.inv(theirs["M"])[:, :2]
    np.testing.assert_allclose(ours["C"], coriolis, rtol=1e-12, atol=1e-15)


# -- MJCF -----------------------------------------------------------------------


def test_kiwi_mjcf_is_unchanged() -> None:
    xml = build_model(PAPER)
    assert hashlib.sha256(xml.encode()).hexdigest() == KIWI_SHA256
    assert build_model(PAPER, wheels="kiwi") == xml
    assert build_model(PAPER, wheels=wheel_layout("kiwi", 0.4, 0.05)) == xml
    assert "_lift" not in xml  # three wheels stand on rigid mounts


@pytest.mark.parametrize("preset", ["omni4", "mecanum4"])
def test_mjcf_text_of_four_wheels(preset: str) -> None:
    lo, hi = [-1.0, -2.0, -3.0, -4.0], [1.0, 2.0, 3.0, 4.0]
    root = ET.fromstring(build_model(PAPER, wheels=preset, tau_min=lo, tau_max=hi))
    assert root.get("model") == f"omnictrl-{preset}"
    motors = list(root.iter("motor"))
    assert [m.get("joint") for m in motors] == [f"wheel{i}" for i in (1, 2, 3, 4)]
    assert [m.get("ctrlrange") for m in motors] == [f"{a} {b}" for a, b in zip(lo, hi, strict=True)]
    with pytest.raises(ValueError, match="4 wheels"):
        build_model(PAPER, wheels=preset, tau_min=lo[:3], tau_max=hi[:3])


def test_mecanum_rollers_keep_the_omni_rolling_radius() -> None:
    """Tilted rollers are lengthened so that the rolling radius is the omni wheel's."""
    omni, mecanum = model_geometry(PAPER, wheels="omni4"), model_geometry(PAPER, wheels="mecanum4")
    assert mecanum.radius_ripple == pytest.approx(omni.radius_ripple, rel=1e-9)
    assert mecanum.radius_ripple < 1e-3
    assert mecanum.rollers.size[0] > omni.rollers.size[0]  # longer along the tilted axle
    psi = np.linspace(-math.pi / 8, math.pi / 8, 101)
    np.testing.assert_allclose(mecanum.rollers.support(psi), omni.rollers.support(psi), rtol=1e-12)
    offset = mecanum.rollers.lateral_offset(psi)
    assert np.all(np.abs(offset) < 0.15 * PAPER["r"])
    np.testing.assert_allclose(offset, -offset[::-1], atol=1e-15)  # odd in psi
    for shape in ("capsule", "sphere"):
        opts = ModelOptions(roller_shape=shape, n_rollers=12)
        tilted = model_geometry(PAPER, opts, wheels="mecanum4")
        straight = model_geometry(PAPER, opts, wheels="omni4")
        assert tilted.radius_ripple == pytest.approx(straight.radius_ripple, rel=1e-9), shape


# -- in MuJoCo --------------------------------------------------------------------


def _mujoco() -> Any:
    return pytest.importorskip("mujoco")


def _mass_matrix(mujoco: Any, model: Any, data: Any) -> np.ndarray:
    full = np.zeros((model.nv, model.nv))
    for j in range(model.nv):  # mj_mulM has one signature in 3.x and 4.x
        unit = np.zeros(model.nv)
        unit[j] = 1.0
        column = np.zeros(model.nv)
        mujoco.mj_mulM(model, data, column, unit)
        full[:, j] = column
    return full


@pytest.mark.parametrize("preset", ["omni4", "mecanum4"])
def test_model_compiles_with_the_plants_mass_and_inertia(preset: str) -> None:
    mujoco = _mujoco()
    from omnictrl.mujoco import MujocoRobot

    robot = MujocoRobot(PAPER, wheels=preset)
    m, n_rollers = robot.model, robot.geometry.rollers.n
    assert m.nu == 4
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
    assert sum("_roller" in name for name in names) == 4 * n_rollers
    assert sum(name.endswith("_lift") for name in names) == 4  # sprung mounts
    assert m.body_subtreemass[robot.chassis_id] == pytest.approx(PAPER["m"], rel=1e-12)
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    full = _mass_matrix(mujoco, m, data)
    assert full[0, 0] == pytest.approx(PAPER["m"], rel=1e-12)
    assert full[5, 5] == pytest.approx(PAPER["Iv"], rel=1e-9)
    for dof in robot.wheel_dof:
        assert full[dof, dof] == pytest.approx(PAPER["Iw"], rel=1e-9)
        assert m.dof_damping[dof] == pytest.approx(PAPER["c"])
    np.testing.assert_allclose(m.actuator_gear[:, 0], PAPER["n"])
    for i, wheel in enumerate(robot.wheels):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel{i + 1}")
        np.testing.assert_allclose(data.xpos[body][:2], wheel.position, atol=1e-12)
        joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wheel{i + 1}")
        np.testing.assert_allclose(data.xaxis[joint], [*wheel.axle, 0.0], atol=1e-12)
        # the roller at the bottom turns about u = cos(gamma) d + sin(gamma) a
        roller = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"wheel{i + 1}_roller0")
        g = wheel.roller_angle
        u = math.cos(g) * np.array(wheel.direction) + math.sin(g) * np.array(wheel.axle)
        np.testing.assert_allclose(data.xaxis[roller], [*u, 0.0], atol=1e-12)


@pytest.mark.parametrize("preset", ["omni4", "mecanum4"])
def test_robot_rolls_on_its_wheels(preset: str) -> None:
    """Resting on every wheel, wheel speeds J V, and the wheel centres' rolling radius."""
    mujoco = _mujoco()
    from omnictrl.mujoco import MujocoRobot

    robot = MujocoRobot(PAPER, wheels=preset)
    v0 = (0.2, 0.1, 0.1)
    robot.place((0.1, -0.2, 0.3), v0)
    np.testing.assert_allclose(robot.state()[1], v0, atol=1e-12)
    np.testing.assert_allclose(robot.wheel_speeds(), robot.rigid_body["J"] @ v0, atol=1e-12)
    assert np.max(np.abs(robot.wheel_slip())) < 1e-12
    bodies = [
        mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_BODY, f"wheel{i + 1}") for i in range(4)
    ]
    heights, contacts = [], []
    steps = round(1.0 / robot.model.opt.timestep)  # about 5 roller pitches
    for _ in range(steps):
        robot.apply([0.0] * 4)
        robot.step()
        heights.append([robot.data.xpos[b][2] for b in bodies])
        contacts.append(robot.wheel_contacts())
    assert np.all(np.asarray(contacts) >= 1)  # no wheel leaves the floor
    assert robot.tilt() < 1e-3
    h = np.asarray(heights)
    ripple = np.max(np.ptp(h, axis=0)) / PAPER["r"]
    # geometry: 0.03 %; in MuJoCo the contact compression varies as the rollers hand over
    assert ripple < 2e-3
    assert np.max(np.abs(h.mean(axis=0) - PAPER["r"])) < 2e-3 * PAPER["r"]
    # the ideal model coasts with V' = A V + C (omega vy, -omega vx): compare after 1 s
    _, v = robot.state()
    assert np.max(np.abs(np.asarray(v) - _coast(robot.rigid_body, v0, 1.0))) < 0.01


def _coast(model: dict[str, Any], v0: tuple[float, ...], duration: float) -> np.ndarray:
    v = np.asarray(v0, dtype=np.float64)
    dt = 1e-4
    for _ in range(round(duration / dt)):
        v = v + dt * (model["A"] @ v + model["C"] @ np.array([v[2] * v[1], -v[2] * v[0]]))
    return v


@pytest.fixture(scope="module")
def identified() -> dict[str, Any]:
    """omni4 and mecanum4 identified once per module (about 5 s and 5 s of MuJoCo)."""
    _mujoco()
    from omnictrl.mujoco import identify

    return {
        "omni4": identify(PAPER, wheels="omni4", duration=30.0),
        "mecanum4": identify(PAPER, wheels="mecanum4", duration=30.0),
    }


@pytest.mark.parametrize("preset", ["omni4", "mecanum4"])
def test_identified_B_matches_the_derivation(identified: dict[str, Any], preset: str) -> None:
    result = identified[preset]
    expected = rigid_body_model(wheel_layout(preset, 0.4, 0.05), PAPER)
    np.testing.assert_allclose(result.expected["B"], expected["B"])
    assert result.fitted["B"].shape == (3, 4)
    assert result.max_B_error() < B_TOLERANCE[preset]
    assert "B[3,4]" in result.table()
    assert result.layout == preset
