"""The one experiment engine behind compare, Monte Carlo and sweep.

A study is a base :class:`~omnictrl.Scenario` and a list of
:class:`Variant` (typed changes of scenario fields: ``{"plant.m": 9.5}``,
never TOML text). The engine applies each variant, validates it, runs it on
an :class:`Executor` and closes its loop on a :class:`~omnictrl.run.plants.Plant`
(the core's rigid-body model unless told otherwise), scores it with the one metrics module
(:func:`omnictrl.analysis.metrics.compute`, or the same metrics streamed in
the core when the study keeps no trajectory) and classifies it with the one
status vocabulary (:data:`omnictrl.analysis.claims.STATUSES`). Variants that
change only values the core can take per run (the plant, the model, the
initial state, the noise seed: :mod:`omnictrl.experiments.lanes`) go to the
core as the base's configuration and those values, without a scenario
each, with the same outcomes. A variant
that is refused or fails is an :class:`Outcome` with a status and a note,
never an exception. :class:`Results` is the one results table (pandas; CSV
and Parquet).

New studies (tuning, faults) are new lists of variants. The executors
(threads of this process, a Dask cluster) live in
:mod:`omnictrl.experiments.executors`; :class:`Executor` and
:class:`ThreadExecutor` are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..analysis.claims import STATUSES, outcome
from ..analysis.metrics import DEFAULT_RMS_WINDOW, compute, violation_mask
from ..errors import ConfigError
from ..run.plants import Plant, as_plant
from ..scenario import Scenario
from .executors import Executor, Progress, ThreadExecutor
from .lanes import LanePlan, plan_lanes
from .results import Outcome, Results, Variant

if TYPE_CHECKING:
    from ..run.simulate import SimResult

__all__ = [
    "STATUSES",
    "Executor",
    "Outcome",
    "Results",
    "ThreadExecutor",
    "Variant",
    "apply_changes",
    "classify",
    "evaluate",
    "run_variants",
]

FloatArray = NDArray[np.float64]

# ----------------------------------------------------------------------------
# one run
# ----------------------------------------------------------------------------


def apply_changes(
    base: Scenario, changes: Mapping[str, Any], *, name: str | None = None
) -> Scenario:
    """The base scenario with typed changes, validated like a file.

    Parameters
    ----------
    base : Scenario
        The base scenario.
    changes : Mapping of str to Any
        Dotted field -> value; tuples and lists are vectors.
    name : str, optional
        The new scenario's name (default the base's).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        If a field does not exist or the changed scenario is invalid.
    """
    if name is not None:
        changes = {**changes, "name": name}
    return base.with_values(changes)


_AXES = ("x", "y", "theta")


def _own_detail(result: SimResult, k: int) -> str:
    """Which of the controller's own margins are not positive at row ``k``."""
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


def _true_detail(result: SimResult, k: int) -> str:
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


def classify(result: SimResult, metrics: Mapping[str, Any]) -> tuple[str, str]:
    """The status of a completed run and what went wrong, with the time and the numbers.

    Parameters
    ----------
    result : SimResult
        The run.
    metrics : Mapping
        Its metrics.

    Returns
    -------
    status : str
        See :func:`omnictrl.analysis.claims.outcome`.
    note : str
        ``""`` when it held.
    """
    status = outcome(metrics)
    t = result.t
    if status == "non-finite":
        k = int(np.flatnonzero(~np.all(np.isfinite(result.data), axis=1))[0])
        finite = np.isfinite(result.data[k])
        cols = [c for c, ok in zip(result.columns, finite, strict=True) if not ok]
        return status, f"non-finite values from t = {t[k]:.4g} s (first in {', '.join(cols[:4])})"
    if status == "violated":
        k = int(np.flatnonzero(~(np.asarray(result["constraint_ok"]) >= 0.5))[0])
        held = 100.0 * (1.0 - metrics["own_violation_rows"] / len(result))
        return status, (
            f"left its constraint set at t = {t[k]:.4g} s ({_own_detail(result, k)}); "
            f"own constraint flag set on {held:.3g} % of the rows"
        )
    if status == "bounds exceeded":
        err = result.vec("q") - result.vec("q_ref")
        verr = result.vec("V") - result.vec("vr")
        lim = result.params["controller"]
        k = int(np.flatnonzero(violation_mask(err, verr, b1=lim["b1"], b2=lim["b2"]))[0])
        return status, (
            f"true error reached its bound at t = {t[k]:.4g} s ({_true_detail(result, k)}) "
            "while the controller's own constraint flag held; "
            f"{metrics['true_violation_time_s']:.4g} s beyond the bounds in all"
        )
    return status, ""


def evaluate(
    scenario: Scenario,
    *,
    variant: Variant | None = None,
    plant: Plant | None = None,
    timing_runs: int = 1,
    rms_window: float = DEFAULT_RMS_WINDOW,
    keep_result: bool = False,
    t_grid: FloatArray | None = None,
    stream: bool = True,
) -> Outcome:
    """Run one scenario and classify it; never raises for the run's failure.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    variant : Variant, optional
        Recorded in the outcome (default a variant labelled by the scenario).
    plant : Plant, optional
        Where the loop closes (default the core's rigid-body model,
        :data:`~omnictrl.run.plants.RIGID_BODY`).
    timing_runs : int, optional
        Runs (>= 1); the fastest gives the wall time (a plant whose runs
        are costly may run once).
    rms_window : float, optional
        Trailing window of the RMS error, s.
    keep_result : bool, optional
        Keep the trajectory in the outcome.
    t_grid : ndarray, shape (m,), optional
        Times, s, at which to sample ``|q - q_r|`` for an error envelope.
    stream : bool, optional
        Stream the metrics in the core when the run's log is not needed
        (default); ``False`` always runs with the log and computes the
        metrics from it (the reference path).

    Returns
    -------
    Outcome

    Notes
    -----
    On a plant that streams (the core's), without ``keep_result``, the run writes no log: the
    core streams the metrics (and the envelope at a finite, non-decreasing
    ``t_grid``) while it runs (:func:`omnictrl.run.simulate.metrics_in_core`);
    ``wall_s`` is then the time of that run. A run that does not hold is run
    again with its log for the note, which names the row and the values.
    The metrics, statuses and notes equal those of the logged path.
    """
    from ..run.simulate import metrics_in_core

    variant = variant or Variant(scenario.name)
    plant = as_plant(plant)
    if timing_runs < 1:
        raise ConfigError(f"timing_runs = {timing_runs}: allowed range: >= 1", "timing_runs")
    envelope: FloatArray | None = None
    try:
        if stream and plant.streams and not keep_result and _streamable(t_grid):
            # No log: the core streams the metrics (and the envelope).
            metrics, envelope, best = metrics_in_core(
                scenario, repeat=timing_runs, rms_window=rms_window, t_grid=t_grid
            )
            return _streamed_outcome(
                lambda: scenario, variant, metrics, envelope, best, n_steps=scenario.n_steps
            )
        result, best = plant.run(scenario, repeat=timing_runs)
        metrics = compute(result, rms_window=rms_window)
    except ConfigError as exc:
        return _invalid(variant, exc)
    except Exception as exc:  # one failing run is an outcome of the study, not a crash
        from .._native import convert_error, core_error_type, load_core

        native = load_core()
        if native is not None and isinstance(exc, core_error_type(native)):
            return Outcome(variant, "invalid", note=str(convert_error(exc)))
        return Outcome(variant, "error", note=f"{type(exc).__name__}: {exc}")
    status, note = classify(result, metrics)
    if t_grid is not None:
        err = np.abs(result.vec("q") - result.vec("q_ref"))
        envelope = np.stack([np.interp(t_grid, result.t, err[:, i]) for i in range(3)], axis=1)
    return Outcome(
        variant,
        status,
        note=note,
        metrics=metrics,
        wall_s=best,
        n_steps=int(result.info.get("n_steps", max(len(result) - 1, 1))),
        result=result if keep_result else None,
        envelope=envelope,
    )


def _streamed_outcome(
    scenario_of: Callable[[], Scenario],
    variant: Variant,
    metrics: dict[str, Any],
    envelope: FloatArray | None,
    wall_s: float,
    *,
    n_steps: int,
) -> Outcome:
    """The outcome of a run whose metrics the core streamed (no log).

    ``scenario_of`` gives the run's scenario, needed only for the note of a
    run that did not hold (its :class:`ConfigError` makes the outcome
    ``"invalid"``, as it would have before the run).
    """
    from ..run.simulate import run_in_core

    status, note = outcome(metrics), ""
    if status != "held":
        # The note names the row and the values: run it again with its log.
        try:
            scenario = scenario_of()
        except ConfigError as exc:
            return _invalid(variant, exc)
        status, note = classify(run_in_core(scenario)[0], metrics)
    return Outcome(
        variant,
        status,
        note=note,
        metrics=metrics,
        wall_s=wall_s,
        n_steps=n_steps,
        envelope=envelope,
    )


def _invalid(variant: Variant, exc: ConfigError) -> Outcome:
    """The outcome of a variant refused before it ran."""
    return Outcome(
        variant, "invalid", note=f"{exc.field}: {exc.message}" if exc.field else str(exc)
    )


def _lanes_apply(options: Mapping[str, Any]) -> bool:
    """Whether runs with these :func:`evaluate` options can share the core's lanes."""
    return (
        bool(options.get("stream", True))
        and as_plant(options.get("plant")).streams
        and not options.get("keep_result", False)
        and int(options.get("timing_runs", 1)) == 1
        and _streamable(options.get("t_grid"))
    )


def _streamable(t_grid: FloatArray | None) -> bool:
    """Whether the core can sample the envelope at ``t_grid`` while it runs.

    It samples finite, non-decreasing times of a 1-D grid (a Monte Carlo
    study's ``linspace``); any other grid is interpolated from the log.
    """
    if t_grid is None:
        return True
    grid = np.asarray(t_grid, dtype=np.float64)
    return bool(grid.ndim == 1 and np.all(np.isfinite(grid)) and np.all(np.diff(grid) >= 0.0))


@dataclass(frozen=True)
class _Task:
    """One unit of work: everything a worker needs to run a variant.

    ``lanes``: the study's plan of per-run values, when the variant's
    changes are all of them (:class:`~omnictrl.experiments.lanes.LanePlan`).
    """

    base: Scenario
    variant: Variant
    options: Mapping[str, Any]
    lanes: LanePlan | None = None

    def scenario(self) -> Scenario:
        """The base with the variant's changes (raises :class:`ConfigError`)."""
        return apply_changes(self.base, self.variant.changes) if self.variant.changes else self.base

    def __call__(self) -> Outcome:
        try:
            scenario = self.scenario()
        except ConfigError as exc:
            return _invalid(self.variant, exc)
        return evaluate(scenario, variant=self.variant, **self.options)


def _run_task(task: _Task) -> Outcome:
    return task()


def _run_tasks(tasks: Sequence[_Task]) -> list[Outcome]:
    """A chunk of tasks at once: ``[task() for task in tasks]``.

    The tasks whose runs can stream (:func:`_lanes_apply`) go to the core in
    one call, which runs them in lockstep on its SIMD lanes
    (:func:`omnictrl.run.simulate.metrics_in_lanes`); each outcome equals
    the one :func:`evaluate` gives alone, and ``wall_s`` is the call's time
    shared out over its runs. Those of a plan of per-run values
    (:mod:`omnictrl.experiments.lanes`) go as one configuration and their
    values, without a scenario each; a run the plan's checks refuse runs
    alone, which says why. Should a call fail (a configuration the core
    refuses), every task runs alone, so each gets its own outcome.
    """
    from ..run.simulate import metrics_in_lanes

    outcomes: list[Outcome | None] = [None] * len(tasks)
    lanes: list[tuple[int, Scenario]] = []
    planned: dict[int, list[int]] = {}
    applies: dict[int, bool] = {}  # _lanes_apply of each options object (a study shares one)
    for i, task in enumerate(tasks):
        key = id(task.options)
        if key not in applies:
            applies[key] = _lanes_apply(task.options)
        if not applies[key]:
            outcomes[i] = task()
            continue
        if task.lanes is not None and task.lanes.takes(task.variant.changes):
            planned.setdefault(id(task.lanes), []).append(i)
            continue
        try:
            scenario = task.scenario()
        except ConfigError as exc:
            outcomes[i] = _invalid(task.variant, exc)
            continue
        lanes.append((i, scenario))
    for group in planned.values():
        _run_planned([tasks[i] for i in group], outcomes, group)
    if lanes:
        options = tasks[lanes[0][0]].options
        try:
            metrics, envelopes, wall, _ = metrics_in_lanes(
                [s for _, s in lanes],
                rms_window=options.get("rms_window", DEFAULT_RMS_WINDOW),
                t_grid=options.get("t_grid"),
            )
        except Exception:  # one bad configuration: each task alone says which
            for i, _ in lanes:
                outcomes[i] = tasks[i]()
        else:
            share = wall / len(lanes)
            for j, (i, scenario) in enumerate(lanes):
                envelope = None if envelopes is None else envelopes[j]
                outcomes[i] = _streamed_outcome(
                    lambda s=scenario: s,
                    tasks[i].variant,
                    metrics[j],
                    envelope,
                    share,
                    n_steps=scenario.n_steps,
                )
    return [o for o in outcomes if o is not None]


def _run_planned(tasks: Sequence[_Task], outcomes: list[Outcome | None], at: Sequence[int]) -> None:
    """Tasks of one plan (:attr:`_Task.lanes`): their outcomes into ``outcomes[at[j]]``."""
    plan = tasks[0].lanes
    assert plan is not None
    options = tasks[0].options
    try:
        runs = plan.run(
            [t.variant.changes for t in tasks],
            rms_window=options.get("rms_window", DEFAULT_RMS_WINDOW),
            t_grid=options.get("t_grid"),
        )
    except Exception:  # the core refuses the call: each task alone says why
        for i, task in zip(at, tasks, strict=True):
            outcomes[i] = task()
        return
    share = runs.wall_s / max(runs.ran, 1)
    n_steps = tasks[0].base.n_steps
    for j, (i, task) in enumerate(zip(at, tasks, strict=True)):
        metrics = runs.metrics[j]
        if metrics is None:  # refused: the scenario's checks say why
            outcomes[i] = task()
            continue
        envelope = None if runs.envelope is None else runs.envelope[j]
        outcomes[i] = _streamed_outcome(
            task.scenario, task.variant, metrics, envelope, share, n_steps=n_steps
        )


def run_variants(
    base: Scenario,
    variants: Sequence[Variant],
    *,
    executor: Executor | None = None,
    progress: Progress | None = None,
    **options: Any,
) -> Results:
    """Run every variant of a base scenario.

    Parameters
    ----------
    base : Scenario
        The base scenario.
    variants : sequence of Variant
        The runs.
    executor : Executor, optional
        Where they run (default :class:`ThreadExecutor` on every CPU).
    progress : callable, optional
        ``progress(done, total)``.
    **options
        Passed to :func:`evaluate` (``plant``, a :class:`~omnictrl.run.plants.Plant`;
        ``timing_runs``, ``rms_window``, ``keep_result``, ``t_grid``, ``stream``).

    Returns
    -------
    Results
    """
    executor = executor or ThreadExecutor()
    plan = None
    if _lanes_apply(options):
        plan = plan_lanes(base, (k for v in variants for k in v.changes))
    tasks = [_Task(base, v, options, plan) for v in variants]
    outcomes = executor.map(_run_task, tasks, progress=progress, batch=_run_tasks)
    return Results(base=base, outcomes=tuple(outcomes))
