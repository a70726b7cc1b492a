"""Seeded random signals of a scenario: band-limited disturbance and measurement noise.

The native core generates every random signal of a run while its loop runs
(nothing is tabulated), from a counter-based generator keyed by
``(sim.seed, signal, axis, period)``, in plain IEEE arithmetic and the
portable ``libm``. So

* the same seed gives the same signals, bit for bit, on every machine and
  every build of the core (a Cortex-M4F's included);
* each signal and axis has a stream of its own: changing one (say, the
  measurement noise on V) leaves the others unchanged;
* a shorter run sees the beginning of the same signals as a longer one.

The signals:

``disturbance``
    Band-limited Gaussian noise added to the disturbance d(t): white
    standard-normal samples at the controller period ``dt`` through a
    fourth-order Butterworth low-pass filter with its cut-off at
    ``noise_bandwidth`` Hz (the bilinear transform with the cut-off
    pre-warped: 3 dB down at exactly ``noise_bandwidth``), scaled so
    that its stationary standard deviation is ``noise_std`` per axis. The
    filter starts from a state drawn from its stationary distribution, so
    the noise is stationary from t = 0. The core interpolates the samples
    linearly in time.
``measurement q`` and ``measurement V``
    White Gaussian noise of standard deviation ``q_std`` / ``V_std`` per
    axis, one sample per controller period, added to what the controller
    reads (the logged state stays the true one).

This module hands the same signals to Python, as arrays, for loops that run
in Python (the MuJoCo plant) and for inspection.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _native

__all__ = ["filter_gain", "signals"]

FloatArray = NDArray[np.float64]


def signals(config: Mapping[str, Any]) -> dict[str, FloatArray]:
    """The noise signals of a configuration, as the core's loop adds them.

    Parameters
    ----------
    config : Mapping
        A configuration of the core (``Scenario.to_config()``).

    Returns
    -------
    dict of str to ndarray
        Only the signals the configuration has, each of shape
        (n_steps + 1, 3), row k at t = k dt: ``"disturbance_noise"``
        (m/s^2, m/s^2, rad/s^2), ``"measurement_noise_q"`` (m, m, rad) and
        ``"measurement_noise_V"`` (m/s, m/s, rad/s).

    Raises
    ------
    omnictrl.ConfigError
        If the core refuses the configuration.
    ImportError
        If the native core is not built.
    """
    out = _native.call("noise_signals", dict(config))
    return {str(k): np.asarray(v, dtype=np.float64) for k, v in out.items()}


def filter_gain(bandwidth: float, dt: float) -> float:
    """Stationary standard deviation of the disturbance filter's output for unit white input.

    Parameters
    ----------
    bandwidth : float
        Cut-off frequency, Hz.
    dt : float
        Sample period (the controller period), s.

    Returns
    -------
    float
        The gain the core scales the noise by.

    Raises
    ------
    omnictrl.ConfigError
        ``disturbance.noise_bandwidth`` outside ``[1e-5 / dt, 1 / (2 dt))``
        (the range the core designs the filter for), or ``sim.dt`` not > 0.
    ImportError
        If the native core is not built.
    """
    return float(_native.call("noise_filter_gain", float(bandwidth), float(dt)))
