"""Type stubs of the native core (``omnictrl._core``, built from crates/omnictrl-py)."""

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

class ConfigError(ValueError):
    """A configuration the core refuses; ``args == (message, field)``."""

def validate(config: Mapping[str, Any]) -> None:
    """Build plant and controller and check the initial state; raise ConfigError."""

def columns(wheels: int = 3) -> list[str]:
    """Column names of a simulation log of a robot of ``wheels`` wheels, in order (SI units).

    The three-wheeled robot's 66 columns (``..., unmet_x, unmet_y,
    unmet_theta`` last), then ``tau_cmd_4..N``, ``tau_4..N``, ``sat_4..N``.
    """

def robot_model(config: Mapping[str, Any], section: str = "plant") -> dict[str, Any]:
    """The model the core derives for a config's ``robot`` and its ``plant`` (or ``model``).

    Returns ``{"wheels": [{"position": [x, y] (m), "direction": [dx, dy]
    (unit), "radius": r (m), "roller_angle": gamma (rad)}, ...], "n_wheels":
    N, "preset": name or None, "B": ndarray (3, N), "B_inv": ndarray (N, 3)
    (right inverse), "A": ndarray (3, 3) (damping, 1/s), "K": ndarray (3, 3)
    (Coriolis coupling), "J": ndarray (N, 3) (wheel speeds = J V), "M": ndarray
    (3, 3) (mass matrix diag(m, m, Iv) + Iw J^T J)}``. Raises
    ConfigError naming the field for a layout the core refuses.
    """

def simulate(
    config: Mapping[str, Any],
) -> tuple[npt.NDArray[np.float64], list[str], dict[str, Any]]:
    """Run the sampled-data closed loop.

    Returns
    -------
    data : ndarray, shape (n_steps + 1, len(columns()))
        Row k: the plant state at t_k = k dt, the controller's terms at t_k and
        the torque applied over [t_k, t_k + dt).
    columns : list of str
    info : dict
        ``n_steps``, ``dt``, the plant coefficients ``a1 a2 a3 b1 b2``, ``B``,
        ``B_model``, ``first_violation_t`` and ``first_invalid_t`` (nan if none).
    """

def simulate_metrics(config: Mapping[str, Any], rms_window: float = 10.0) -> dict[str, Any]:
    """Run the closed loop without a log; return its metrics.

    The dictionary ``omnictrl.analysis.metrics.compute`` returns for the
    logged run (same keys and types), streamed in the core row by row, for
    a robot of any wheel count: the per-wheel lists (``tau_max_abs``,
    ``tau_min_observed``, ``tau_max_observed``, ``sat_fraction_wheel``) hold
    one value per wheel of the robot, and ``control_energy``, ``chattering``,
    ``tau_peak`` and ``sat_fraction`` cover every wheel.
    """

def simulate_metrics_envelope(
    config: Mapping[str, Any],
    t_grid: npt.NDArray[np.float64],
    rms_window: float = 10.0,
) -> tuple[dict[str, Any], npt.NDArray[np.float64]]:
    """``simulate_metrics`` and ``|q - q_r|`` at the times ``t_grid``.

    Returns
    -------
    metrics : dict
    envelope : ndarray, shape (len(t_grid), 3)
        ``numpy.interp(t_grid, t, |q_i - q_r,i|)`` of the logged rows, per axis.
    """

def simulate_batch(
    configs: Sequence[Mapping[str, Any]],
    rms_window: float = 10.0,
    t_grid: npt.NDArray[np.float64] | None = None,
    isa: str = "auto",
) -> tuple[list[dict[str, Any]], npt.NDArray[np.float64] | None, int]:
    """Many runs without their logs; runs that can share SIMD lanes go in lockstep.

    The lanes take runs of the paper's law in f64 on the paper's
    three-wheeled robot, with any ``[faults]`` (the runs of one batch share
    the faults' schedule and differ by ``sim.seed``: a fault study's cell);
    every other run (another law or robot) goes alone through the scalar
    simulator, with the same figures.

    Returns
    -------
    metrics : list of dict
        ``simulate_metrics`` of each config.
    envelope : ndarray, shape (len(configs), len(t_grid), 3), or None
        ``|q - q_r|`` at ``t_grid`` per config and axis.
    width : int
        The widest lane vector used (1 when every run went alone).
    """

def simulate_batch_overrides(
    config: Mapping[str, Any],
    runs: int,
    overrides: Sequence[tuple[Sequence[str], npt.NDArray[Any]]],
    rms_window: float = 10.0,
    t_grid: npt.NDArray[np.float64] | None = None,
    isa: str = "auto",
) -> tuple[
    list[dict[str, Any] | None], npt.NDArray[np.float64] | None, int, list[ConfigError | None]
]:
    """``runs`` runs of one config with a few values set per run, without their logs.

    ``overrides`` holds ``(path, values)``: the keys of a value in
    ``config`` (``["plant", "m"]``) and its value in each run, shape
    ``(runs,)`` of float64 or uint64, or ``(runs, k)`` of float64 (a list).
    Each run is built and checked by the core as ``simulate_batch`` builds
    a config, and run as it runs them.

    Returns
    -------
    metrics : list of dict or None
        ``simulate_metrics`` of each run; ``None`` for a run the core refused.
    envelope : ndarray, shape (runs, len(t_grid), 3), or None
        ``|q - q_r|`` at ``t_grid`` per run and axis (NaN for a refused run).
    width : int
        The widest lane vector used.
    refused : list of ConfigError or None
        Why the core refused each run (``None``: it ran).
    """

def simulate_batch_trace(
    configs: Sequence[Mapping[str, Any]], isa: str = "auto"
) -> tuple[npt.NDArray[np.float64], int]:
    """Pose and applied torque of every row of runs of the paper's law on the lanes.

    Every config must run the paper's law in f64 on the paper's
    three-wheeled robot (any ``[faults]``).

    Returns
    -------
    trace : ndarray, shape (len(configs), n_steps + 1, 6)
        ``[x, y, theta, tau_1, tau_2, tau_3]`` per row.
    width : int
        The widest lane vector used.
    """

class ControllerState:
    """The controller's evolving state (auxiliary system, differentiator, weights)."""

    @property
    def beta(self) -> tuple[list[float], list[float]]: ...
    @property
    def xi(self) -> tuple[list[float], list[float]]: ...

class Controller:
    """The controller a config selects (``controller.law``), f64, for a user's own loop."""

    def __init__(self, config: Mapping[str, Any]) -> None: ...
    @property
    def wheels(self) -> int:
        """The robot's number of wheels (the length of ``tau``, ``tau_cmd``, ``saturated``)."""
    @property
    def law(self) -> str:
        """``"blf-dsc"``, ``"computed-torque"``, ``"sliding-mode"`` or ``"cascade-pi"``."""
    def init_state(
        self,
        q: Sequence[float],
        v: Sequence[float],
        qr: Sequence[float],
        qr_dot: Sequence[float],
        beta1: Sequence[float] | None = None,
        beta2: Sequence[float] | None = None,
    ) -> ControllerState: ...
    def step(
        self,
        state: ControllerState,
        t: float,
        q: Sequence[float],
        v: Sequence[float],
        qr: Sequence[float],
        qr_dot: Sequence[float],
        dt: float,
        qr_ddot: Sequence[float] | None = None,
    ) -> dict[str, Any]:
        """One period: ``tau_cmd``, ``tau`` (within the limits, one per wheel), the
        demand the wheels did not deliver ``unmet`` (3,) and the report's terms."""

# --------------------------------------------------------------------------
# The model's maths, exactly as the core computes it. Each function takes the
# config sections the functions above accept (a ``plant``/``model`` section,
# or a whole config dict); vectors are over the axes (x, y, theta), SI units.
# --------------------------------------------------------------------------

def input_matrix(plant: Mapping[str, float]) -> dict[str, Any]:
    """The input matrix B of (5) for a plant section (keys m, L, r, Iv, Iw, c, n).

    Returns ``{"B": ndarray (3, 3), "B_inv": ndarray (3, 3) or None,
    "invertible": bool, "det": float}``; ``invertible`` is the core's own test
    (the one that makes ``validate`` refuse a singular model). Raises
    ConfigError (field ``plant.m`` ...) for a non-positive parameter.
    """

def model_coefficients(plant: Mapping[str, float]) -> dict[str, float]:
    """The coefficients ``a1, a2, a3`` (1/s, -, 1/s) and ``b1, b2`` of (5)."""

def drift(plant: Mapping[str, float], V: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``A1 V + F(V)`` of (5) for body velocities V, shape (3,) or (n, 3) (same shape out)."""

def barrier_terms(
    e: npt.ArrayLike, b: npt.ArrayLike, clip: float | None = None
) -> dict[str, npt.NDArray[Any]]:
    """Barrier terms element-wise, ``b`` broadcast to the shape of ``e``.

    Returns ``h`` (18), ``lambda`` (16), ``cos2`` (cos^2(pi e^2 / (2 b^2))),
    ``margin`` (b - |e|) and ``clipped`` (bool); with ``clip`` the first three
    are taken at ``e`` clipped to ``(1 - clip) b``, as the controller does.
    """

def nominal_bounds(config: Mapping[str, Any], t: npt.ArrayLike) -> dict[str, npt.NDArray[Any]]:
    """The nominal bounds the config's controller moves its set along (docs/funnels.md).

    ``t``: 1-D times, s. Returns ``b1``, ``db1``, ``b2``, ``db2`` (upper sides
    and their rates, shape (n, 3)) and ``lower1``, ``lower2`` (the lower sides'
    ratios to the upper, shape (3,)).
    """
    ...

def virtual_control(
    config: Mapping[str, Any],
    q: npt.ArrayLike,
    q_r: npt.ArrayLike,
    q_r_dot: npt.ArrayLike,
    beta1: npt.ArrayLike | None = None,
) -> dict[str, npt.NDArray[Any]]:
    """The virtual control (18) of the paper's controller a config builds.

    ``q``, ``q_r``, ``q_r_dot``, ``beta1`` (zero if None): shape (3,) or
    (n, 3) (a (3,) one is used for every row). Returns ``alpha`` (body frame),
    ``e1`` (11), ``h1`` (h(e1, b1)), ``lambda1`` (16), ``world`` (the bracket
    of (18) in the world frame) shaped like ``q``, and ``clipped`` (bool).
    """

def plant_step(
    plant: Mapping[str, float],
    q: npt.ArrayLike,
    v: npt.ArrayLike,
    tau: npt.ArrayLike,
    h: float,
    d: npt.ArrayLike | None = None,
    n: int = 1,
    t: float = 0.0,
    disturbance: Mapping[str, Any] | None = None,
    robot: Mapping[str, Any] | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``n`` RK4 steps of length ``h`` (s) of the core's plant with ``tau`` (N m) held.

    The disturbance is ``d`` held (zero if None) or, when ``disturbance`` (a
    config with a ``disturbance`` section) is given, that disturbance at the
    stage times from ``t``. ``robot`` (a config with ``robot`` and, for a
    failing wheel, ``faults`` sections) gives the wheels (default the
    paper's); ``tau`` has one torque per wheel, a failing wheel's share
    applied from its start (at ``t``). Returns ``(q, V)`` at ``t + n h``,
    shape (3,) each.
    """

def eval_reference(
    config: Mapping[str, Any], t: npt.ArrayLike
) -> dict[str, npt.NDArray[np.float64]]:
    """The config's reference at times ``t``: ``{"q", "dq", "ddq"}`` = q_r, q_r', q_r''.

    Shape (n, 3) for a 1-D ``t``, (3,) for a number.
    """

def defaults() -> dict[str, Any]:
    """The core's defaults (the paper's scenario) as a config dict in the layout above."""
