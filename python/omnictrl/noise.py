"""Seeded random signals of a scenario: band-limited disturbance and measurement noise.

Every random element of a run comes from ``numpy.random.default_rng`` fed by
a child of ``numpy.random.SeedSequence(sim.seed)`` (:func:`streams`), one
independent stream per signal, so that

* the same seed gives the same signals, bit for bit, on every machine;
* changing one signal (say, the measurement noise on V) leaves the others
  unchanged;
* a shorter run sees the beginning of the same signals as a longer one
  (the signals are causal and drawn sample by sample).

The signals:

``disturbance``
    Band-limited Gaussian noise added to the disturbance d(t): white
    standard-normal samples at the controller period ``dt``, low-pass
    filtered by a Butterworth filter of order :data:`FILTER_ORDER` with its
    cut-off at ``noise_bandwidth`` Hz (``scipy.signal.butter``, applied
    causally by ``scipy.signal.sosfilt`` after a warm-up of
    :func:`warmup_samples` discarded samples, so the signal is stationary
    from t = 0), then scaled so that its stationary standard deviation is
    ``noise_std`` per axis. The core interpolates the samples linearly in time.
``measurement q`` and ``measurement V``
    White Gaussian noise of standard deviation ``q_std`` / ``V_std`` per
    axis, one sample per controller period, added to what the controller
    reads (the logged state stays the true one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FILTER_ORDER",
    "MAX_WARMUP",
    "Streams",
    "band_limited",
    "filter_gain",
    "streams",
    "warmup_samples",
    "white",
]

FloatArray = NDArray[np.float64]

#: Order of the Butterworth low-pass filter of the disturbance noise.
FILTER_ORDER: int = 4
#: Filter settling time of the warm-up, in periods of the cut-off frequency.
WARMUP_PERIODS: float = 10.0
#: Largest number of warm-up samples drawn before the first kept sample.
MAX_WARMUP: int = 1_000_000


class Streams(NamedTuple):
    """The independent random generators of one run.

    Attributes
    ----------
    disturbance : numpy.random.Generator
        For the band-limited disturbance noise.
    measurement_q : numpy.random.Generator
        For the measurement noise on the pose q.
    measurement_V : numpy.random.Generator
        For the measurement noise on the body velocity V.
    """

    disturbance: np.random.Generator
    measurement_q: np.random.Generator
    measurement_V: np.random.Generator


def streams(seed: int) -> Streams:
    """The random generators of a run, derived from its seed.

    Parameters
    ----------
    seed : int
        ``sim.seed``, 0..2**64-1.

    Returns
    -------
    Streams
        ``default_rng`` generators of ``SeedSequence(seed).spawn(3)``, in the
        order (disturbance, measurement q, measurement V).
    """
    children = np.random.SeedSequence(seed).spawn(3)
    return Streams(*(np.random.default_rng(child) for child in children))


def white(rng: np.random.Generator, *, n: int, std: Sequence[float]) -> FloatArray:
    """White Gaussian noise, one row per sample.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the samples (advanced by ``3 n`` normal draws).
    n : int
        Number of samples (rows).
    std : sequence of 3 float
        Standard deviation per axis (in the unit of the signal), >= 0.

    Returns
    -------
    ndarray, shape (n, 3)
        ``std * N(0, 1)`` samples; an axis with ``std = 0`` is exactly zero.
    """
    scale = np.asarray(std, dtype=np.float64)
    samples: FloatArray = rng.standard_normal((n, 3)) * scale
    return samples


def _butterworth(bandwidth: float, dt: float) -> FloatArray:
    from scipy.signal import butter

    sos: FloatArray = butter(FILTER_ORDER, bandwidth, btype="low", output="sos", fs=1.0 / dt)
    return sos


def warmup_samples(bandwidth: float, dt: float) -> int:
    """Number of filtered samples discarded before the first kept one.

    Parameters
    ----------
    bandwidth : float
        Cut-off frequency, Hz.
    dt : float
        Sample period, s.

    Returns
    -------
    int
        ``ceil(WARMUP_PERIODS / (bandwidth dt))``, at most :data:`MAX_WARMUP`
        (also when ``bandwidth dt`` is so small that the quotient overflows
        or the product is zero).
    """
    periods = bandwidth * dt
    if not periods * MAX_WARMUP > WARMUP_PERIODS:
        return MAX_WARMUP
    return min(math.ceil(WARMUP_PERIODS / periods), MAX_WARMUP)


def filter_gain(bandwidth: float, dt: float) -> float:
    """Stationary standard deviation of the filter's output for unit white input.

    Parameters
    ----------
    bandwidth : float
        Cut-off frequency, Hz, ``0 < bandwidth < 1 / (2 dt)``.
    dt : float
        Sample period, s.

    Returns
    -------
    float
        ``sqrt(sum h_k^2)`` over the filter's impulse response ``h`` (truncated
        after the warm-up length, where it has decayed).
    """
    from scipy.signal import sosfilt

    sos = _butterworth(bandwidth, dt)
    impulse = np.zeros(warmup_samples(bandwidth, dt) + 1)
    impulse[0] = 1.0
    h = sosfilt(sos, impulse)
    return float(np.sqrt(np.dot(h, h)))


def band_limited(
    rng: np.random.Generator,
    *,
    n: int,
    dt: float,
    std: Sequence[float],
    bandwidth: float,
) -> FloatArray:
    """Band-limited Gaussian noise sampled at the period ``dt``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the white samples.
    n : int
        Number of samples kept (rows); sample k belongs to t = k dt.
    dt : float
        Sample period, s.
    std : sequence of 3 float
        Stationary standard deviation per axis, >= 0.
    bandwidth : float
        Cut-off frequency of the low-pass filter, Hz, ``0 < bandwidth < 1 / (2 dt)``.

    Returns
    -------
    ndarray, shape (n, 3)
        The noise; an axis with ``std = 0`` is exactly zero. The first rows
        of a longer record equal a shorter one drawn from the same seed.
    """
    from scipy.signal import sosfilt

    warm = warmup_samples(bandwidth, dt)
    raw = rng.standard_normal((warm + n, 3))
    filtered = sosfilt(_butterworth(bandwidth, dt), raw, axis=0)[warm:]
    scale = np.asarray(std, dtype=np.float64) / filter_gain(bandwidth, dt)
    out: FloatArray = np.ascontiguousarray(filtered * scale)
    return out
