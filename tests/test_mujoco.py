"""The controller on the roller-level MuJoCo robot (skipped when MuJoCo is not installed).

The 60 s paper run is made once per module (``paper_run``) and shared.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from omnictrl.mujoco import gl

# choose the offscreen OpenGL backend before MuJoCo is imported (it reads MUJOCO_GL once)
GL_BACKEND = gl.gl_backend()
mujoco = pytest.importorskip("mujoco")

from omnictrl.cli import main  # noqa: E402
from omnictrl.mujoco import (  # noqa: E402
    DRIVE_DIRECTIONS,
    MujocoResult,
    MujocoRobot,
    build_model,
    identify,
    plant_coefficients,
    run_mujoco,
)
from omnictrl.scenario import PlantParams, load_scenario  # noqa: E402

needs_gl = pytest.mark.skipif(
    GL_BACKEND is None, reason="no OpenGL backend renders offscreen here (egl, osmesa)"
)


@pytest.fixture(scope="module")
def paper_run() -> MujocoResult:
    """The paper scenario, 60 s, closed on MuJoCo, with its ideal-plant twin."""
    return run_mujoco("paper", frames=False)


@pytest.fixture(scope="module")
def robot() -> MujocoRobot:
    return MujocoRobot(PlantParams())


def test_mjcf_loads_with_the_plant_parameters(robot: MujocoRobot) -> None:
    m = robot.model
    p = PlantParams()
    n_rollers = robot.geometry.rollers.n
    assert m.nu == 3
    assert m.njnt == 1 + 3 + 3 * n_rollers
    chassis = robot.chassis_id
    assert m.body_subtreemass[chassis] == pytest.approx(p.m)
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    full = np.zeros((m.nv, m.nv))
    for j in range(m.nv):  # columns of the mass matrix (mj_mulM has one signature in 3.x and 4.x)
        unit = np.zeros(m.nv)
        unit[j] = 1.0
        column = np.zeros(m.nv)
        mujoco.mj_mulM(m, data, column, unit)
        full[:, j] = column
    # free joint: translational mass m, yaw inertia Iv about the centre; wheels: Iw
    assert full[0, 0] == pytest.approx(p.m)
    assert full[5, 5] == pytest.approx(p.Iv, rel=1e-9)
    for dof in robot.wheel_dof:
        assert full[dof, dof] == pytest.approx(p.Iw, rel=1e-9)
        assert m.dof_damping[dof] == pytest.approx(p.c)
    np.testing.assert_allclose(m.actuator_gear[:, 0], p.n)


def test_wheel_axles_follow_the_drive_directions(robot: MujocoRobot) -> None:
    """Wheel i sits at L (d_iy, -d_ix) with its axle along z x d_i: r w_i = d_i . v + L omega."""
    data = mujoco.MjData(robot.model)
    mujoco.mj_forward(robot.model, data)
    for i, (dx, dy) in enumerate(DRIVE_DIRECTIONS):
        body = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_BODY, f"wheel{i + 1}")
        np.testing.assert_allclose(data.xpos[body][:2], [0.4 * dy, -0.4 * dx], atol=1e-12)
        joint = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, f"wheel{i + 1}")
        np.testing.assert_allclose(data.xaxis[joint], [-dy, dx, 0.0], atol=1e-12)


def test_torque_limits_become_the_control_range() -> None:
    xml = build_model(PlantParams(), tau_min=[-1, -1, -1], tau_max=[1, 1, 1])
    m = mujoco.MjModel.from_xml_string(xml)
    np.testing.assert_allclose(m.actuator_ctrlrange, [[-1, 1]] * 3)
    assert all(m.actuator_ctrllimited)


def test_robot_rests_on_its_three_wheels(robot: MujocoRobot) -> None:
    robot.place((0.2, -0.1, 0.5), (0.0, 0.0, 0.0))
    robot.apply([0.0, 0.0, 0.0])
    robot.step(round(1.0 / robot.model.opt.timestep))
    assert robot.height() == pytest.approx(0.05, abs=2e-4)
    assert robot.tilt() < 1e-3
    assert all(c >= 1 for c in robot.wheel_contacts())
    q, v = robot.state()
    np.testing.assert_allclose(q, [0.2, -0.1, 0.5], atol=1e-4)
    assert np.max(np.abs(v)) < 1e-3
    # the chassis touches the floor only through the rollers
    for j in range(robot.data.ncon):
        con = robot.data.contact[j]
        other = con.geom2 if con.geom1 == robot.floor_id else con.geom1
        assert robot.roller_geom_wheel[other] >= 0


def test_place_sets_a_consistent_velocity(robot: MujocoRobot) -> None:
    v0 = (0.1, 0.1, 0.1)
    robot.place((0.4, -0.4, 0.3), v0)
    q, v = robot.state()
    np.testing.assert_allclose(q, [0.4, -0.4, 0.3], atol=1e-12)
    np.testing.assert_allclose(v, v0, atol=1e-12)
    speeds = robot.wheel_speeds()
    expected = [(dx * v0[0] + dy * v0[1] + 0.4 * v0[2]) / 0.05 for dx, dy in DRIVE_DIRECTIONS]
    np.testing.assert_allclose(speeds, expected, atol=1e-12)
    robot.apply([0.0, 0.0, 0.0])
    robot.step(20)  # no impact on the first steps
    assert np.max(np.abs(np.asarray(robot.state()[1]) - v0)) < 2e-3


def test_identified_coefficients_match_the_formulas() -> None:
    result = identify("paper", duration=10.0)
    expected = plant_coefficients(PlantParams())
    assert result.max_B_error() < 0.10
    # sign pattern of B: the corrected second row (sqrt3 b1, -sqrt3 b1, 0)
    np.testing.assert_array_equal(
        np.sign(np.round(result.fitted["B"] / expected["b1"], 1)),
        np.sign(np.round(expected["B"] / expected["b1"], 1)),
    )
    for name in ("a1", "a2", "a3", "b1", "b2"):
        assert abs(result.relative_error(name)) < 0.10, name
    assert np.all(result.fitted["r2"] > 0.9)


def test_paper_scenario_tracks_on_mujoco(paper_run: MujocoResult) -> None:
    metrics = paper_run.metrics()
    b1 = np.asarray(paper_run.params["controller"]["b1"])
    err = paper_run.vec("q") - paper_run.vec("q_ref")
    assert np.all(np.max(np.abs(err), axis=0) < b1)  # the true error, not only e1
    assert metrics["constraint_held"] is True
    assert np.all(np.asarray(metrics["rms_error_last"]) < 0.05)
    assert paper_run.info["first_violation_t"] != paper_run.info["first_violation_t"]  # NaN
    d = paper_run.diagnostics
    assert min(d["wheel_contact_fraction"]) == 1.0
    assert d["tilt_max_rad"] < 1e-3
    assert abs(d["height_min_m"] - 0.05) < 5e-4


def test_paper_scenario_on_mujoco_agrees_with_the_ideal_plant(paper_run: MujocoResult) -> None:
    assert paper_run.ideal is not None
    cmp = paper_run.comparison
    assert max(cmp["max_abs_diff"]["q"]) < 5e-3
    assert max(cmp["max_abs_diff"]["V"]) < 5e-3
    rms_mj = np.asarray(cmp["metrics"]["rms_error_last"]["mujoco"])
    rms_id = np.asarray(cmp["metrics"]["rms_error_last"]["ideal"])
    np.testing.assert_allclose(rms_mj, rms_id, rtol=0.1)
    assert len(paper_run) == len(paper_run.ideal)


def test_disturbance_reaches_the_chassis() -> None:
    """A constant body-frame acceleration d accelerates the MuJoCo robot like the ideal plant."""
    robot = MujocoRobot(PlantParams())
    robot.place((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    steps = round(0.5 / robot.model.opt.timestep)
    for _ in range(steps):
        robot.apply([0.0, 0.0, 0.0], (0.2, 0.0, 0.1), robot.yaw())
        robot.step()
    _, v = robot.state()
    k = plant_coefficients(PlantParams())
    # ideal plant: v' = a1 v + 0.2, omega' = a3 omega + 0.1 (ignoring the tiny cross term)
    vx = 0.2 / -k["a1"] * (1 - np.exp(k["a1"] * 0.5))
    om = 0.1 / -k["a3"] * (1 - np.exp(k["a3"] * 0.5))
    assert v[0] == pytest.approx(vx, rel=0.03)
    assert v[2] == pytest.approx(om, rel=0.03)


def _run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_run_on_mujoco_writes_the_ideal_outputs_and_the_comparison(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["run", "paper", "--plant", "mujoco", "--out", str(out), "--set", "sim.duration=2"]
    code, stdout, _ = _run_cli(capsys, *argv, "--video")
    assert code == 0
    names = {p.name for p in out.iterdir()}
    ideal_out = tmp_path / "ideal"
    assert (
        _run_cli(capsys, "run", "paper", "--out", str(ideal_out), "--set", "sim.duration=2")[0] == 0
    )
    assert {p.name for p in ideal_out.iterdir()} <= names
    extra = {"model.xml", "ideal_trajectory.csv", "comparison.json", "comparison.md"}
    assert extra | {"mujoco_vs_ideal.png"} <= names
    if GL_BACKEND is not None:
        assert {"frames.png", "robot.gif"} <= names
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "MuJoCo robot against the ideal plant" in page
    assert "real time" in stdout
    mujoco.MjModel.from_xml_path(str(out / "model.xml"))


def test_cli_video_needs_mujoco(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run_cli(capsys, "run", "paper", "--video", "--out", str(tmp_path / "x"))
    assert code == 2
    assert "--plant mujoco" in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("override", "field"),
    [("initial.W=" + str([[0.1] * 11] * 3), "initial.W"), ("sim.dt=0.00075", "sim.dt")],
)
def test_cli_refuses_what_the_mujoco_loop_cannot_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], override: str, field: str
) -> None:
    out = tmp_path / "x"
    argv = ["run", "paper", "--plant", "mujoco", "--out", str(out), "--set", override]
    code, _, err = _run_cli(capsys, *argv)
    assert code == 2
    assert field in err
    assert not out.exists()


def test_cli_identify(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "id.json"
    argv = ["identify", "--plant", "mujoco", "--duration", "5", "--tolerance", "0.1"]
    code, stdout, _ = _run_cli(capsys, *argv, "--json", str(out))
    assert code == 0
    for name in ("a1", "a2", "a3", "b1", "b2", "B[2,1]"):
        assert name in stdout
    assert "rel. error" in stdout
    assert out.exists()


@needs_gl
def test_rendering_writes_images_of_the_expected_size(tmp_path: Path) -> None:
    from omnictrl.mujoco.render import render_frames, write_gif, write_strip
    from PIL import Image

    robot = MujocoRobot(PlantParams())
    robot.place((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    t = np.linspace(0.0, 10.0, 101)
    q_ref = np.column_stack([np.sin(0.1 * t), np.sin(0.2 * t), np.zeros_like(t)])
    states: list[Any] = [np.array(robot.data.qpos)]
    robot.step(100)
    states.append(np.array(robot.data.qpos))
    images = render_frames(
        robot.model, states, times=[0.0, 1.0], q_ref=q_ref, t_ref=t, size=(160, 120)
    )
    assert len(images) == 2
    for image in images:
        assert image.shape == (120, 160, 3)
        assert image.dtype == np.uint8
        assert image.std() > 5.0  # not blank
    strip = write_strip(images, tmp_path / "strip.png", columns=3)
    with Image.open(strip) as img:
        assert img.size == (320, 120)
    gif = write_gif(images, tmp_path / "a.gif", frame_ms=50)
    with Image.open(gif) as img:
        assert img.size == (160, 120)
        assert getattr(img, "n_frames", 1) == 2
    assert gif.stat().st_size > 0


def test_require_rendering_names_the_backend() -> None:
    if GL_BACKEND is None:
        with pytest.raises(gl.RenderingUnavailableError):
            gl.require_rendering()
    else:
        assert gl.require_rendering() == GL_BACKEND


def test_tight_limits_scenario_respects_the_control_range() -> None:
    scenario = load_scenario("paper-tight", overrides=["sim.duration=3"])
    result = run_mujoco(scenario, compare_ideal=False)
    hi = np.asarray(scenario.controller.tau_max)
    assert np.all(np.abs(result.vec("tau")) <= hi + 1e-12)


def test_run_without_opengl_skips_rendering_with_a_message(tmp_path: Path) -> None:
    """With no usable OpenGL backend the run still writes everything but the pictures."""
    code = (
        "from omnictrl.cli import main\n"
        f"raise SystemExit(main(['run', 'paper', '--plant', 'mujoco', '--video', '--out', "
        f"{str(tmp_path / 'out')!r}, '--set', 'sim.duration=0.5']))\n"
    )
    env = dict(os.environ, MUJOCO_GL="disable", MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert "rendering: unavailable" in proc.stdout
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert "report.html" in names and "comparison.md" in names
    assert "frames.png" not in names and "robot.gif" not in names


def test_compare_runs_every_controller_on_the_mujoco_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from omnictrl.experiments.compare import compare
    from omnictrl.mujoco import MujocoPlant

    controllers = ["blf-dsc", "computed-torque", "cascade-pi"]
    result = compare(
        "paper", controllers=controllers, overrides=["sim.duration=3"], plant=MujocoPlant()
    )
    assert result.plant.name == "mujoco" and result.names == controllers
    ideal = compare("paper", controllers=controllers, overrides=["sim.duration=3"])
    for name in controllers:
        mj, id_ = result[name], ideal[name]
        assert mj.status == "held", mj.note
        # the same controller on real physics: close to, but not the ideal run
        diff = np.abs(mj.result.vec("q") - id_.result.vec("q")).max()
        assert 0.0 < diff < 5e-3, (name, diff)
    out = tmp_path / "cmp"
    code, _, _ = _run_cli(
        capsys, "compare", "paper", "--plant", "mujoco", "--controllers", "blf-dsc",
        "--set", "sim.duration=1", "--out", str(out),
    )  # fmt: skip
    assert code == 0
    assert "on the MuJoCo robot" in (out / "comparison.md").read_text()
