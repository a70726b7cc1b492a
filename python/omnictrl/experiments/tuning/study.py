"""Robust tuning: the gains that track best while the constraints hold on every robust sample.

A tuning study searches a box of scenario settings (:class:`TuneParam`, e.g.
``controller.k1`` in 0.1..10 on a log scale) for the values that minimise
one or more metrics (:class:`Objective`) of the closed loop, under a
constraint: on the nominal run **and** on every robust sample the initial
state lies inside the barrier set and every bound holds (the true errors
``|q - q_r| < b1``, ``|V - V_r| < b2`` and the controller's own; run status
``held``). With ``hold_rate=p`` a trial is feasible instead when the lower
end of the 95 % Wilson interval of its hold rate over the robust samples is
at least ``p``.

The robust samples are the Monte Carlo samples of
:mod:`omnictrl.experiments.montecarlo` (the true robot perturbed, the
controller keeping its nominal model), drawn once from the study's seed:
every trial sees the same samples (common random numbers), so two trials
differ only by their settings. A trial's objectives are the mean (or the
maximum) of each metric over its robust samples, or the nominal run's when
there are none.

The search is Optuna's: NSGA-II for several objectives, TPE for one or
several, CMA-ES for one. Each trial tells Optuna its constraint (the number
of runs that did not hold, or the hold rate's shortfall), which NSGA-II and
TPE steer by; CMA-ES, which reads no constraint, is told a penalised value.
Trials run in batches on an :class:`~omnictrl.experiments.engine.Executor`
(threads or a Dask cluster): the study's outcome depends on its
definition and seed, not on where the runs go. A study kept in a journal
file (``journal=``) can be resumed: it goes on with new trials, each
drawn by a sampler seeded with the number of trials already done, so none
is repeated.

Example
-------
>>> from omnictrl.experiments.tuning import parse_param, tune
>>> result = tune(  # doctest: +SKIP
...     "paper-tight",
...     params=[*parse_param("controller.k1=0.1:10"), *parse_param("controller.k2=0.05:50")],
...     robust=["plant.m=30%", "plant.Iv=30%", "initial.q=0.05"],
...     robust_samples=16,
...     trials=60,
...     seed=1,
... )
>>> result.best("rms_error_last_total")  # doctest: +SKIP
"""

from __future__ import annotations

import difflib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ConfigError
from ...scenario import Scenario, load_scenario
from ..controllers import CONTROLLERS
from ..engine import Executor, Outcome, ThreadExecutor, Variant, evaluate, run_variants
from ..montecarlo import check_variation, pin_model, sample_variant
from ..results import flat_metrics
from ..variations import Variation, parse_variation
from .result import TuneResult
from .scoring import TrialScore, score_trial
from .spec import (
    AGGREGATES,
    CMAES_PENALTY,
    MAX_ROBUST_SAMPLES,
    MAX_TRIALS,
    NSGA2_POPULATION,
    SAMPLERS,
    SUMMARY_METRICS,
    Objective,
    TuneDefinition,
    TuneParam,
    check_int,
    check_start,
    hold_columns,
    parse_objective,
    parse_param,
    summary_columns,
    trial_changes,
)

if TYPE_CHECKING:
    import optuna

__all__ = [
    "STUDY_NAME",
    "TunePlan",
    "load_tune",
    "plan_tune",
    "require_optuna",
    "tune",
]

#: The name of the study in its Optuna journal.
STUDY_NAME = "omnictrl-tune"


def _metric_names(base: Scenario) -> list[str]:
    """The scalar metrics a run of ``base`` gives (from a run of a few steps)."""
    probe = base.with_values({"sim.duration": 20 * base.sim.dt})
    outcome = evaluate(probe)
    if outcome.metrics is None:
        raise ConfigError(
            f"scenario: the base scenario does not run ({outcome.status}: {outcome.note}); "
            "tuning starts from a scenario that runs",
            "scenario",
        )
    return [
        k
        for k, v in flat_metrics(outcome.metrics).items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    ]


def _check_params(base: Scenario, params: Sequence[TuneParam]) -> None:
    """Raise ConfigError unless every parameter names a numeric field of ``base``, once."""
    if not params:
        raise ConfigError("param: give at least one parameter to tune (FIELD=LO:HI)", "param")
    raw = base.to_dict()
    names = [p.name for p in params]
    tuned = {p.field for p in params}
    for p in params:
        if names.count(p.name) > 1:
            raise ConfigError(f"param {p.name}: given twice", "param")
        if p.component is not None and p.field in names:
            raise ConfigError(
                f"param {p.name}: {p.field} is tuned whole and per component", "param"
            )
        section, _, key = p.field.partition(".")
        table = raw.get("plant" if section == "model" and "model" not in raw else section)
        if not isinstance(table, dict) or key not in table:
            base.with_values({p.field: 0.0})  # the loader names it, with the nearest name
            raise ConfigError(f"param {p.field}: no such field", "param")
        value = table[key]
        number = isinstance(value, int | float) and not isinstance(value, bool)
        vector = (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        )
        if not (number or vector):
            raise ConfigError(
                f"param {p.field}: {value!r} is not a number or a 3-vector; only those are tuned",
                "param",
            )
        if p.component is not None and not vector:
            raise ConfigError(f"param {p.name}: {p.field} is a number, not a 3-vector", "param")
        if isinstance(value, int) and not isinstance(value, bool) and not number:
            raise ConfigError(f"param {p.field}: not a real number", "param")
    # each end of a range must be a value the field allows (a scenario that is invalid
    # for another reason at some values, such as an initial state outside the barrier
    # set at high gains, is an infeasible trial, not an error of the command)
    for end in ("low", "high"):
        values = {p.name: getattr(p, end) for p in params}
        try:
            base.with_values(trial_changes(params, values, base))
        except ConfigError as exc:
            own = [e for e in exc.errors if e.field in tuned]
            if own:
                raise ConfigError(
                    f"param {own[0].field}: the range's {end} end is not allowed: {own[0].message}",
                    "param",
                ) from None


def _check_objectives(objectives: Sequence[Objective], names: Sequence[str]) -> None:
    if not objectives:
        raise ConfigError("objective: give at least one objective", "objective")
    seen: set[str] = set()
    for obj in objectives:
        if obj.metric in seen:
            raise ConfigError(f"objective {obj.metric}: given twice", "objective")
        seen.add(obj.metric)
        if obj.metric not in names:
            close = difflib.get_close_matches(obj.metric, names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            shown = ", ".join(
                n
                for n in names
                if n in SUMMARY_METRICS or n.startswith(("rms_error_last_", "iae_"))
            )
            raise ConfigError(
                f"objective {obj.metric}: not a metric{hint} (e.g. {shown})", "objective"
            )


def _sampler(definition: TuneDefinition, n_done: int) -> optuna.samplers.BaseSampler:
    """The study's sampler, seeded by its seed, its definition and the trials already done.

    The definition enters the seed so that two studies of one seed that
    differ otherwise (a screen and the study it starts) do not draw the same
    first points; the robust samples depend on the seed alone, so such
    studies share them.
    """
    import hashlib
    import json

    import optuna

    text = json.dumps(definition.to_dict(), sort_keys=True)
    key = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")
    seed = int(np.random.SeedSequence([definition.seed, n_done, key]).generate_state(1)[0])

    if definition.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=NSGA2_POPULATION, seed=seed)
    if definition.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    if definition.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)


def _distribution(p: TuneParam) -> optuna.distributions.FloatDistribution:
    import optuna

    return optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)


def _open_study(definition: TuneDefinition, journal: Path | None, *, resume: bool) -> optuna.Study:
    import optuna

    storage: Any
    if journal is None:
        storage = optuna.storages.InMemoryStorage()
    else:
        from optuna.storages.journal import JournalFileBackend

        storage = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    name = STUDY_NAME
    directions = [o.direction for o in definition.objectives]
    if resume:
        try:
            study = optuna.load_study(study_name=name, storage=storage)
        except KeyError:
            raise ConfigError(f"resume: {journal} holds no tuning study", "resume") from None
        n_done = len(study.trials)
        study.sampler = _sampler(definition, n_done)
        return study
    return optuna.create_study(
        study_name=name,
        storage=storage,
        directions=directions,
        sampler=_sampler(definition, 0),
    )


def plan_tune(
    scenario: Scenario | str | Path,
    *,
    params: Sequence[TuneParam | str],
    objectives: Sequence[Objective | str] = ("rms_error_last_total",),
    robust: Sequence[Variation | str] = (),
    robust_samples: int | None = None,
    trials: int = 50,
    seed: int = 0,
    hold_rate: float | None = None,
    sampler: str = "auto",
    aggregate: str = "mean",
    batch: int | None = None,
    start: Sequence[Mapping[str, Any]] = (),
    references: bool = True,
    overrides: Sequence[str] = (),
) -> TunePlan:
    """Check a tuning study and draw its robust samples: everything but running it.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The base scenario (loaded, a built-in name or a file); its values
        are the starting point and, with ``references``, the "as given"
        entry of the report (the paper's gains for the built-in scenarios).
    params : sequence of TuneParam or str
        What is searched (strings as :func:`parse_param` reads them).
    objectives : sequence of Objective or str, optional
        What is minimised (strings as :func:`parse_objective` reads them);
        default the last-window RMS tracking error.
    robust : sequence of Variation or str, optional
        Perturbations of the robust samples, in the ``--vary`` syntax of a
        Monte Carlo study (``"plant.m=30%"``).
    robust_samples : int, optional
        Robust samples per trial, 0..10000 (default 16 when ``robust`` is
        given, else 0: the nominal run alone).
    trials : int, optional
        Trials the study has when it ends (with ``resume``, counting the
        trials already in the journal), 1..100000.
    seed : int, optional
        Seed of the robust samples and of the sampler, 0..2**63 - 1.
    hold_rate : float, optional
        In (0, 1]: a trial is feasible when the Wilson lower bound of its
        hold rate over the robust samples is at least this; default: every
        run must hold.
    sampler : {"auto", "tpe", "cmaes", "nsga2", "random"}, optional
        ``auto``: NSGA-II for several objectives, TPE for one. CMA-ES takes
        one objective and no constraint function: an infeasible trial is
        told a value behind every feasible one.
    aggregate : {"mean", "max"}, optional
        How an objective is reduced over the robust samples (``max``: the
        worst sample).
    batch : int, optional
        Trials asked of the sampler and run at once, 1..1024 (default
        enough for about 16 runs per batch); part of the study's definition.
    start : sequence of Mapping, optional
        Points tried first, each mapping every parameter name to a value in
        its range (a row of an earlier study's ``trials.csv`` will do): a
        warm start from a cheaper study; part of the study's definition.
    references : bool, optional
        Also run the base scenario as given and the baselines of
        :data:`~omnictrl.experiments.controllers.CONTROLLERS` on the same
        samples, for the report.
    Returns
    -------
    TunePlan

    Raises
    ------
    ConfigError
        For an invalid scenario, parameter, objective, perturbation or
        argument (field ``param``, ``objective``, ``robust``, ``trials``,
        ...).
    ImportError
        If Optuna is not installed (before anything is checked or run).
    """
    require_optuna()
    base = (
        scenario.with_overrides(overrides)
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=overrides)
    )
    params = tuple(
        p for item in params for p in (parse_param(item) if isinstance(item, str) else [item])
    )
    objectives = tuple(parse_objective(o) if isinstance(o, str) else o for o in objectives)
    try:
        robust = tuple(parse_variation(v) if isinstance(v, str) else v for v in robust)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("variation", "robust", 1), "robust") from None
    trials = check_int(trials, "trials", low=1, high=MAX_TRIALS)
    seed = check_int(seed, "seed", low=0, high=2**63 - 1)
    if robust_samples is None:
        robust_samples = 16 if robust else 0
    robust_samples = check_int(robust_samples, "robust_samples", low=0, high=MAX_ROBUST_SAMPLES)
    if hold_rate is not None and not (
        isinstance(hold_rate, int | float) and 0.0 < float(hold_rate) <= 1.0
    ):
        raise ConfigError(f"hold_rate {hold_rate!r}: allowed range: (0, 1]", "hold_rate")
    if hold_rate is not None and robust_samples == 0:
        raise ConfigError("hold_rate: needs robust samples (robust_samples >= 1)", "hold_rate")
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler {sampler!r}: allowed values: {', '.join(SAMPLERS)}", "sampler")
    if aggregate not in AGGREGATES:
        raise ConfigError(
            f"aggregate {aggregate!r}: allowed values: {', '.join(AGGREGATES)}", "aggregate"
        )
    _check_params(base, params)
    _check_objectives(objectives, _metric_names(base))
    if sampler == "auto":
        sampler = "nsga2" if len(objectives) > 1 else "tpe"
    if sampler == "cmaes" and len(objectives) > 1:
        raise ConfigError("sampler cmaes: takes one objective (use nsga2 or tpe)", "sampler")
    pinned = pin_model(base)
    tuned = {p.field for p in params}
    for variation in robust:
        check_variation(pinned, variation)
        if variation.field in tuned:
            raise ConfigError(f"robust {variation.field}: also tuned (--param)", "robust")
    if batch is None:
        batch = max(1, 16 // (robust_samples + 1))
    batch = check_int(batch, "batch", low=1, high=1024)
    definition = TuneDefinition(
        scenario=base.name,
        scenario_toml=base.to_toml(),
        params=params,
        objectives=objectives,
        robust=robust,
        robust_samples=robust_samples,
        seed=seed,
        hold_rate=None if hold_rate is None else float(hold_rate),
        sampler=sampler,
        aggregate=aggregate,
        batch=batch,
        start=check_start(start, params),
    )
    samples = tuple(
        sample_variant(pinned, robust, seed=seed, index=i) for i in range(robust_samples)
    )
    return TunePlan(
        definition=definition,
        base=base,
        pinned=pinned,
        samples=samples,
        trials=trials,
        references=references,
    )


def require_optuna() -> None:
    """Raise an ImportError saying how to install Optuna, if it is missing."""
    try:
        import optuna  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            "tuning needs Optuna: pip install 'omnictrl[studies]' (or optuna>=5)"
        ) from exc


def tune(
    scenario: Scenario | str | Path,
    params: Sequence[TuneParam | str],
    *,
    executor: Executor | None = None,
    journal: Path | None = None,
    resume: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
    **options: Any,
) -> TuneResult:
    """Tune a scenario's settings for the best tracking with the constraints held.

    :func:`plan_tune` followed by :meth:`TunePlan.run`.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The base scenario.
    params : sequence of TuneParam or str
        What is searched: :class:`TuneParam` or the ``--param`` texts of
        :func:`parse_param` (``"controller.k1=0.1:10"``, ranges in the
        field's unit).
    executor : Executor, optional
        Where the runs go (default threads on every CPU).
    journal : Path, optional
        Optuna journal file that keeps the study (default: in memory).
    resume : bool, optional
        Go on with the study in ``journal``.
    progress : callable, optional
        ``progress(done, total, best)`` after each batch of trials.
    **options
        The other arguments of :func:`plan_tune` (``objectives``, ``robust``,
        ``robust_samples``, ``trials``, ``seed``, ``hold_rate``, ``sampler``,
        ``aggregate``, ``batch``, ``start``, ``references``, ``overrides``).

    Returns
    -------
    TuneResult
    """
    plan = plan_tune(scenario, params=params, **options)
    return plan.run(executor=executor, journal=journal, resume=resume, progress=progress)


@dataclass(frozen=True)
class TunePlan:
    """A checked tuning study, ready to run (:func:`plan_tune` makes one).

    Attributes
    ----------
    definition : TuneDefinition
        What defines the study.
    base : Scenario
        The base scenario as given.
    pinned : Scenario
        The base with its nominal model written out (every run's base).
    samples : tuple of Variant
        The robust samples, the same for every trial.
    trials : int
        Trials the study has when it ends.
    references : bool
        Whether the base as given and the baselines are run on the samples too.
    """

    definition: TuneDefinition
    base: Scenario
    pinned: Scenario
    samples: tuple[Variant, ...]
    trials: int
    references: bool = True

    def _run(
        self, changes_of: Sequence[tuple[str, Mapping[str, Any]]], executor: Executor | None
    ) -> list[list[Outcome]]:
        """Nominal run and robust samples of each (label, changes), on the executor.

        The nominal runs take the logged path, as ``omnictrl run`` does, so
        that a Pareto scenario reproduces its trial's nominal metrics bit for
        bit; the samples stream their metrics in the core (equal to 1e-15).
        """
        nominal = [Variant(f"{label} nominal", changes=changes) for label, changes in changes_of]
        samples = [
            Variant(f"{label} sample {s.label}", changes={**s.changes, **changes})
            for label, changes in changes_of
            for s in self.samples
        ]
        first = run_variants(self.pinned, nominal, executor=executor, stream=False).outcomes
        rest = run_variants(self.pinned, samples, executor=executor).outcomes if samples else ()
        per = len(self.samples)
        return [[first[i], *rest[i * per : (i + 1) * per]] for i in range(len(changes_of))]

    def _score(self, outcomes: Sequence[Outcome]) -> TrialScore:
        return score_trial(
            outcomes[0],
            outcomes[1:],
            objectives=self.definition.objectives,
            aggregate=self.definition.aggregate,
            hold_rate=self.definition.hold_rate,
        )

    def run(
        self,
        *,
        executor: Executor | None = None,
        journal: Path | None = None,
        resume: bool = False,
        progress: Callable[[int, int, str], None] | None = None,
    ) -> TuneResult:
        """Run the study's trials, then the references.

        Parameters
        ----------
        executor : Executor, optional
            Where the runs go (default threads on every CPU).
        journal : Path, optional
            Optuna journal file that keeps the study (default: in memory).
        resume : bool, optional
            Go on with the study in ``journal``, which must have this definition.
        progress : callable, optional
            ``progress(done, total, best)`` after each batch of trials.

        Returns
        -------
        TuneResult

        Raises
        ------
        ConfigError
            With field ``resume`` when ``journal`` holds no study or one defined otherwise.
        """
        import optuna

        started = time.perf_counter()
        definition = self.definition
        objectives = definition.objectives
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = _open_study(definition, journal, resume=resume)
        if resume:
            stored = study.user_attrs.get("definition")
            if stored != definition.to_dict():
                differ = sorted(
                    k for k, v in definition.to_dict().items() if (stored or {}).get(k) != v
                )
                raise ConfigError(
                    f"resume: the study in {journal} was defined otherwise "
                    f"({', '.join(differ) or 'unknown'} differ); give the same command",
                    "resume",
                )
            running = (optuna.trial.TrialState.RUNNING,)
            for stale in study.get_trials(deepcopy=False, states=running):
                study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
        else:
            study.set_user_attr("definition", definition.to_dict())
            for point in definition.start:
                study.enqueue_trial(point)
        distributions = {p.name: _distribution(p) for p in definition.params}
        done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
        cmaes = definition.sampler == "cmaes"
        while done < self.trials:
            asked = [
                study.ask(distributions) for _ in range(min(definition.batch, self.trials - done))
            ]
            changes = [
                (f"trial {t.number}", trial_changes(definition.params, t.params, self.pinned))
                for t in asked
            ]
            for trial, outcomes in zip(asked, self._run(changes, executor), strict=True):
                _tell(study, trial, self._score(outcomes), cmaes=cmaes)
            done += len(asked)
            if progress is not None:
                progress(done, self.trials, _best_text(study, objectives))
        refs: list[dict[str, Any]] = []
        if self.references:
            specs = [("as given", "base", {})] + [
                (spec.name, spec.kind, spec.changes())
                for spec in CONTROLLERS.values()
                if spec.kind == "baseline"
            ]
            ran = self._run([(label, changes) for label, _, changes in specs], executor)
            for (label, kind, _), outcomes in zip(specs, ran, strict=True):
                refs.append(_reference_row(label, kind, self._score(outcomes), objectives))
        return TuneResult(
            definition=definition,
            base=self.base,
            pinned=self.pinned,
            trials_requested=self.trials,
            study=study,
            references=tuple(refs),
            elapsed_s=time.perf_counter() - started,
            executor=_where(executor),
        )


def _where(executor: Executor | None) -> str:
    """Where the runs went, in a few words (``"2 threads"``, ``"Dask, 4 workers ..."``)."""
    chosen = executor if executor is not None else ThreadExecutor()
    describe = getattr(chosen, "describe", None)
    return str(describe()) if callable(describe) else type(chosen).__name__


def _tell(study: optuna.Study, trial: optuna.Trial, score: TrialScore, *, cmaes: bool) -> None:
    """Record a trial's score (its attributes, then its values)."""
    if not cmaes:  # CMA-ES reads no constraint: it is told a penalised value below
        trial.set_constraint("hold", score.violation)
    trial.set_user_attr("feasible", score.feasible)
    trial.set_user_attr("held", score.held)
    trial.set_user_attr("n", score.n)
    trial.set_user_attr("hold_low", score.hold_low)
    trial.set_user_attr("nominal_status", score.nominal_status)
    trial.set_user_attr("nominal", score.nominal_metrics)
    trial.set_user_attr("summary", score.summary)
    trial.set_user_attr("statuses", score.statuses)
    trial.set_user_attr("note", score.note)
    trial.set_user_attr("objectives", list(score.objectives))
    values = list(score.objectives)
    if cmaes and not score.feasible:
        values = [CMAES_PENALTY * (1.0 + score.violation) + min(abs(values[0]), 1e6)]
    elif cmaes and not math.isfinite(values[0]):
        values = [CMAES_PENALTY]
    study.tell(trial, values)


def _best_text(study: optuna.Study, objectives: Sequence[Objective]) -> str:
    """The best feasible value of each objective so far, as a short text."""
    import optuna

    best: list[float | None] = [None] * len(objectives)
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        if not t.user_attrs.get("feasible"):
            continue
        for i, (obj, v) in enumerate(zip(objectives, t.user_attrs["objectives"], strict=True)):
            current = best[i]
            if current is None or obj.better(v, current):
                best[i] = v
    if all(b is None for b in best):
        return "no feasible trial yet"
    return ", ".join(
        f"{o.metric} {'–' if b is None else f'{b:.4g}'}"
        for o, b in zip(objectives, best, strict=True)
    )


def _reference_row(
    label: str, kind: str, score: TrialScore, objectives: Sequence[Objective]
) -> dict[str, Any]:
    row: dict[str, Any] = {"label": label, "kind": kind}
    row.update({o.metric: v for o, v in zip(objectives, score.objectives, strict=True)})
    row.update(hold_columns(score.feasible, score.held, score.n, score.hold_low))
    row.update(summary_columns(score.summary))
    row["nominal_status"] = score.nominal_status
    row["note"] = score.note
    return row


def load_tune(folder: Path) -> TuneResult:
    """Reopen a finished study from its output folder (``omnictrl tune --out DIR``).

    Reads ``tune.json`` (the definition), ``study.journal`` (every trial)
    and ``references.csv``; nothing is run again except a check of the
    definition (a few steps of the base scenario).

    Parameters
    ----------
    folder : Path
        The study's output folder.

    Returns
    -------
    TuneResult
        As :func:`tune` returned it (its ``elapsed_s`` and ``executor`` as
        recorded).

    Raises
    ------
    ConfigError
        With field ``"folder"`` when the folder does not hold a finished study.
    """
    import json

    import optuna
    from optuna.storages.journal import JournalFileBackend

    folder = Path(folder)
    try:
        recorded = json.loads((folder / "tune.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(
            f"folder {folder}: holds no finished tuning study ({exc})", "folder"
        ) from None
    journal = folder / "study.journal"
    if not journal.is_file():
        raise ConfigError(f"folder {folder}: holds no study.journal", "folder")
    base = Scenario.from_toml(recorded["scenario_toml"], source=str(folder / "tune.json"))
    plan = plan_tune(
        base,
        params=recorded["params"],
        objectives=recorded["objectives"],
        robust=recorded["robust"],
        robust_samples=recorded["robust_samples"],
        trials=recorded["trials"],
        seed=recorded["seed"],
        hold_rate=recorded["hold_rate"],
        sampler=recorded["sampler"],
        aggregate=recorded["aggregate"],
        batch=recorded["batch"],
        start=recorded["start"],
    )
    storage = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
    references: tuple[dict[str, Any], ...] = ()
    if (folder / "references.csv").is_file():
        import pandas as pd

        try:
            frame = pd.read_csv(folder / "references.csv", keep_default_na=False, na_values=[""])
        except pd.errors.EmptyDataError:  # a study run without references
            frame = pd.DataFrame()
        references = tuple(frame.to_dict(orient="records"))
    return TuneResult(
        definition=plan.definition,
        base=plan.base,
        pinned=plan.pinned,
        trials_requested=recorded["trials"],
        study=study,
        references=references,
        elapsed_s=float(recorded["elapsed_s"]),
        executor=str(recorded["executor"]),
    )
