"""Runs of the built-in scenarios: determinism, reproducibility, tracking within the bounds."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import omnictrl
import pytest
from omnictrl import list_scenarios, load_scenario
from omnictrl.cli import main

pytest.importorskip("omnictrl._core")


def _cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, err.getvalue()


def test_run_is_deterministic_and_its_scenario_file_reproduces_it(tmp_path: Path) -> None:
    # noisy has disturbance noise and measurement noise, drawn from sim.seed
    args = ["--set", "sim.duration=2"]
    for name in ("a", "b"):
        code, err = _cli("run", "noisy", "--out", str(tmp_path / name), *args)
        assert code == 0, err
    first = (tmp_path / "a" / "trajectory.csv").read_bytes()
    assert first == (tmp_path / "b" / "trajectory.csv").read_bytes()
    assert (tmp_path / "a" / "scenario.toml").read_bytes() == (
        tmp_path / "b" / "scenario.toml"
    ).read_bytes()

    written = tmp_path / "a" / "scenario.toml"
    assert load_scenario(written) == load_scenario("noisy", overrides=["sim.duration=2"])
    code, err = _cli("run", str(written), "--out", str(tmp_path / "again"))
    assert code == 0, err
    assert (tmp_path / "again" / "trajectory.csv").read_bytes() == first


def test_the_seed_drives_the_noise() -> None:
    s = load_scenario("noisy", overrides=["sim.duration=1"])
    one = omnictrl.simulate(s)
    again = omnictrl.simulate(s)
    other = omnictrl.simulate(s, overrides=["sim.seed=2"])
    np.testing.assert_array_equal(one.data, again.data)
    assert not np.array_equal(one.vec("q"), other.vec("q"))
    # the logged disturbance holds the noise; without noise it is the paper's sinusoids
    quiet = omnictrl.simulate(
        s, overrides=["disturbance.noise_std=[0,0,0]", "noise.q_std=[0,0,0]", "noise.V_std=[0,0,0]"]
    )
    t = quiet.t[:, None]
    np.testing.assert_allclose(
        quiet.vec("d"), 0.1 * np.sin(np.array([1.0, 2.0, 3.0]) * t), atol=1e-12
    )
    assert np.max(np.abs(one.vec("d") - quiet.vec("d"))) > 0.05


@pytest.mark.parametrize("name", list_scenarios())
def test_every_builtin_runs(name: str) -> None:
    s = load_scenario(name, overrides=["sim.duration=3"])
    r = omnictrl.simulate(s)
    assert r.data.shape[0] == s.n_steps + 1 == 3001
    assert np.all(np.isfinite(r.data))
    assert np.all(r["constraint_ok"] == 1.0)
    lo, hi = np.asarray(s.controller.tau_min), np.asarray(s.controller.tau_max)
    tau = np.stack([r[f"tau_{w}"] for w in range(1, s.robot.n_wheels + 1)], axis=1)
    assert np.all(tau >= lo - 1e-12) and np.all(tau <= hi + 1e-12)


@pytest.mark.parametrize("name", ["circle", "lemniscate", "mismatch"])
def test_true_tracking_error_stays_within_b1(name: str) -> None:
    s = load_scenario(name)  # full duration
    assert s.sim.duration == 60.0
    r = omnictrl.simulate(s)
    error = np.max(np.abs(r.vec("q") - r.vec("q_ref")), axis=0)
    b1 = np.asarray(s.controller.b1)
    assert np.all(error < b1), f"max|q - q_r| = {error}, b1 = {b1}"
    assert np.all(r["constraint_ok"] == 1.0)
    # and it settles: over the last 10 s the error is a small fraction of b1
    late = r.t >= r.t[-1] - 10.0
    settled = np.max(np.abs(r.vec("q") - r.vec("q_ref"))[late], axis=0)
    assert np.all(settled < 0.2 * b1), f"late max|q - q_r| = {settled}"


def test_noise_signals_are_prefixes_and_independent_streams() -> None:
    short = load_scenario("noisy", overrides=["sim.duration=1"]).signals()
    long = load_scenario("noisy", overrides=["sim.duration=2"]).signals()
    assert set(short) == {"disturbance_noise", "measurement_noise_q", "measurement_noise_V"}
    for key, signal in short.items():
        assert signal.shape == (1001, 3)
        np.testing.assert_array_equal(signal, long[key][:1001])
    louder = load_scenario("noisy", overrides=["sim.duration=1", "noise.V_std=[0.1,0.1,0.1]"])
    changed = louder.signals()
    np.testing.assert_array_equal(changed["measurement_noise_q"], short["measurement_noise_q"])
    np.testing.assert_array_equal(changed["disturbance_noise"], short["disturbance_noise"])
    np.testing.assert_allclose(changed["measurement_noise_V"], 5 * short["measurement_noise_V"])
