"""The outcome of a tuning study: its trials, its Pareto front, its references.

A :class:`TuneResult` is data: it writes no file and draws no figure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ConfigError
from ...scenario import Scenario
from .spec import (
    SUMMARY_METRICS,
    Objective,
    TuneDefinition,
    hold_columns,
    trial_changes,
)

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["IMPORTANCE_QUANTILE", "MIN_IMPORTANCE_TRIALS", "TuneResult", "pareto_mask"]

#: The share of the best feasible trials the parameters' importance is about.
IMPORTANCE_QUANTILE = 0.2
#: Fewest feasible trials for an importance estimate.
MIN_IMPORTANCE_TRIALS = 10


def pareto_mask(values: np.ndarray, directions: Sequence[str]) -> np.ndarray:
    """Which rows of ``values`` no other row dominates (equal rows do not dominate each other).

    Parameters
    ----------
    values : ndarray, shape (n_trials, n_objectives)
        The objectives of each trial.
    directions : sequence of {"minimize", "maximize"}
        One per objective.

    Returns
    -------
    ndarray of bool, shape (n_trials,)
    """
    signed = values * np.array([1.0 if d == "minimize" else -1.0 for d in directions])
    n = len(signed)
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        no_worse = np.all(signed <= signed[i], axis=1)
        better = np.any(signed < signed[i], axis=1)
        if np.any(no_worse & better):
            keep[i] = False
    return keep


# ----------------------------------------------------------------------------
# results
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    definition : TuneDefinition
        What defines the study.
    base : Scenario
        The base scenario as given.
    pinned : Scenario
        The base scenario with its nominal model written out: every trial's
        scenario is it with the trial's values (:meth:`scenario`).
    trials_requested : int
        The study's length.
    study : optuna.Study
        The Optuna study (every trial, its parameters and attributes).
    references : tuple of dict
        The base scenario as given and the baselines on the same samples:
        one row each (``label``, ``kind``, the objectives, ``feasible``,
        ``held``, ``n``, ``hold_rate``, ``hold_rate_low``, the summary
        metrics).
    elapsed_s : float
        Wall time of this call, s.
    executor : str
        Where the runs went (``"2 threads"``).
    """

    definition: TuneDefinition
    base: Scenario
    pinned: Scenario
    trials_requested: int
    study: Any = field(repr=False)
    references: tuple[dict[str, Any], ...] = ()
    elapsed_s: float = 0.0
    executor: str = "ThreadExecutor"

    @property
    def objectives(self) -> tuple[Objective, ...]:
        """The objectives."""
        return self.definition.objectives

    def to_pandas(self) -> pd.DataFrame:
        """One row per finished trial: its number, parameters, objectives, feasibility.

        Returns
        -------
        pandas.DataFrame
            ``trial``, one column per parameter (:attr:`TuneParam.name`),
            one per objective (aggregated over the robust samples),
            ``feasible``, ``held``, ``n``, ``hold_rate``, ``hold_rate_low``
            (95 % Wilson lower bound), the summary metrics
            (``mean_rms_error_last_total``, ...), ``nominal_status``, the
            nominal run's value of each objective (``nominal_<metric>``),
            ``pareto`` and ``note`` (the first run that did not hold).
        """
        import optuna
        import pandas as pd

        rows = []
        for t in self.study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
            attrs = t.user_attrs
            row: dict[str, Any] = {"trial": t.number}
            row.update({p.name: t.params[p.name] for p in self.definition.params})
            row.update(
                {o.metric: v for o, v in zip(self.objectives, attrs["objectives"], strict=True)}
            )
            row.update(
                hold_columns(attrs["feasible"], attrs["held"], attrs["n"], attrs["hold_low"])
            )
            row.update({f"{SUMMARY_METRICS[k][0]}_{k}": v for k, v in attrs["summary"].items()})
            row["nominal_status"] = attrs["nominal_status"]
            nominal = attrs["nominal"]
            row.update(
                {f"nominal_{o.metric}": nominal.get(o.metric, math.nan) for o in self.objectives}
            )
            row["note"] = attrs["note"]
            rows.append(row)
        frame = pd.DataFrame(rows)
        if frame.empty:
            return frame
        frame["pareto"] = False
        feasible = frame["feasible"].to_numpy(dtype=bool)
        if feasible.any():
            values = frame.loc[feasible, [o.metric for o in self.objectives]].to_numpy(float)
            mask = pareto_mask(values, [o.direction for o in self.objectives])
            frame.loc[frame.index[feasible][mask], "pareto"] = True
        return frame

    def front(self) -> pd.DataFrame:
        """The feasible trials no other feasible trial beats on every objective.

        Returns
        -------
        pandas.DataFrame
            The rows of :meth:`to_pandas` on the front, sorted by the first
            objective; empty when no trial is feasible.
        """
        frame = self.to_pandas()
        if frame.empty:
            return frame
        front = frame[frame["pareto"]]
        ascending = self.objectives[0].direction == "minimize"
        return front.sort_values(self.objectives[0].metric, ascending=ascending).reset_index(
            drop=True
        )

    def best(self, objective: str | None = None) -> dict[str, Any]:
        """The feasible trial best on one objective.

        Parameters
        ----------
        objective : str, optional
            A metric of :attr:`objectives` (default the first).

        Returns
        -------
        dict
            The trial's row of :meth:`to_pandas`, with ``"scenario"``: its
            runnable :class:`~omnictrl.Scenario`.

        Raises
        ------
        ConfigError
            If ``objective`` is not one of the study's, or no trial is feasible.
        """
        names = [o.metric for o in self.objectives]
        metric = objective or names[0]
        if metric not in names:
            raise ConfigError(
                f"objective {metric!r}: not an objective of this study ({', '.join(names)})",
                "objective",
            )
        front = self.front()
        if front.empty:
            raise ConfigError("best: no trial is feasible", "best")
        obj = self.objectives[names.index(metric)]
        index = front[metric].idxmin() if obj.direction == "minimize" else front[metric].idxmax()
        row = front.loc[index].to_dict()
        row["scenario"] = self.scenario(int(row["trial"]))
        return row

    def scenario(self, trial: int) -> Scenario:
        """The runnable scenario of a trial: the base with the trial's values.

        Parameters
        ----------
        trial : int
            The trial's number.

        Returns
        -------
        Scenario
            Named ``<base>-trial<N>``; ``omnictrl run`` on its TOML gives the
            trial's nominal metrics.
        """
        values = self.study.trials[trial].params
        changes = trial_changes(self.definition.params, values, self.pinned)
        described = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        return self.pinned.with_values(
            {
                **changes,
                "name": f"{self.base.name}-trial{trial}",
                "description": f"{self.base.name} tuned (trial {trial}): {described}",
            }
        )

    def references_frame(self) -> pd.DataFrame:
        """The base scenario as given and the baselines, on the same samples."""
        import pandas as pd

        return pd.DataFrame(list(self.references))

    def n_feasible(self) -> int:
        """Number of feasible trials."""
        frame = self.to_pandas()
        return 0 if frame.empty else int(frame["feasible"].sum())

    def definition_dict(self) -> dict[str, Any]:
        """The definition, with the length, version, timing and command."""
        from ..._version import __version__

        n = len(self.to_pandas())
        return {
            "omnictrl_version": __version__,
            **self.definition.to_dict(),
            "trials": self.trials_requested,
            "trials_done": n,
            "feasible": self.n_feasible(),
            "elapsed_s": self.elapsed_s,
            "executor": self.executor,
            "command": self.definition.command(self.trials_requested),
        }

    def importances(self) -> dict[str, dict[str, float]]:
        """How much each parameter matters to reach the best feasible trials (PED-ANOVA).

        Optuna's PED-ANOVA evaluator over the feasible trials: for each
        objective, the share of each parameter in what sets the best fifth of
        the trials apart from the rest (deterministic, no model fit); empty
        with fewer than :data:`MIN_IMPORTANCE_TRIALS` feasible trials or one
        parameter.

        Returns
        -------
        dict
            Objective metric -> parameter name -> importance (summing to 1).
        """
        import optuna

        feasible = [
            t
            for t in self.study.get_trials(
                deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)
            )
            if t.user_attrs.get("feasible")
            and all(math.isfinite(v) for v in t.user_attrs["objectives"])
        ]
        if len(feasible) < MIN_IMPORTANCE_TRIALS or len(self.definition.params) < 2:
            return {}
        import warnings

        sub = optuna.create_study(directions=[o.direction for o in self.objectives])
        sub.add_trials(feasible)
        out: dict[str, dict[str, float]] = {}
        for i, obj in enumerate(self.objectives):
            evaluator = optuna.importance.PedAnovaImportanceEvaluator(
                target_quantile=IMPORTANCE_QUANTILE
            )
            sign = 1.0 if obj.direction == "minimize" else -1.0  # the evaluator minimises
            with warnings.catch_warnings():  # it warns that a target is minimised, as meant
                warnings.simplefilter("ignore", UserWarning)
                values = optuna.importance.get_param_importances(
                    sub, evaluator=evaluator, target=lambda t, i=i, sign=sign: sign * t.values[i]
                )
            out[obj.metric] = {k: float(v) for k, v in values.items()}
        return out

    def comparison(self) -> pd.DataFrame:
        """The best feasible trial of each objective beside the references, on the same samples.

        Returns
        -------
        pandas.DataFrame
            One row per entry: ``label``, ``kind`` (``tuned``, ``base``,
            ``baseline``), the objectives, ``hold_rate``, ``feasible`` and the
            summary metrics.
        """
        import pandas as pd

        rows: list[dict[str, Any]] = []
        front = self.front()
        if not front.empty:
            for obj in self.objectives:
                best = self.best(obj.metric)
                row = {k: best[k] for k in front.columns if k in best}
                row["label"] = f"tuned, best {obj.metric} (trial {int(best['trial'])})"
                row["kind"] = "tuned"
                rows.append(row)
        rows += [dict(r) for r in self.references]
        return pd.DataFrame(rows)
