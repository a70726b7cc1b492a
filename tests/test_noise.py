"""The core's noise, as statistics: what the signals promise, measured on them.

The bits of the noise are the core's own (its generator and filter, in
plain IEEE arithmetic); its Rust tests pin them. Here the promises are
checked the way a user would check them, on an hour of samples: the
standard deviation, the cut-off of the band-limited noise, independent
streams, prefixes and seeds. The spectral estimate uses scipy's Welch
method as a measuring instrument only: nothing here compares its bits.
"""

from __future__ import annotations

import numpy as np
import omnictrl
import pytest
from omnictrl import load_scenario
from scipy.signal import welch

#: One simulated hour at the paper's 1 ms period.
HOUR = ["sim.duration=3600"]
NOISE = [
    "disturbance.noise_std=[0.2, 0.1, 0.05]",
    "disturbance.noise_bandwidth=2.0",
    "noise.q_std=[0.005, 0.001, 0.01]",
    "noise.V_std=[0.02, 0.03, 0.0]",
]


@pytest.fixture(scope="module")
def hour() -> dict[str, np.ndarray]:
    return load_scenario("paper", overrides=[*HOUR, *NOISE]).signals()


def test_the_standard_deviation_over_an_hour_is_noise_std(hour: dict[str, np.ndarray]) -> None:
    d = hour["disturbance_noise"]
    assert d.shape == (3_600_001, 3)
    np.testing.assert_allclose(d.std(axis=0), [0.2, 0.1, 0.05], rtol=0.02)
    # about 2 x 2 Hz x 3600 s = 14 400 independent samples: the mean's
    # standard error is 0.8 % of std
    assert np.all(np.abs(d.mean(axis=0)) < 0.03 * np.array([0.2, 0.1, 0.05]))
    q_std = hour["measurement_noise_q"].std(axis=0)
    np.testing.assert_allclose(q_std, [0.005, 0.001, 0.01], rtol=0.02)
    v = hour["measurement_noise_V"]
    np.testing.assert_allclose(v[:, :2].std(axis=0), [0.02, 0.03], rtol=0.02)
    assert np.all(v[:, 2] == 0.0)  # an axis of zero std is exactly zero


def test_the_minus_3_db_point_is_the_cut_off(hour: dict[str, np.ndarray]) -> None:
    fs = 1000.0
    for axis in range(3):
        f, psd = welch(hour["disturbance_noise"][:, axis], fs=fs, nperseg=2**15)
        plateau = np.mean(psd[(f > 0.05) & (f < 0.5)])  # the pass band, well below 2 Hz
        above = np.nonzero(psd < 0.5 * plateau)[0]
        first = above[above > 0][0]
        # interpolate where the PSD crosses half the plateau
        f0, f1, p0, p1 = f[first - 1], f[first], psd[first - 1], psd[first]
        crossing = f0 + (0.5 * plateau - p0) * (f1 - f0) / (p1 - p0)
        assert crossing == pytest.approx(2.0, rel=0.05), f"axis {axis}: {crossing} Hz"
        # and the stop band falls as a fourth-order filter: 8 decades of power per decade
        # of frequency, far above the cut-off; 20 Hz is 80 dB down
        assert np.mean(psd[(f > 19.0) & (f < 21.0)]) < 1e-6 * plateau


def test_the_streams_are_independent(hour: dict[str, np.ndarray]) -> None:
    streams = np.hstack(
        [
            hour["disturbance_noise"],
            hour["measurement_noise_q"],
            hour["measurement_noise_V"][:, :2],
        ]
    )
    corr = np.corrcoef(streams, rowvar=False)
    off = corr[~np.eye(corr.shape[0], dtype=bool)]
    # 3.6 million samples: white streams correlate at 1/sqrt(n) = 5e-4; the
    # band-limited ones have some 1e4 independent samples in an hour.
    assert np.max(np.abs(off)) < 0.05
    white = np.hstack([hour["measurement_noise_q"], hour["measurement_noise_V"][:, :2]])
    assert np.max(np.abs(np.corrcoef(white, rowvar=False) - np.eye(5))) < 3e-3
    # white in time: no correlation from one period to the next
    q = hour["measurement_noise_q"][:, 0]
    assert abs(np.corrcoef(q[1:], q[:-1])[0, 1]) < 3e-3


def test_a_shorter_run_is_the_prefix_and_a_new_seed_changes_everything() -> None:
    short = load_scenario("paper", overrides=["sim.duration=2", *NOISE]).signals()
    long = load_scenario("paper", overrides=["sim.duration=5", *NOISE]).signals()
    other = load_scenario("paper", overrides=["sim.duration=2", "sim.seed=2", *NOISE]).signals()
    for key, signal in short.items():
        np.testing.assert_array_equal(signal, long[key][: signal.shape[0]])
        live = signal != 0.0
        assert np.all(signal[live] != other[key][live]), key


def test_the_loop_adds_exactly_these_signals() -> None:
    s = load_scenario("noisy", overrides=["sim.duration=2"])
    run = omnictrl.simulate(s)
    sig = s.signals()
    quiet = load_scenario(
        "noisy",
        overrides=["sim.duration=2", "disturbance.noise_std=[0,0,0]"],
    )
    base = omnictrl.simulate(quiet).vec("d")
    # row k logs d(t_k): the sinusoids plus the noise's sample k (carried over
    # from the end of the previous period, where the interpolation weight is 1
    # to rounding)
    np.testing.assert_allclose(run.vec("d") - base, sig["disturbance_noise"], atol=1e-15)
    # the controller read the true pose plus the measurement noise: its error
    # e1 = q_read - q_r (beta1 stays 0 here: the torques never saturate)
    assert np.all(run.vec("beta1") == 0.0)
    e1 = run.vec("e1") - (run.vec("q") - run.vec("q_ref"))
    np.testing.assert_allclose(e1, sig["measurement_noise_q"], atol=1e-15)


def test_the_noise_is_given_to_the_core_by_its_parameters() -> None:
    config = load_scenario("noisy").to_config()
    assert config["disturbance"]["noise"] == {"std": [0.2, 0.2, 0.2], "bandwidth": 2.0, "seed": 1}
    assert config["measurement_noise"] == {
        "q_std": [0.005, 0.005, 0.005],
        "V_std": [0.02, 0.02, 0.02],
        "seed": 1,
    }


def test_a_study_ships_the_noise_by_its_parameters() -> None:
    # The 60 s `noisy` is a few kilobytes to send to a worker, not 60 001
    # rows of each of its 9 signals (4.3 MB).
    import pickle

    config = load_scenario("noisy").to_config()
    assert len(pickle.dumps(config)) < 20_000
