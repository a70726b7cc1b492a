"""Running a scenario: :func:`simulate` and its :class:`SimResult`."""

from __future__ import annotations

import difflib
import functools
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._native import convert_error, core_error_type, load_core
from ..analysis.integrals import DEFAULT_RMS_WINDOW
from ..scenario import Scenario, load_scenario
from ..scenario.faults import check_rigid_body
from ..scenario.io import locate

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["SimResult", "metrics_in_core", "metrics_in_lanes", "run_in_core", "simulate"]

_AXES = ("x", "y", "theta")
_WHEELS = ("1", "2", "3")

#: Vector names that are not ``prefix_x``, ``prefix_y``, ``prefix_theta``.
VECTOR_ALIASES: dict[str, tuple[str, str, str]] = {
    "q": ("x", "y", "theta"),
    "V": ("vx", "vy", "omega"),
    "q_ref": ("x_ref", "y_ref", "theta_ref"),
    "dq_ref": ("dx_ref", "dy_ref", "dtheta_ref"),
    "d": ("d_x", "d_y", "d_theta"),
}


@dataclass(frozen=True, eq=False)
class SimResult:
    """The trajectory of one simulation run.

    Attributes
    ----------
    data : ndarray, shape (n_rows, n_cols), float64
        One row per controller period, ``n_rows = n_steps + 1``; row k is
        ``t_k = k * dt``. Read-only.
    columns : tuple of str, length n_cols
        Column names (SI units), see ``omnictrl._core.columns()``.
    params : dict
        The configuration the core ran (``Scenario.to_config()``; the noise
        by the parameters the core generates it from).
    name : str
        Scenario name.
    info : dict
        Run information from the core: ``n_steps``, ``dt``, the model
        coefficients ``a1``..``b2`` and ``B``, ``first_violation_t`` and
        ``first_invalid_t`` (NaN when none).
    scenario : Scenario or None
        The scenario that was run, when known.

    Examples
    --------
    >>> result = simulate("paper", overrides=["sim.duration=2"])  # doctest: +SKIP
    >>> result["e1_x"].shape, result.vec("e1").shape  # doctest: +SKIP
    ((2001,), (2001, 3))
    """

    data: NDArray[np.float64]
    columns: tuple[str, ...]
    params: dict[str, Any]
    name: str
    info: dict[str, Any]
    scenario: Scenario | None = field(default=None, repr=False)
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        data = np.asarray(self.data, dtype=np.float64)
        columns = tuple(str(c) for c in self.columns)
        if data.ndim != 2 or data.shape[1] != len(columns):
            raise ValueError(f"data of shape {data.shape} does not match {len(columns)} columns")
        index = {name: i for i, name in enumerate(columns)}
        if len(index) != len(columns):
            raise ValueError("duplicate column names")
        view = data.view()
        view.flags.writeable = False
        object.__setattr__(self, "data", view)
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "_index", index)

    # -- access -------------------------------------------------------------

    def __getitem__(self, column: str) -> NDArray[np.float64]:
        """One column, as a read-only view of shape (n_rows,).

        Parameters
        ----------
        column : str
            Column name, e.g. ``"e1_x"``.

        Returns
        -------
        ndarray, shape (n_rows,)

        Raises
        ------
        KeyError
            If there is no such column (the nearest names are suggested).
        """
        try:
            i = self._index[column]
        except KeyError:
            near = difflib.get_close_matches(column, self.columns, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise KeyError(f"no column {column!r}{hint}") from None
        return self.data[:, i]

    def __contains__(self, column: object) -> bool:
        return column in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def vec(self, prefix: str) -> NDArray[np.float64]:
        """The three columns of a vector quantity, shape (n_rows, 3).

        Parameters
        ----------
        prefix : str
            ``"e1"`` gives ``e1_x, e1_y, e1_theta``; ``"tau"`` gives
            ``tau_1, tau_2, tau_3`` (per-wheel quantities). Aliases: ``"q"``
            (x, y, theta), ``"V"`` (vx, vy, omega), ``"q_ref"``, ``"dq_ref"``,
            ``"d"``.

        Returns
        -------
        ndarray, shape (n_rows, 3)
            A read-only view where the columns are adjacent, else a copy.

        Raises
        ------
        KeyError
            If the vector does not exist.
        """
        names: tuple[str, ...] | None = VECTOR_ALIASES.get(prefix)
        if names is None:
            for suffixes in (_AXES, _WHEELS):
                candidate = tuple(f"{prefix}_{s}" for s in suffixes)
                if all(c in self._index for c in candidate):
                    names = candidate
                    break
        if names is None or not all(c in self._index for c in names):
            raise KeyError(
                f"no vector {prefix!r} (no columns {prefix}_x/_y/_theta or {prefix}_1/_2/_3)"
            )
        idx = [self._index[c] for c in names]
        if idx[1] == idx[0] + 1 and idx[2] == idx[0] + 2:
            return self.data[:, idx[0] : idx[0] + 3]
        return self.data[:, idx]

    @property
    def t(self) -> NDArray[np.float64]:
        """Time of each row, s, shape (n_rows,)."""
        return self["t"]

    @property
    def n_rows(self) -> int:
        """Number of rows, ``n_steps + 1``."""
        return len(self)

    @property
    def dt(self) -> float:
        """Controller period, s."""
        if "dt" in self.info:
            return float(self.info["dt"])
        return float(self.params["sim"]["dt"])

    def to_pandas(self) -> pd.DataFrame:
        """The trajectory as a DataFrame (one column per name, a copy).

        Returns
        -------
        pandas.DataFrame, shape (n_rows, n_cols)
        """
        import pandas as pd

        # Fortran order is pandas' own layout (a column per block row): one
        # transposing copy instead of a strided one per column.
        block = np.asfortranarray(self.data)
        frame: pd.DataFrame = pd.DataFrame(block, columns=list(self.columns), copy=False)
        return frame

    # -- analysis -------------------------------------------------------------

    def metrics(self) -> dict[str, Any]:
        """Tracking, constraint and saturation metrics of the run.

        Returns
        -------
        dict
            See ``omnictrl.metrics.compute``.
        """
        from ..analysis import metrics

        values: dict[str, Any] = metrics.compute(self)
        return values

    def _plot(self, function: str, **kwargs: Any) -> Figure:
        from ..output import figures as plots

        figure: Figure = getattr(plots, function)(self, **kwargs)
        return figure

    def plot_path(self, **kwargs: Any) -> Figure:
        """Path in the plane, robot against reference (paper fig. 2)."""
        return self._plot("plot_path", **kwargs)

    def plot_pose(self, **kwargs: Any) -> Figure:
        """Pose q against the reference q_r (paper fig. 3)."""
        return self._plot("plot_pose", **kwargs)

    def plot_velocity(self, **kwargs: Any) -> Figure:
        """Body velocity V against V_r = S^T q_r' (paper fig. 4)."""
        return self._plot("plot_velocity", **kwargs)

    def plot_errors(self, **kwargs: Any) -> Figure:
        """Tracking errors with the bounds b1, b2 (paper fig. 5)."""
        return self._plot("plot_errors", **kwargs)

    def plot_surface(self, **kwargs: Any) -> Figure:
        """Dynamic-surface output xi1' against alpha' (paper fig. 6)."""
        return self._plot("plot_surface", **kwargs)

    def plot_torque(self, **kwargs: Any) -> Figure:
        """Saturated wheel torques sat(tau) (paper fig. 7)."""
        return self._plot("plot_torque", **kwargs)

    def save_figures(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the six figures as PNG files.

        Parameters
        ----------
        out_dir : str or Path
            Existing directory to write into.

        Returns
        -------
        dict of str to Path
            Figure key -> file written.
        """
        from ..output import figures as plots

        written: dict[str, Path] = plots.save_all(self, Path(out_dir))
        return written


def simulate(
    scenario: Scenario | str | Path,
    *,
    overrides: Sequence[str] | None = (),
) -> SimResult:
    """Run a scenario in the native core.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A loaded scenario, a built-in scenario name (``"paper"``) or the
        path of a TOML file.
    overrides : sequence of str, optional
        ``section.key=value`` overrides, e.g. ``["sim.duration=2"]``.

    Returns
    -------
    SimResult
        The trajectory, ``round(duration / dt) + 1`` rows. Running the same
        scenario again gives the same data, bit for bit (the noise signals are
        generated from ``sim.seed``).

    Raises
    ------
    ConfigError
        If the scenario or an override is invalid (checked before running).
    ImportError
        If the native core ``omnictrl._core`` is not built.
    """
    overrides = list(overrides or ())
    if isinstance(scenario, Scenario):
        resolved = scenario.with_overrides(overrides) if overrides else scenario.validate()
    elif overrides or not isinstance(scenario, str):
        resolved = load_scenario(scenario, overrides=overrides)
    else:
        text, source, name, base_dir = locate(scenario)
        resolved = (
            _builtin(text, source, name)
            if base_dir is None
            else Scenario.from_toml(text, name=name, source=source, base_dir=base_dir)
        )
    return run_in_core(resolved)[0]


@functools.lru_cache(maxsize=16)
def _builtin(text: str, source: str, name: str) -> Scenario:
    """A built-in scenario without overrides, validated once per text.

    Scenarios are immutable, so a built-in name given again
    (``simulate("paper")`` in a loop) reuses its validated scenario instead
    of parsing and checking the same text again (about a millisecond). The
    text is part of the key: an edited file is loaded afresh. (Built-in
    scenarios name no files; a scenario file's may change, so files are
    loaded every time.)
    """
    return Scenario.from_toml(text, name=name, source=source)


def _require_core() -> Any:
    """The native core, or ``ImportError`` saying how to build it."""
    core = load_core()
    if core is None:
        raise ImportError(
            "the native core omnictrl._core is not available; build the package"
            " (e.g. `maturin develop --release`) first"
        )
    return core


def run_in_core(scenario: Scenario, *, repeat: int = 1) -> tuple[SimResult, float]:
    """Simulate a validated scenario in the native core, timing the core's call.

    The one place that turns a scenario into a core run and its result;
    :func:`simulate` and the experiment engine both call it.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    repeat : int, optional
        Number of core calls (>= 1); the result is the last one's (they are
        identical, bit for bit).

    Returns
    -------
    result : SimResult
        The trajectory.
    wall_s : float
        Wall time of the fastest core call, s (the simulation with its log,
        without generating the noise signals or converting the result).

    Raises
    ------
    ConfigError
        If the core refuses the configuration.
    ImportError
        If the native core ``omnictrl._core`` is not built.
    """
    core = _require_core()
    check_rigid_body(scenario.faults)  # no floor to slip on
    config = scenario.to_config()
    best = math.inf
    out: Any = None
    try:
        for _ in range(max(repeat, 1)):
            start = time.perf_counter()
            out = core.simulate(config)
            best = min(best, time.perf_counter() - start)
    except core_error_type(core) as exc:
        raise convert_error(exc) from None
    data, columns, info = out
    result = SimResult(
        data=np.asarray(data, dtype=np.float64),
        columns=tuple(columns),
        params=scenario.parameters(),
        name=scenario.name,
        info=dict(info),
        scenario=scenario,
    )
    return result, best


def metrics_in_core(
    scenario: Scenario,
    *,
    repeat: int = 1,
    rms_window: float = DEFAULT_RMS_WINDOW,
    t_grid: NDArray[np.float64] | None = None,
) -> tuple[dict[str, Any], NDArray[np.float64] | None, float]:
    """Run a validated scenario in the native core without a log: its metrics only.

    The core streams each row into its metrics accumulator instead of a log;
    the metrics equal :func:`omnictrl.analysis.metrics.compute` of the logged
    run of :func:`run_in_core` (to rounding, about 1e-15 relative).

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    repeat : int, optional
        Number of core calls (>= 1); the result is the last one's.
    rms_window : float, optional
        Trailing window of ``rms_error_last``, s (> 0).
    t_grid : ndarray, shape (m,), optional
        Finite, non-decreasing times, s, at which to sample ``|q - q_r|``
        (as ``numpy.interp`` does from the logged rows).

    Returns
    -------
    metrics : dict
        The dictionary :func:`omnictrl.analysis.metrics.compute` returns.
    envelope : ndarray, shape (m, 3), or None
        ``|q - q_r|`` at ``t_grid`` per axis (m, m, rad); ``None`` without a grid.
    wall_s : float
        Wall time of the fastest core call, s.

    Raises
    ------
    ValueError
        If ``rms_window`` is not positive or ``t_grid`` is not finite and
        non-decreasing.
    ConfigError
        If the core refuses the configuration.
    ImportError
        If the native core ``omnictrl._core`` is not built.
    """
    if not rms_window > 0.0:
        msg = f"rms_window must be > 0 s, got {rms_window!r}"
        raise ValueError(msg)
    core = _require_core()
    check_rigid_body(scenario.faults)  # no floor to slip on
    grid = None if t_grid is None else np.ascontiguousarray(t_grid, dtype=np.float64)
    config = scenario.to_config()
    best = math.inf
    metrics: dict[str, Any] = {}
    envelope: NDArray[np.float64] | None = None
    try:
        for _ in range(max(repeat, 1)):
            start = time.perf_counter()
            if grid is None:
                metrics = core.simulate_metrics(config, rms_window=rms_window)
            else:
                metrics, envelope = core.simulate_metrics_envelope(
                    config, grid, rms_window=rms_window
                )
            best = min(best, time.perf_counter() - start)
    except core_error_type(core) as exc:
        raise convert_error(exc) from None
    return metrics, envelope, best


def metrics_in_lanes(
    scenarios: Sequence[Scenario],
    *,
    rms_window: float = DEFAULT_RMS_WINDOW,
    t_grid: NDArray[np.float64] | None = None,
    isa: str = "auto",
) -> tuple[list[dict[str, Any]], NDArray[np.float64] | None, float, int]:
    """Run many validated scenarios in the native core at once, without logs.

    Runs of the paper's law in f64 that share the law's variants, the
    reference, the disturbance, the timing and the faults' schedule (a
    fault study's cell: the same fault, different ``sim.seed``) advance in
    lockstep on the core's SIMD lanes; any other run goes alone. Each run's metrics (and
    envelope) are those :func:`metrics_in_core` gives it alone.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Validated scenarios.
    rms_window : float, optional
        Trailing window of ``rms_error_last``, s (> 0).
    t_grid : ndarray, shape (m,), optional
        Finite, non-decreasing times, s, at which to sample ``|q - q_r|``.
    isa : {"auto", "avx512", "avx2", "scalar"}, optional
        The instruction set of the lanes.

    Returns
    -------
    metrics : list of dict
        One dictionary per scenario, as :func:`omnictrl.analysis.metrics.compute`.
    envelope : ndarray, shape (n, m, 3), or None
        ``|q - q_r|`` at ``t_grid`` per scenario and axis (m, m, rad).
    wall_s : float
        Wall time of the whole call, s.
    width : int
        Widest lane vector used (1 when every run went alone).

    Raises
    ------
    ValueError
        If ``rms_window``, ``t_grid`` or ``isa`` is out of range.
    ConfigError
        If the core refuses a configuration.
    ImportError
        If the native core ``omnictrl._core`` is not built.
    """
    core = _require_core()
    for scenario in scenarios:
        check_rigid_body(scenario.faults)  # no floor to slip on
    grid = None if t_grid is None else np.ascontiguousarray(t_grid, dtype=np.float64)
    configs = [s.to_config() for s in scenarios]
    start = time.perf_counter()
    try:
        metrics, envelope, width = core.simulate_batch(
            configs, rms_window=rms_window, t_grid=grid, isa=isa
        )
    except core_error_type(core) as exc:
        raise convert_error(exc) from None
    return list(metrics), envelope, time.perf_counter() - start, int(width)
