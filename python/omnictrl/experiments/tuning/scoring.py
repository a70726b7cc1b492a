"""How a trial is scored: its objectives over the robust samples, and whether it is feasible."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...analysis.stats import wilson_interval
from ..engine import Outcome
from ..results import flat_metrics
from .spec import SUMMARY_METRICS, Objective

__all__ = ["TrialScore", "score_trial"]


@dataclass(frozen=True)
class TrialScore:
    """What a trial's runs give.

    Attributes
    ----------
    objectives : tuple of float
        Each objective over the robust samples (±inf when none ran).
    feasible : bool
        Whether the trial meets the study's hold rule.
    violation : float
        The constraint told to Optuna, <= 0 when feasible: the number of
        runs that did not hold, or the shortfall of the Wilson lower bound.
    held, n : int
        Scored runs that held, and scored runs.
    hold_low : float
        95 % Wilson lower bound of ``held / n``.
    nominal_status : str
        The nominal run's status.
    nominal_metrics : dict of str to float
        The nominal run's scalar metrics (what its Pareto scenario reproduces).
    summary : dict of str to float
        :data:`~omnictrl.experiments.tuning.spec.SUMMARY_METRICS` over the samples.
    statuses : dict of str to int
        Scored runs per status.
    note : str
        The first run that did not hold, with its note; ``""`` if all held.
    """

    objectives: tuple[float, ...]
    feasible: bool
    violation: float
    held: int
    n: int
    hold_low: float
    nominal_status: str
    nominal_metrics: dict[str, float]
    summary: dict[str, float]
    statuses: dict[str, int]
    note: str


def _reduce(values: Sequence[float], how: str) -> float:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return math.nan
    if how == "max":
        return max(finite)
    if how == "min":
        return min(finite)
    return float(np.mean(finite))


def score_trial(
    nominal: Outcome,
    samples: Sequence[Outcome],
    *,
    objectives: Sequence[Objective],
    aggregate: str,
    hold_rate: float | None = None,
) -> TrialScore:
    """Score one trial from its nominal run and its robust samples.

    Parameters
    ----------
    nominal : Outcome
        The trial's run on the nominal scenario.
    samples : sequence of Outcome
        Its runs on the robust samples (may be empty: the nominal run is then scored).
    objectives : sequence of Objective
        What is scored.
    aggregate : {"mean", "max"}
        How each objective is reduced over the samples (``max``: the worst).
    hold_rate : float, optional
        Feasible when the Wilson lower bound of the hold rate over the samples
        is at least this; default: every run, the nominal one included, held.

    Returns
    -------
    TrialScore
        An objective over samples none of which ran is +inf (-inf when maximised).
    """
    scored = list(samples) if samples else [nominal]
    flats = [flat_metrics(o.metrics) for o in scored]
    values = []
    for obj in objectives:
        column = [float(f.get(obj.metric, math.nan)) for f in flats]
        how = aggregate
        if aggregate == "max" and obj.direction == "maximize":
            how = "min"  # the worst sample of a metric to maximise
        v = _reduce(column, how)
        worst = math.inf if obj.direction == "minimize" else -math.inf
        values.append(v if math.isfinite(v) else worst)
    held = sum(o.held for o in scored)
    n = len(scored)
    low = wilson_interval(held, n)[0]
    if hold_rate is None:
        failing = (n - held) + (0 if nominal.held else 1) * bool(samples)
        violation = float(failing)
        feasible = failing == 0
    else:
        violation = hold_rate - low
        feasible = violation <= 0.0
    summary = {
        key: _reduce([float(f.get(key, math.nan)) for f in flats], how)
        for key, (how, _) in SUMMARY_METRICS.items()
    }
    statuses: dict[str, int] = {}
    for o in scored:
        statuses[o.status] = statuses.get(o.status, 0) + 1
    first = next((o for o in [nominal, *samples] if not o.held), None)
    note = "" if first is None else f"{first.label} ({first.status}): {first.note}"
    return TrialScore(
        objectives=tuple(values),
        feasible=feasible,
        violation=violation,
        held=held,
        n=n,
        hold_low=low,
        nominal_status=nominal.status,
        nominal_metrics={
            k: float(v)
            for k, v in flat_metrics(nominal.metrics).items()
            if isinstance(v, int | float) and not isinstance(v, bool)
        },
        summary=summary,
        statuses=statuses,
        note=note,
    )


# ----------------------------------------------------------------------------
# the study
# ----------------------------------------------------------------------------
