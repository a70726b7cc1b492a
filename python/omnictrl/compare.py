"""Running several controllers on the same scenario and comparing them.

:data:`CONTROLLERS` is a registry of named controllers: the paper's
barrier-Lyapunov dynamic-surface controller (``"blf-dsc"``), its ablations
(each removes or replaces one block) and three textbook baselines. Each entry
is an edit of the core's configuration dictionary (only its ``controller``
section changes): every ablation sets the paper's options
(:data:`PAPER_OPTIONS`) with one of them changed, a baseline sets ``law``.
Gains and the ablations' own parameters (``tau_f``, ``dtau_max``,
``beta2_max``, the baselines' ``ct_*``, ``smc_*``, ``cascade_*``) come from
the scenario, so ``--set controller.ct_kp=[9, 9, 9]`` retunes a baseline;
their defaults are the module constants below.

:func:`compare` runs every selected controller on one scenario, times each
run, scores it with :mod:`omnictrl.comparison_metrics` and records, instead
of raising, any controller that fails (a configuration the core refuses, an
exception, a run that leaves its constraint set or becomes non-finite).
:meth:`ComparisonResult.write` writes ``comparison.csv``, ``comparison.md``,
three overlay figures and a self-contained ``report.html``, atomically.

Example
-------
>>> from omnictrl.compare import compare  # doctest: +SKIP
>>> result = compare("paper-tight", controllers=["blf-dsc", "no-aux", "computed-torque"])
>>> print(result.to_markdown())  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import base64
import copy
import csv
import difflib
import html
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import comparison_metrics
from .errors import ConfigError
from .outputs import add_output_arguments, check_out_dir, write_atomically
from .scenario import ControllerParams, Scenario, load_scenario
from .simulate import SimResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "CASCADE_KI",
    "CASCADE_KP",
    "CASCADE_KP_POSE",
    "CONTROLLERS",
    "CT_KD",
    "CT_KP",
    "DEFAULT_CONTROLLERS",
    "FIRST_ORDER_TAU_F",
    "LIMITED_BETA2_MAX",
    "LIMITED_DTAU_MAX",
    "OUTPUT_FILES",
    "PAPER_CROSS_EPS",
    "PAPER_OPTIONS",
    "SMC_K",
    "SMC_LAMBDA",
    "SMC_PHI",
    "STATUSES",
    "ComparisonResult",
    "ControllerRun",
    "ControllerSpec",
    "add_compare_arguments",
    "compare",
    "main_compare",
    "plot_errors",
    "plot_paths",
    "plot_torques",
    "resolve_controllers",
    "run_controller",
]

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]

# --------------------------------------------------------------------------
# Gains of the registry
# --------------------------------------------------------------------------

_DEFAULTS = ControllerParams()

#: Computed torque: proportional gain on q - q_r per axis, 1/s² (the
#: scenario's ``controller.ct_kp`` default).
CT_KP: Vec3 = _DEFAULTS.ct_kp
#: Computed torque: derivative gain on q' - q_r' per axis, 1/s (critically
#: damped with CT_KP; ``controller.ct_kd``).
CT_KD: Vec3 = _DEFAULTS.ct_kd
#: Sliding mode: surface slope lambda per axis, 1/s (``controller.smc_lambda``).
SMC_LAMBDA: Vec3 = _DEFAULTS.smc_lambda
#: Sliding mode: switching gain per axis, m/s², m/s², rad/s² (``controller.smc_k``).
SMC_K: Vec3 = _DEFAULTS.smc_k
#: Sliding mode: boundary-layer width per axis, m/s, m/s, rad/s (``controller.smc_phi``).
SMC_PHI: Vec3 = _DEFAULTS.smc_phi
#: Cascade PI: outer pose loop gain per axis, 1/s (``controller.cascade_kp_pose``).
#: With 1/s the velocity command at t = 0 of the `paper` scenario already
#: differs from V by more than b2 = 0.5, so the velocity bound is crossed at once.
CASCADE_KP_POSE: Vec3 = _DEFAULTS.cascade_kp_pose
#: Cascade PI: wheel velocity loop proportional gain per wheel, N·m·s/rad
#: (``controller.cascade_kp``).
CASCADE_KP: Vec3 = _DEFAULTS.cascade_kp
#: Cascade PI: wheel velocity loop integral gain per wheel, N·m/rad
#: (``controller.cascade_ki``).
CASCADE_KI: Vec3 = _DEFAULTS.cascade_ki
#: Time constant of the first-order (Swaroop) dynamic-surface filter, s
#: (``controller.tau_f``).
FIRST_ORDER_TAU_F: float = _DEFAULTS.tau_f
#: Magnitude-limited compensator: limit of the saturation error fed to the
#: auxiliary system, N·m per wheel (``controller.dtau_max``).
LIMITED_DTAU_MAX: Vec3 = _DEFAULTS.dtau_max
#: Magnitude-limited compensator: box for beta2 per axis, m/s, m/s, rad/s
#: (``controller.beta2_max``; a tenth of the paper's velocity bound b2 = 0.5).
LIMITED_BETA2_MAX: Vec3 = _DEFAULTS.beta2_max
#: Regularisation of the paper's literal cross term in the ``paper-cross``
#: ablation: small, so that its division by lambda2 shows (with the
#: scenario default 1e-6 the `paper` scenario does not fail).
PAPER_CROSS_EPS: float = 1e-12

#: The options of the paper's controller: every ablation starts from these
#: and changes one, so a scenario that selects another law or option does
#: not leak into the comparison.
PAPER_OPTIONS: Mapping[str, Any] = MappingProxyType(
    {
        "law": "blf-dsc",
        "surface": "levant",
        "lyapunov": "barrier",
        "rbf": True,
        "cross_term": "nonsingular",
        "compensation": "eq7",
    }
)

#: Files :meth:`ComparisonResult.write` produces.
OUTPUT_FILES: tuple[str, ...] = (
    "comparison.csv",
    "comparison.md",
    "comparison_path.png",
    "comparison_errors.png",
    "comparison_torque.png",
    "report.html",
)

_AXES = ("x", "y", "theta")
_AXIS_LABELS = ("x", "y", "θ")


# --------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller: an edit of the core's configuration.

    Attributes
    ----------
    name : str
        Registry key, e.g. ``"blf-dsc"``.
    description : str
        One line: what the controller is, or which block the ablation
        removes.
    settings : Mapping
        The keys this controller sets in the ``controller`` section of the
        configuration (the values are written as given).
    kind : str
        ``"paper"``, ``"ablation"`` or ``"baseline"``.
    parameters : tuple of str
        Keys of the ``controller`` section this controller reads beyond the
        paper's controller (its gains); they come from the scenario (default
        :class:`~omnictrl.scenario.ControllerParams`) and are shown in the
        report.
    """

    name: str
    description: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    kind: str = "ablation"
    parameters: tuple[str, ...] = ()

    def apply(self, config: Mapping[str, Any]) -> dict[str, Any]:
        """The configuration with this controller selected.

        Parameters
        ----------
        config : Mapping
            A complete core configuration (``Scenario.to_config()``); not
            modified.

        Returns
        -------
        dict
            A deep copy with ``settings`` written into its ``controller``
            section (vectors as lists of floats); keys of the
            ``controller`` section it lacks get the defaults of
            :class:`~omnictrl.scenario.ControllerParams`.
        """
        out = copy.deepcopy(dict(config))
        controller = dict(out.get("controller", {}))
        for name in ControllerParams.model_fields:
            if name not in controller:
                value = getattr(_DEFAULTS, name)
                controller[name] = list(value) if isinstance(value, tuple) else value
        for key, value in self.settings.items():
            controller[key] = list(value) if isinstance(value, tuple) else value
        out["controller"] = controller
        return out

    def effective_parameters(self, config: Mapping[str, Any]) -> dict[str, Any]:
        """The values of :attr:`parameters` this controller runs with.

        Parameters
        ----------
        config : Mapping
            The scenario's core configuration.

        Returns
        -------
        dict
            Key -> value in ``self.apply(config)["controller"]``.
        """
        controller = self.apply(config)["controller"]
        return {key: controller[key] for key in self.parameters}


def _ablation(name: str, description: str, *params: str, **change: Any) -> ControllerSpec:
    return ControllerSpec(
        name=name,
        description=description,
        settings={**PAPER_OPTIONS, **change},
        kind="ablation",
        parameters=params,
    )


def _baseline(name: str, description: str, law: str, *params: str) -> ControllerSpec:
    return ControllerSpec(
        name=name,
        description=description,
        settings={"law": law},
        kind="baseline",
        parameters=params,
    )


#: The registry, in the order of the comparison tables.
CONTROLLERS: dict[str, ControllerSpec] = {
    s.name: s
    for s in (
        ControllerSpec(
            "blf-dsc",
            "the paper's controller: barrier Lyapunov backstepping, Levant dynamic "
            "surface, RBF network, eq. (7) auxiliary system",
            settings=dict(PAPER_OPTIONS),
            kind="paper",
        ),
        _ablation("no-rbf", "without the RBF network (W^T phi = 0)", rbf=False),
        _ablation(
            "no-aux", "without the auxiliary system (dtau = 0, beta stays 0)", compensation="off"
        ),
        _ablation(
            "eq21", "auxiliary system driven by dtau = sat(tau) - tau (eq. 21)", compensation="eq21"
        ),
        _ablation(
            "paper-cross",
            "the paper's literal cross term (lambda1 / lambda2) S e2, nearly unregularised",
            "cross_eps",
            cross_term="paper",
            cross_eps=PAPER_CROSS_EPS,
        ),
        _ablation(
            "first-order-dsc",
            "first-order (Swaroop) surface filter instead of the Levant differentiator",
            "tau_f",
            surface="first-order",
        ),
        _ablation(
            "exact-derivative",
            "analytic alpha' from the nominal model and the reference acceleration",
            surface="exact",
        ),
        _ablation(
            "quadratic",
            "quadratic Lyapunov terms (plain adaptive backstepping) instead of the barrier",
            lyapunov="quadratic",
        ),
        _ablation(
            "limited-aux",
            "magnitude-limited auxiliary system: eq. (7) with |dtau| <= dtau_max, "
            "beta2 projected onto |beta2| <= beta2_max",
            "dtau_max",
            "beta2_max",
            compensation="limited",
        ),
        _baseline(
            "computed-torque",
            "computed torque on the nominal model (PD on the pose error)",
            "computed-torque",
            "ct_kp",
            "ct_kd",
        ),
        _baseline(
            "sliding-mode",
            "sliding mode with a boundary layer, through the nominal model",
            "sliding-mode",
            "smc_lambda",
            "smc_k",
            "smc_phi",
        ),
        _baseline(
            "cascade-pi",
            "pose P loop over per-wheel PI velocity loops (conditional integration)",
            "cascade-pi",
            "cascade_kp_pose",
            "cascade_kp",
            "cascade_ki",
        ),
    )
}

#: Every registered controller, in table order.
DEFAULT_CONTROLLERS: tuple[str, ...] = tuple(CONTROLLERS)


def resolve_controllers(
    controllers: Iterable[str | ControllerSpec] | str | None,
) -> list[ControllerSpec]:
    """Look up controller names.

    Parameters
    ----------
    controllers : iterable of str or ControllerSpec, str, or None
        Names of the registry (a single string may hold several, separated
        by commas), specs, or ``None`` for every registered controller.

    Returns
    -------
    list of ControllerSpec
        In the order given, duplicates removed.

    Raises
    ------
    ConfigError
        With field ``"controllers"``, naming every unknown controller with
        the nearest known name when there is one, and listing the known
        ones; or for an empty selection.
    """
    if controllers is None:
        return list(CONTROLLERS.values())
    items: list[str | ControllerSpec] = []
    for item in [controllers] if isinstance(controllers, str) else controllers:
        if isinstance(item, str):
            items.extend(part.strip() for part in item.split(","))
        else:
            items.append(item)
    specs: list[ControllerSpec] = []
    unknown: list[str] = []
    for item in items:
        if isinstance(item, ControllerSpec):
            spec: ControllerSpec | None = item
        elif item == "":
            continue
        else:
            spec = CONTROLLERS.get(item)
            if spec is None:
                unknown.append(item)
                continue
        assert spec is not None
        if all(spec.name != s.name for s in specs):
            specs.append(spec)
    if unknown:
        parts = []
        for u in unknown:
            near = difflib.get_close_matches(u.lower(), list(CONTROLLERS), n=1, cutoff=0.5)
            parts.append(f"{u!r} (did you mean {near[0]!r}?)" if near else repr(u))
        word = "controller" if len(unknown) == 1 else "controllers"
        raise ConfigError(
            f"controllers: unknown {word} {', '.join(parts)}; known: {', '.join(CONTROLLERS)}",
            "controllers",
        )
    if not specs:
        raise ConfigError(
            f"controllers: no controller selected; known: {', '.join(CONTROLLERS)}",
            "controllers",
        )
    return specs


# --------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------

#: Run outcomes, from worst to best.
STATUSES: tuple[str, ...] = ("error", "non-finite", "violated", "bounds exceeded", "ok")


@dataclass(frozen=True)
class ControllerRun:
    """One controller's run on the comparison's scenario.

    Attributes
    ----------
    spec : ControllerSpec
        The controller.
    status : str
        ``"ok"``; ``"bounds exceeded"`` (the true errors reached ``b1`` or
        ``b2`` while the controller's own constraint flag held);
        ``"violated"`` (the controller's own ``constraint_ok`` flag dropped:
        it left its constraint set); ``"non-finite"`` (a logged value is
        NaN or infinite); ``"error"`` (the core refused the configuration
        or raised; there is no trajectory).
    note : str or None
        What went wrong, with the time, for every status but ``"ok"``.
    metrics : dict or None
        :func:`omnictrl.comparison_metrics.compute` of the run (``None``
        after an error).
    result : SimResult or None
        The trajectory (``None`` after an error).
    wall_s : float or None
        Wall time of the fastest core simulate call, s.
    us_per_step : float or None
        ``wall_s / n_steps``, µs.
    """

    spec: ControllerSpec
    status: str
    note: str | None = None
    metrics: dict[str, Any] | None = None
    result: SimResult | None = field(default=None, repr=False)
    wall_s: float | None = None
    us_per_step: float | None = None

    @property
    def name(self) -> str:
        """The controller's registry name."""
        return self.spec.name

    @property
    def failed(self) -> bool:
        """Whether the run is anything but ``"ok"``."""
        return self.status != "ok"


def _load_core() -> Any:
    from . import _core

    return _core


def _core_error_types(core: Any) -> tuple[type[BaseException], ...]:
    error = getattr(core, "ConfigError", None)
    return (ConfigError, error) if isinstance(error, type) else (ConfigError,)


def _first_violation_detail(result: SimResult, k: int) -> str:
    """Which own margins are negative at row ``k``."""
    parts: list[str] = []
    for prefix, err, bound in (("margin1", "e1", "b1"), ("margin2", "e2", "b2")):
        margins = np.asarray(result.vec(prefix)[k], dtype=np.float64)
        errors = np.asarray(result.vec(err)[k], dtype=np.float64)
        b = np.asarray(result.params["controller"][bound], dtype=np.float64)
        for i, axis in enumerate(_AXES):
            if not margins[i] > 0.0:
                parts.append(
                    f"|{err}_{axis}| = {abs(errors[i]):.4g} >= {bound}_{axis} = {b[i]:.4g}"
                )
    return "; ".join(parts) if parts else "constraint_ok = 0"


def _true_violation_detail(result: SimResult, k: int) -> str:
    """Which true errors reach their bounds at row ``k``."""
    q = np.asarray(result.vec("q")[k]) - np.asarray(result.vec("q_ref")[k])
    v = np.asarray(result.vec("V")[k]) - np.asarray(result.vec("vr")[k])
    b1 = np.asarray(result.params["controller"]["b1"], dtype=np.float64)
    b2 = np.asarray(result.params["controller"]["b2"], dtype=np.float64)
    parts: list[str] = []
    for i, axis in enumerate(_AXES):
        if not abs(q[i]) < b1[i]:
            parts.append(f"|q - q_r|_{axis} = {abs(q[i]):.4g} >= b1_{axis} = {b1[i]:.4g}")
        if not abs(v[i]) < b2[i]:
            parts.append(f"|V - V_r|_{axis} = {abs(v[i]):.4g} >= b2_{axis} = {b2[i]:.4g}")
    return "; ".join(parts)


def _classify(result: SimResult, metrics: Mapping[str, Any]) -> tuple[str, str | None]:
    """Status and note of a completed run."""
    t = result.t
    if not metrics["finite"]:
        bad_rows = np.flatnonzero(~np.all(np.isfinite(result.data), axis=1))
        k = int(bad_rows[0])
        cols = [
            c for c, ok in zip(result.columns, np.isfinite(result.data[k]), strict=True) if not ok
        ]
        return "non-finite", (
            f"non-finite values from t = {t[k]:.4g} s (first in {', '.join(cols[:4])})"
        )
    first_own = metrics["first_own_violation_t"]
    if first_own is not None:
        k = int(np.flatnonzero(~(np.asarray(result["constraint_ok"]) >= 0.5))[0])
        held = 100.0 * (1.0 - metrics["own_violation_rows"] / len(result))
        detail = _first_violation_detail(result, k)
        return "violated", (
            f"left its constraint set at t = {first_own:.4g} s ({detail}); "
            f"own constraint flag set on {held:.3g} % of the rows"
        )
    first_true = metrics["first_true_violation_t"]
    if first_true is not None:
        err = result.vec("q") - result.vec("q_ref")
        verr = result.vec("V") - result.vec("vr")
        lim = result.params["controller"]
        mask = comparison_metrics.violation_mask(err, verr, b1=lim["b1"], b2=lim["b2"])
        k = int(np.flatnonzero(mask)[0])
        return "bounds exceeded", (
            f"true error reached its bound at t = {first_true:.4g} s "
            f"({_true_violation_detail(result, k)}) while the controller's own "
            f"constraint flag held; {metrics['violation_time_s']:.4g} s beyond the bounds in all"
        )
    return "ok", None


def run_controller(
    config: Mapping[str, Any],
    spec: ControllerSpec,
    *,
    name: str = "scenario",
    timing_runs: int = 1,
    rms_window: float = comparison_metrics.DEFAULT_RMS_WINDOW,
    plant: str = "ideal",
) -> ControllerRun:
    """Run one controller on a configuration, never raising for its failure.

    Parameters
    ----------
    config : Mapping
        The scenario's core configuration (not modified).
    spec : ControllerSpec
        The controller; ``spec.apply(config)`` is simulated.
    name : str, optional
        Scenario name for the result.
    timing_runs : int, optional
        Number of simulate calls (>= 1); the fastest gives the compute time.
    plant : {"ideal", "mujoco"}, optional
        The native simulator's model, or the MuJoCo robot
        (:func:`omnictrl.mujoco.run.simulate_mujoco`; one run, its wall time
        includes the physics).
    rms_window : float, optional
        Trailing window of the RMS error, s.

    Returns
    -------
    ControllerRun
        Status ``"error"`` with a note when the core refuses the
        configuration or raises; otherwise the trajectory, its metrics and
        the status of :class:`ControllerRun`.

    Raises
    ------
    ValueError
        If ``timing_runs < 1``.
    """
    if timing_runs < 1:
        msg = f"timing_runs must be >= 1, got {timing_runs}"
        raise ValueError(msg)
    core = _load_core()
    simulator = core.simulate
    if plant == "mujoco":
        from .mujoco.run import simulate_mujoco

        simulator, timing_runs = simulate_mujoco, 1
    elif plant != "ideal":
        raise ConfigError(f'--plant {plant!r}: allowed values: "ideal", "mujoco"', "--plant")
    try:
        cfg = spec.apply(config)
        best = math.inf
        out: Any = None
        for _ in range(timing_runs):
            start = time.perf_counter()
            out = simulator(cfg)
            best = min(best, time.perf_counter() - start)
        data, columns, info = out
        result = SimResult(
            data=np.asarray(data, dtype=np.float64),
            columns=tuple(columns),
            params=cfg,
            name=name,
            info=dict(info),
        )
        metrics = comparison_metrics.compute(result, rms_window=rms_window)
    except _core_error_types(core) as exc:
        message = exc.args[0] if exc.args else str(exc)
        return ControllerRun(
            spec=spec,
            status="error",
            note=f"configuration refused before the run (t = 0 s): {message}",
        )
    except Exception as exc:  # any failure of one controller is recorded, not raised
        return ControllerRun(
            spec=spec,
            status="error",
            note=f"failed before a trajectory was produced: {type(exc).__name__}: {exc}",
        )
    status, note = _classify(result, metrics)
    n_steps = int(info.get("n_steps", max(len(result) - 1, 1)))
    return ControllerRun(
        spec=spec,
        status=status,
        note=note,
        metrics=metrics,
        result=result,
        wall_s=best,
        us_per_step=best / max(n_steps, 1) * 1e6,
    )


def _resolve_scenario(
    scenario: Scenario | str | Path | Mapping[str, Any],
    *,
    overrides: Sequence[str],
    name: str | None,
) -> tuple[dict[str, Any], str]:
    if isinstance(scenario, Mapping):
        if overrides:
            raise ConfigError(
                "overrides: apply overrides to a scenario name, file or Scenario, "
                "not to a configuration dictionary",
                "overrides",
            )
        return copy.deepcopy(dict(scenario)), name or "custom"
    if isinstance(scenario, Scenario):
        resolved = scenario.with_overrides(list(overrides)) if overrides else scenario
    else:
        resolved = load_scenario(scenario, overrides=list(overrides))
    return resolved.to_config(), name or resolved.name


def compare(
    scenario: Scenario | str | Path | Mapping[str, Any],
    *,
    controllers: Iterable[str | ControllerSpec] | str | None = None,
    overrides: Sequence[str] = (),
    name: str | None = None,
    timing_runs: int = 1,
    rms_window: float = comparison_metrics.DEFAULT_RMS_WINDOW,
    plant: str = "ideal",
) -> ComparisonResult:
    """Run several controllers on the same scenario.

    Parameters
    ----------
    scenario : Scenario, str, Path or Mapping
        A built-in scenario name, a TOML file, a loaded scenario, or a
        complete core configuration dictionary (``Scenario.to_config()``,
        possibly edited).
    controllers : iterable of str or ControllerSpec, str, or None, optional
        Registry names (a string may hold several, comma-separated) or
        specs; default every controller of :data:`CONTROLLERS`.
    overrides : sequence of str, optional
        ``section.key=value`` scenario overrides (not for a configuration
        dictionary).
    name : str, optional
        Scenario name shown in tables and figures; default the scenario's
        own name (``"custom"`` for a dictionary).
    timing_runs : int, optional
        Simulate calls per controller; the fastest is the compute time.
    rms_window : float, optional
        Trailing window of the RMS error, s.
    plant : {"ideal", "mujoco"}, optional
        Where every controller runs: the native simulator's model, or the
        MuJoCo robot (needs the ``mujoco`` extra).

    Returns
    -------
    ComparisonResult
        One :class:`ControllerRun` per controller, in the order given. A
        failing controller gets a status and a note, not an exception.

    Raises
    ------
    ConfigError
        For an unknown controller name (checked before anything runs), an
        invalid scenario or override.
    """
    specs = resolve_controllers(controllers)
    config, scenario_name = _resolve_scenario(scenario, overrides=overrides, name=name)
    if plant not in ("ideal", "mujoco"):
        raise ConfigError(f'--plant {plant!r}: allowed values: "ideal", "mujoco"', "--plant")
    if plant == "mujoco":
        from .mujoco.model import ModelOptions
        from .mujoco.run import check_runnable

        check_runnable(config, ModelOptions())  # refuse before any controller runs
    runs = tuple(
        run_controller(
            config,
            spec,
            name=scenario_name,
            timing_runs=timing_runs,
            rms_window=rms_window,
            plant=plant,
        )
        for spec in specs
    )
    return ComparisonResult(scenario=scenario_name, config=config, runs=runs, plant=plant)


# --------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------


def _num(value: Any, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(int(value))
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{digits}g}"


def _triple(values: Sequence[Any] | None, digits: int = 3) -> str:
    if values is None:
        return "–"
    return " / ".join(_num(v, digits) for v in values)


def _summary_columns() -> list[tuple[str, Callable[[ControllerRun], str]]]:
    """Columns of the Markdown / HTML summary: (header, cell of a run)."""

    def m(key: str, digits: int = 4) -> Callable[[ControllerRun], str]:
        return lambda r: _num(r.metrics[key], digits) if r.metrics else "–"

    def m3(key: str) -> Callable[[ControllerRun], str]:
        return lambda r: _triple(r.metrics[key]) if r.metrics else "–"

    def pct(key: str) -> Callable[[ControllerRun], str]:
        return lambda r: (
            _num(100.0 * r.metrics[key], 3) if r.metrics and r.metrics[key] is not None else "–"
        )

    return [
        ("controller", lambda r: r.name),
        ("status", lambda r: r.status),
        ("IAE", m("iae_total")),
        ("ISE", m("ise_total")),
        ("ITAE", m("itae_total")),
        ("RMS last 10 s (x / y / θ)", m3("rms_last")),
        ("max abs(q - q_r) (x / y / θ)", m3("max_abs_error")),
        ("viol. rows", m("violation_rows")),
        ("viol. time (s)", m("violation_time_s")),
        ("own flag held", m("own_constraint_held")),
        ("saturated (%)", pct("sat_fraction")),
        ("energy (N²m²s)", m("control_energy")),
        ("TV (N·m/s)", m("chattering")),
        ("µs/step", lambda r: _num(r.us_per_step, 3)),
    ]


_CSV_SCALARS = (
    "iae_total",
    "ise_total",
    "itae_total",
    "rms_last_total",
    "rms_window_s",
    "violation_rows",
    "violation_time_s",
    "first_true_violation_t",
    "own_constraint_held",
    "own_violation_rows",
    "first_own_violation_t",
    "finite",
    "sat_fraction",
    "control_energy",
    "chattering",
    "tau_max_abs",
)
_CSV_VECTORS = ("iae", "ise", "itae", "rms_last", "max_abs_error")


@dataclass(frozen=True)
class ComparisonResult:
    """Every controller's run on one scenario.

    Attributes
    ----------
    scenario : str
        Scenario name.
    config : dict
        The scenario's core configuration before any controller edit.
    runs : tuple of ControllerRun
        One per controller, in the order requested.
    plant : {"ideal", "mujoco"}
        Where they ran.
    """

    scenario: str
    config: dict[str, Any] = field(repr=False)
    runs: tuple[ControllerRun, ...]
    plant: str = "ideal"

    def __getitem__(self, name: str) -> ControllerRun:
        for run in self.runs:
            if run.name == name:
                return run
        raise KeyError(f"no controller {name!r} in this comparison")

    @property
    def names(self) -> list[str]:
        """Controller names, in run order."""
        return [r.name for r in self.runs]

    @property
    def failed(self) -> list[ControllerRun]:
        """The runs whose status is not ``"ok"``."""
        return [r for r in self.runs if r.failed]

    # -- tables ---------------------------------------------------------------

    def rows(self) -> list[dict[str, Any]]:
        """One flat record per controller (the CSV rows).

        Returns
        -------
        list of dict
            ``controller``, ``kind``, ``status``, every scalar metric, the
            per-axis metrics as ``<name>_x``, ``<name>_y``, ``<name>_theta``,
            ``wall_s``, ``us_per_step`` and ``note``; ``None`` where a value
            does not exist.
        """
        out: list[dict[str, Any]] = []
        for run in self.runs:
            row: dict[str, Any] = {
                "scenario": self.scenario,
                "controller": run.name,
                "kind": run.spec.kind,
                "status": run.status,
            }
            metrics = run.metrics or {}
            for key in _CSV_SCALARS:
                row[key] = metrics.get(key)
            for key in _CSV_VECTORS:
                values = metrics.get(key) or [None, None, None]
                for axis, value in zip(_AXES, values, strict=True):
                    row[f"{key}_{axis}"] = value
            row["wall_s"] = run.wall_s
            row["us_per_step"] = run.us_per_step
            row["note"] = run.note or ""
            out.append(row)
        return out

    def to_frame(self) -> Any:
        """The rows as a pandas DataFrame, one row per controller."""
        import pandas as pd

        return pd.DataFrame(self.rows())

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`rows` as CSV (empty cells for missing values).

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path
            The file written.
        """
        path = Path(path)
        rows = self.rows()
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]) if rows else ["controller"])
            writer.writeheader()
            for row in rows:
                writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
        return path

    def summary_table(self) -> tuple[list[str], list[list[str]]]:
        """Header and formatted cells of the summary table.

        Returns
        -------
        headers : list of str
        cells : list of list of str
            One row per controller.
        """
        columns = _summary_columns()
        return [h for h, _ in columns], [[f(run) for _, f in columns] for run in self.runs]

    def to_markdown(self, *, notes: bool = True) -> str:
        """The summary as a Markdown table, followed by the failure notes.

        Parameters
        ----------
        notes : bool, optional
            Append one bullet per failed controller (default ``True``).

        Returns
        -------
        str
            Markdown text ending in a newline.
        """
        headers, cells = self.summary_table()
        lines = [
            "| " + " | ".join(headers) + " |",
            "|" + "|".join("---" if i < 2 else "---:" for i in range(len(headers))) + "|",
        ]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
        if notes and self.failed:
            lines.append("")
            lines += [f"- `{r.name}` ({r.status}): {r.note}" for r in self.failed]
        return "\n".join(lines) + "\n"

    # -- figures -------------------------------------------------------------

    def figures(self) -> dict[str, Figure]:
        """The overlay figures.

        Returns
        -------
        dict of str to Figure
            ``comparison_path`` (the paths in the plane), ``comparison_errors``
            (``q - q_r`` with ``±b1`` and ``V - V_r`` with ``±b2`` per axis)
            and ``comparison_torque`` (``sat(tau)`` per wheel).
        """
        return {
            "comparison_path": plot_paths(self),
            "comparison_errors": plot_errors(self),
            "comparison_torque": plot_torques(self),
        }

    # -- output ----------------------------------------------------------------

    def write(self, out_dir: str | Path, *, force: bool = False, dpi: int = 110) -> dict[str, Path]:
        """Write the comparison's files into a directory, atomically.

        Everything is written into a fresh temporary directory next to
        ``out_dir``, which is renamed to ``out_dir`` at the end: on any error
        nothing is left behind and an existing ``out_dir`` is untouched.

        Parameters
        ----------
        out_dir : str or Path
            Target directory; it must not exist or be empty unless ``force``.
        force : bool, optional
            Replace an existing, non-empty ``out_dir``.
        dpi : int, optional
            Resolution of the PNG figures.

        Returns
        -------
        dict of str to Path
            File name -> final path, for every file of :data:`OUTPUT_FILES`.

        Raises
        ------
        FileExistsError
            If ``out_dir`` exists, is not empty and ``force`` is false.
        NotADirectoryError
            If ``out_dir`` exists and is not a directory.
        """
        out = Path(out_dir)
        problem = check_out_dir(out, force=force)
        if problem is not None:
            raise (FileExistsError if out.is_dir() else NotADirectoryError)(problem)

        def write(tmp: Path) -> None:
            self.to_csv(tmp / "comparison.csv")
            on = " on the MuJoCo robot" if self.plant == "mujoco" else ""
            title = f"# Controller comparison: scenario `{self.scenario}`{on}\n\n"
            (tmp / "comparison.md").write_text(title + self.to_markdown(), encoding="utf-8")
            pngs: dict[str, Path] = {}
            for stem, fig in self.figures().items():
                path = tmp / f"{stem}.png"
                fig.savefig(path, dpi=dpi)
                pngs[stem] = path
            (tmp / "report.html").write_text(self.to_html(pngs), encoding="utf-8")

        write_atomically(out, write)
        return {name: out / name for name in OUTPUT_FILES}

    def to_html(self, figures: Mapping[str, Path]) -> str:
        """A self-contained HTML page of the comparison.

        Parameters
        ----------
        figures : Mapping of str to Path
            Figure stem -> PNG file; each is embedded as base64 data.

        Returns
        -------
        str
            The page: inline CSS only, no scripts or external resources.
        """
        return _html_page(self, figures)


# --------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------

_PALETTE = (
    "#0072B2",
    "#E69F00",
    "#009E73",
    "#D55E00",
    "#CC79A7",
    "#56B4E9",
    "#000000",
    "#F0E442",
    "#7F3C8D",
    "#11A579",
    "#3969AC",
    "#E73F74",
    "#80BA5A",
    "#A5AA99",
)
_MAX_POINTS = 4000
#: Colour of the bound and limit lines (not in the palette).
_BOUND_COLOUR = "#3A3A3A"


def _colour(i: int) -> str:
    return _PALETTE[i % len(_PALETTE)]


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / _MAX_POINTS)))


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained", facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _style(ax: Any) -> None:
    ax.grid(visible=True, color="#D9D9D9", linewidth=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(labelsize=8)


def _line_style(run: ControllerRun) -> dict[str, Any]:
    if run.failed:
        return {"linewidth": 1.0, "linestyle": (0, (3, 2)), "alpha": 0.9}
    return {"linewidth": 1.4 if run.spec.kind != "paper" else 2.0}


def _label(run: ControllerRun) -> str:
    return run.name if not run.failed else f"{run.name} ({run.status})"


def _plotted(comparison: ComparisonResult) -> list[tuple[int, ControllerRun, SimResult]]:
    return [(i, run, run.result) for i, run in enumerate(comparison.runs) if run.result is not None]


def _limit(values: Iterable[FloatArray], *, floor: float) -> float:
    """Largest finite |value| over the arrays, at least ``floor``."""
    peak = floor
    for v in values:
        finite = np.abs(v[np.isfinite(v)])
        if finite.size:
            peak = max(peak, float(finite.max()))
    return peak


def plot_paths(comparison: ComparisonResult) -> Figure:
    """The paths in the plane of every controller, over the reference.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison; runs without a trajectory are skipped.

    Returns
    -------
    Figure
        One equal-aspect axes, x (m) against y (m). The view is fitted to the
        reference and the runs without failure; failed runs are dashed and
        may leave the view.
    """
    fig = _new_figure(8.0, 6.8)
    ax = fig.add_subplot()
    _style(ax)
    plotted = _plotted(comparison)
    xs: list[FloatArray] = []
    ys: list[FloatArray] = []
    if plotted:
        ref = plotted[0][2]
        ax.plot(
            ref["x_ref"], ref["y_ref"], color="#555555", linewidth=2.4, alpha=0.5, label="reference"
        )
        xs.append(np.asarray(ref["x_ref"]))
        ys.append(np.asarray(ref["y_ref"]))
    for i, run, res in plotted:
        sl = _decimate(len(res))
        x, y = np.asarray(res["x"])[sl], np.asarray(res["y"])[sl]
        ax.plot(x, y, color=_colour(i), label=_label(run), **_line_style(run))
        if not run.failed:
            xs.append(x)
            ys.append(y)
    if xs:
        lo_x = min(float(np.nanmin(v)) for v in xs)
        hi_x = max(float(np.nanmax(v)) for v in xs)
        lo_y = min(float(np.nanmin(v)) for v in ys)
        hi_y = max(float(np.nanmax(v)) for v in ys)
        pad = 0.08 * max(hi_x - lo_x, hi_y - lo_y, 1e-3)
        ax.set_xlim(lo_x - pad, hi_x + pad)
        ax.set_ylim(lo_y - pad, hi_y + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.suptitle(f"Paths in the plane — scenario “{comparison.scenario}”", fontsize=11)
    return fig


def plot_errors(comparison: ComparisonResult) -> Figure:
    """True tracking errors of every controller with the bounds.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison.

    Returns
    -------
    Figure
        A 3 x 2 grid over time (s): left ``q_i - q_r,i`` (m, m, rad) with
        ``±b1_i``, right ``V_i - V_r,i`` (m/s, m/s, rad/s) with ``±b2_i``.
        The vertical range covers the bounds and the runs without failure
        (failed runs are dashed and may leave it).
    """
    fig = _new_figure(12.0, 8.0)
    axes = fig.subplots(3, 2, sharex=True, squeeze=False)
    plotted = _plotted(comparison)
    b1 = np.asarray(comparison.config["controller"]["b1"], dtype=np.float64)
    b2 = np.asarray(comparison.config["controller"]["b2"], dtype=np.float64)
    series: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
    for i, _run, res in plotted:
        sl = _decimate(len(res))
        err = np.asarray(res.vec("q") - res.vec("q_ref"))[sl]
        verr = np.asarray(res.vec("V") - res.vec("vr"))[sl]
        series[i] = (np.asarray(res.t)[sl], err, verr)
    ok = [i for i, run, _ in plotted if not run.failed]
    for col, (bounds, unit_of, title, which) in enumerate(
        (
            (b1, ("m", "m", "rad"), "position error $q - q_r$", 1),
            (b2, ("m/s", "m/s", "rad/s"), "velocity error $V - V_r$", 2),
        )
    ):
        for a in range(len(_AXES)):
            ax = axes[a][col]
            _style(ax)
            for i, run, _ in plotted:
                t, err, verr = series[i]
                y = err[:, a] if which == 1 else verr[:, a]
                ax.plot(t, y, color=_colour(i), label=_label(run), **_line_style(run))
            b = float(bounds[a])
            for sign in (1.0, -1.0):
                ax.axhline(sign * b, color=_BOUND_COLOUR, linestyle=":", linewidth=1.4)
            peak = _limit(
                ((series[i][1] if which == 1 else series[i][2])[:, a] for i in ok), floor=b
            )
            ax.set_ylim(-1.15 * peak, 1.15 * peak)
            ax.set_ylabel(f"{_AXIS_LABELS[a]} ({unit_of[a]})", fontsize=9)
            if a == 0:
                ax.set_title(f"{title}, bounds ±b{which} dotted", fontsize=10)
        axes[2][col].set_xlabel("time $t$ (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False)
    fig.suptitle(f"Tracking errors — scenario “{comparison.scenario}”", fontsize=11)
    return fig


def plot_torques(comparison: ComparisonResult) -> Figure:
    """Applied torques of every controller.

    Parameters
    ----------
    comparison : ComparisonResult
        The comparison.

    Returns
    -------
    Figure
        Three stacked panels over time (s): ``sat(tau_i)`` (N·m) per wheel,
        the torque limits dotted when they are within the plotted range
        (fitted to the runs without failure).
    """
    fig = _new_figure(11.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True, squeeze=False)
    plotted = _plotted(comparison)
    ctrl = comparison.config["controller"]
    tau_min = np.asarray(ctrl["tau_min"], dtype=np.float64)
    tau_max = np.asarray(ctrl["tau_max"], dtype=np.float64)
    series = {
        i: (np.asarray(res.t)[_decimate(len(res))], np.asarray(res.vec("tau"))[_decimate(len(res))])
        for i, _run, res in plotted
    }
    ok = [i for i, run, _ in plotted if not run.failed] or list(series)
    for w in range(3):
        ax = axes[w][0]
        _style(ax)
        for i, run, _ in plotted:
            t, tau = series[i]
            ax.plot(t, tau[:, w], color=_colour(i), label=_label(run), **_line_style(run))
        peak = _limit((series[i][1][:, w] for i in ok), floor=1e-3)
        limit = max(abs(float(tau_min[w])), abs(float(tau_max[w])))
        if limit <= 1.5 * peak:
            peak = max(peak, limit)
            for value in (float(tau_min[w]), float(tau_max[w])):
                ax.axhline(value, color=_BOUND_COLOUR, linestyle=":", linewidth=1.4)
        ax.set_ylim(-1.15 * peak, 1.15 * peak)
        ax.set_ylabel(f"wheel {w + 1} (N·m)", fontsize=9)
    axes[2][0].set_xlabel("time $t$ (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False)
    fig.suptitle(
        f"Applied torque sat(τ) — scenario “{comparison.scenario}”"
        f" (limits {_num(tau_min.min())} … {_num(tau_max.max())} N·m)",
        fontsize=11,
    )
    return fig


# --------------------------------------------------------------------------
# HTML
# --------------------------------------------------------------------------

_CSS = """
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, Arial,
       sans-serif; color: #1d2330; background: #f6f7f9; }
main { max-width: 1400px; margin: 0 auto; padding: 24px 32px 48px; background: #fff; }
h1 { font-size: 24px; margin: 0 0 6px; }
h2 { font-size: 18px; margin: 30px 0 10px; border-bottom: 2px solid #dde2ea; }
table { border-collapse: collapse; font-size: 13px; }
th, td { padding: 5px 8px; border-bottom: 1px solid #dde2ea; text-align: left;
         vertical-align: top; }
th { background: #f0f3f7; }
td.num { font-family: ui-monospace, Menlo, Consolas, monospace; white-space: nowrap; }
td.ok { background: #e6f4ea; color: #1e6b34; font-weight: 600; }
td.bad { background: #fde8e7; color: #a3231b; font-weight: 600; }
.note { border-left: 4px solid #a3231b; background: #fdf3f2; padding: 8px 14px;
        margin: 8px 0; }
figure { margin: 20px 0; }
figure img { max-width: 100%; border: 1px solid #dde2ea; }
figcaption { color: #5b6577; font-size: 14px; }
code { font-size: 13px; }
"""

_CAPTIONS = {
    "comparison_path": "Paths in the plane against the reference.",
    "comparison_errors": (
        "True tracking errors q − q_r (left, bounds ±b1) and V − V_r (right, bounds ±b2). "
        "Failed runs are dashed and may leave the plotted range."
    ),
    "comparison_torque": "Applied torque sat(τ) per wheel.",
}


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _html_table(headers: Sequence[str], rows: Sequence[Sequence[tuple[str, str]]]) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in headers)
    body = "".join(
        "<tr>" + "".join(f'<td class="{cls}">{_e(text)}</td>' for text, cls in row) + "</tr>"
        for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _html_page(comparison: ComparisonResult, figures: Mapping[str, Path]) -> str:
    headers, cells = comparison.summary_table()
    summary_rows = []
    for run, row in zip(comparison.runs, cells, strict=True):
        styled = []
        for j, text in enumerate(row):
            if j == 1:
                styled.append((text, "bad" if run.failed else "ok"))
            else:
                styled.append((text, "num" if j > 1 else ""))
        summary_rows.append(styled)
    ctrl = comparison.config["controller"]
    sim = comparison.config["sim"]
    facts = [
        ("scenario", comparison.scenario),
        ("plant", "MuJoCo robot" if comparison.plant == "mujoco" else "ideal model (native)"),
        ("duration", f"{_num(sim['duration'])} s at dt = {_num(sim['dt'])} s"),
        ("torque limits", f"{_triple(ctrl['tau_min'])} … {_triple(ctrl['tau_max'])} N·m"),
        ("b1 (x / y / θ)", f"{_triple(ctrl['b1'])} m, m, rad"),
        ("b2 (x / y / θ)", f"{_triple(ctrl['b2'])} m/s, m/s, rad/s"),
        (
            "plant = model",
            "yes" if comparison.config.get("plant") == comparison.config.get("model") else "no",
        ),
        ("measurement noise", "yes" if "measurement_noise" in comparison.config else "no"),
    ]
    notes = (
        "".join(
            f'<div class="note"><b>{_e(r.name)}</b> — {_e(r.status)}: {_e(r.note)}</div>'
            for r in comparison.failed
        )
        or "<p>Every controller ran without failure.</p>"
    )
    figs = []
    for stem, path in figures.items():
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        caption = _CAPTIONS.get(stem, stem)
        figs.append(
            f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>"
        )
    specs = _html_table(
        ["controller", "kind", "description", "options set", "gains (from the scenario)"],
        [
            [
                (r.name, ""),
                (r.spec.kind, ""),
                (r.spec.description, ""),
                (
                    ", ".join(f"{k} = {_format_setting(v)}" for k, v in r.spec.settings.items())
                    or "(the scenario's own)",
                    "num",
                ),
                (
                    ", ".join(
                        f"{k} = {_format_setting(v)}"
                        for k, v in r.spec.effective_parameters(comparison.config).items()
                    )
                    or "–",
                    "num",
                ),
            ]
            for r in comparison.runs
        ],
    )
    docs = _html_table(
        ["metric", "definition", "unit"],
        [
            [(k, "num"), (d, ""), (u, "")]
            for k, (d, u) in comparison_metrics.COMPARISON_METRIC_DOCS.items()
        ],
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>omnictrl comparison — {_e(comparison.scenario)}</title>"
        f"<style>{_CSS}</style></head><body><main>"
        f"<h1>Controller comparison — scenario “{_e(comparison.scenario)}”</h1>"
        + _html_table(["", ""], [[(k, ""), (v, "num")] for k, v in facts])
        + "<h2>Summary</h2>"
        + "<p>Errors are the true errors q − q_r and V − V_r, scored against the "
        "scenario's bounds b1, b2 for every controller (the baselines do not enforce "
        "them). “own flag held”: the controller's own constraint_ok flag, computed "
        "on the errors it controls (e1 = q − q_r − β1 for the paper's controller). "
        "µs/step: wall time of the fastest core simulate call (with logging) per "
        "controller period.</p>"
        + _html_table(headers, summary_rows)
        + "<h2>Failures</h2>"
        + notes
        + "<h2>Figures</h2>"
        + "".join(figs)
        + "<h2>Controllers</h2>"
        + specs
        + "<h2>Metrics</h2>"
        + docs
        + "</main></body></html>\n"
    )


def _format_setting(value: Any) -> str:
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_format_setting(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``omnictrl compare`` to a (sub)parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Gets ``scenario``, ``--controllers``, ``--set`` (dest ``overrides``),
        ``--out``, ``--force`` and ``--timing-runs``; its default ``func``
        becomes :func:`main_compare`.
    """
    from .cli import add_overrides_argument

    parser.add_argument(
        "scenario", metavar="NAME_OR_FILE", help="built-in scenario name or TOML file"
    )
    parser.add_argument(
        "--controllers",
        "-c",
        default=None,
        metavar="A,B,C",
        help=f"comma-separated controllers (default: all): {', '.join(CONTROLLERS)}",
    )
    add_overrides_argument(parser, example="--set sim.duration=20 --set controller.ct_kp=[9,9,9]")
    add_output_arguments(parser)
    parser.add_argument(
        "--timing-runs",
        type=int,
        default=3,
        metavar="N",
        help="simulate each controller N times and report the fastest (default 3)",
    )
    parser.add_argument(
        "--plant",
        choices=("ideal", "mujoco"),
        default="ideal",
        help="run every controller on the ideal model (default) or on the MuJoCo robot",
    )
    parser.set_defaults(func=main_compare)


def _error(message: str) -> None:
    print(f"omnictrl: error: {message}", file=sys.stderr)


def main_compare(args: argparse.Namespace) -> int:
    """Run ``omnictrl compare`` from parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        ``scenario`` (str), ``controllers`` (comma-separated str or None),
        ``overrides`` (list of str, optional), ``out`` (Path), ``force``
        (bool, optional), ``timing_runs`` (int, optional).

    Returns
    -------
    int
        0 when the files were written (failed controllers are reported in
        them, not in the status); 2 for an unknown controller, an invalid
        scenario, override or ``--timing-runs`` (message on stderr, nothing
        written); 1 when the output directory is not usable or cannot be
        written. Feasibility warnings go to stderr.
    """
    from .scenario import feasibility

    os.environ.setdefault("MPLBACKEND", "Agg")
    out = Path(args.out)
    force = bool(getattr(args, "force", False))
    timing_runs = int(getattr(args, "timing_runs", 1))
    try:
        if timing_runs < 1:
            raise ConfigError(f"--timing-runs {timing_runs}: allowed: >= 1", "timing_runs")
        specs = resolve_controllers(getattr(args, "controllers", None))
        scenario = load_scenario(
            args.scenario, overrides=list(getattr(args, "overrides", []) or [])
        )
        problem = check_out_dir(out, force=force)
        if problem is not None:
            _error(problem)
            return 1
        for message in feasibility(scenario):
            print(f"omnictrl: warning: {message}", file=sys.stderr)
        result = compare(
            scenario,
            controllers=specs,
            timing_runs=timing_runs,
            plant=str(getattr(args, "plant", "ideal")),
        )
        result.write(out, force=force)
    except ConfigError as exc:
        _error(str(exc))
        return 2
    except (OSError, ImportError) as exc:
        _error(str(exc))
        return 1
    failed = len(result.failed)
    sys.stdout.write(
        f"scenario {result.scenario}\n\n{result.to_markdown()}\n"
        f"{len(result.runs) - failed}/{len(result.runs)} controllers ran without failure; "
        f"wrote {out}\n"
    )
    return 0
