"""Running several controllers on the same scenario and comparing them.

:func:`compare` runs every selected controller of the registry
(:mod:`omnictrl.experiments.controllers`) on one scenario, on the
experiment engine: each controller is a variant (typed ``[controller]``
changes), validated, timed, scored with the one metrics module and
classified with the one status vocabulary. A controller that is refused or
fails gets a status and a note, not an exception. Every controller closes
its loop on the same :class:`~omnictrl.run.plants.Plant` (the core's
rigid-body model unless told otherwise). The result is data: it writes no
file and draws no figure (the report layer above writes its
``comparison.csv``, ``comparison.parquet``, ``comparison.md``, three
overlay figures and ``report.html``).

Example
-------
>>> import omnictrl
>>> result = omnictrl.compare(  # doctest: +SKIP
...     "paper-tight", ["blf-dsc", "no-aux", "computed-torque"]
... )
>>> result.to_frame()  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..analysis.metrics import DEFAULT_RMS_WINDOW
from ..errors import ConfigError
from ..run.plants import RIGID_BODY, Plant, as_plant
from ..scenario import Scenario, load_scenario
from .controllers import ControllerSpec, resolve_controllers
from .engine import Executor, Outcome, Results, ThreadExecutor, Variant, run_variants

if TYPE_CHECKING:
    import pandas as pd

    from ..run.simulate import SimResult

__all__ = [
    "ComparisonResult",
    "ControllerRun",
    "compare",
    "run_controller",
]


@dataclass(frozen=True)
class ControllerRun:
    """One controller's run on the comparison's scenario.

    Attributes
    ----------
    spec : ControllerSpec
        The controller.
    outcome : Outcome
        What the engine gave (status, note, metrics, trajectory, timing).
    """

    spec: ControllerSpec
    outcome: Outcome = field(repr=False)

    @property
    def name(self) -> str:
        """The controller's registry name."""
        return self.spec.name

    @property
    def status(self) -> str:
        """One of :data:`omnictrl.analysis.claims.STATUSES`."""
        return self.outcome.status

    @property
    def note(self) -> str:
        """Why it did not hold, with the time (``""`` when it held)."""
        return self.outcome.note

    @property
    def metrics(self) -> dict[str, Any] | None:
        """Its metrics (``None`` when it did not run)."""
        return self.outcome.metrics

    @property
    def result(self) -> SimResult | None:
        """Its trajectory (``None`` when it did not run)."""
        return self.outcome.result

    @property
    def wall_s(self) -> float | None:
        """Wall time of the fastest simulation, s."""
        return self.outcome.wall_s

    @property
    def us_per_step(self) -> float | None:
        """Wall time per controller period, µs."""
        return self.outcome.us_per_step

    @property
    def failed(self) -> bool:
        """Whether the run is anything but ``"held"``."""
        return self.status != "held"


def _variant(spec: ControllerSpec) -> Variant:
    return Variant(spec.name, spec.changes(), {"controller": spec.name, "kind": spec.kind})


def _resolve_scenario(scenario: Scenario | str | Path, overrides: Sequence[str]) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario.with_overrides(list(overrides)) if overrides else scenario
    return load_scenario(scenario, overrides=list(overrides))


def run_controller(
    scenario: Scenario | str | Path,
    spec: ControllerSpec,
    *,
    timing_runs: int = 1,
    rms_window: float = DEFAULT_RMS_WINDOW,
    plant: Plant | None = None,
) -> ControllerRun:
    """Run one controller on a scenario, never raising for its failure.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The scenario (loaded, a built-in name or a file).
    spec : ControllerSpec
        The controller.
    timing_runs : int, optional
        Simulations (>= 1); the fastest gives the compute time.
    rms_window : float, optional
        Trailing window of the RMS error, s.
    plant : Plant, optional
        Where the loop closes (default the core's rigid-body model).

    Returns
    -------
    ControllerRun
    """
    base = _resolve_scenario(scenario, ())
    results = run_variants(
        base,
        [_variant(spec)],
        executor=ThreadExecutor(1),
        plant=plant,
        timing_runs=timing_runs,
        rms_window=rms_window,
        keep_result=True,
    )
    return ControllerRun(spec, results.outcomes[0])


def compare(
    scenario: Scenario | str | Path,
    controllers: Iterable[str | ControllerSpec] | str | None = None,
    *,
    overrides: Sequence[str] = (),
    name: str | None = None,
    timing_runs: int = 1,
    rms_window: float = DEFAULT_RMS_WINDOW,
    plant: Plant | None = None,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ComparisonResult:
    """Run several controllers on the same scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A built-in scenario name, a TOML file or a loaded scenario.
    controllers : iterable of str or ControllerSpec, str, or None, optional
        Registry names (a string may hold several, comma-separated) or
        specs; default every controller of the registry.
    overrides : sequence of str, optional
        ``section.key=value`` scenario overrides.
    name : str, optional
        Scenario name shown in tables and figures (default its own).
    timing_runs : int, optional
        Simulations per controller (>= 1); the fastest is the compute time.
    rms_window : float, optional
        Trailing window of the RMS error, s.
    plant : Plant, optional
        Where every controller runs: default the core's rigid-body model
        (:data:`~omnictrl.run.plants.RIGID_BODY`), or any other
        :class:`~omnictrl.run.plants.Plant`; it may refuse the scenario
        before anything runs (:meth:`Plant.check`).
    executor : Executor, optional
        Where the runs go. Default: one thread, so that the timings are not
        disturbed by each other.
    progress : callable, optional
        ``progress(done, total)`` after each controller.

    Returns
    -------
    ComparisonResult
        One :class:`ControllerRun` per controller, in the order given.

    Raises
    ------
    ConfigError
        For an unknown controller name (checked before anything runs), an
        invalid scenario, override or option, or a scenario the plant
        cannot run.

    Examples
    --------
    >>> import omnictrl
    >>> result = omnictrl.compare(
    ...     "paper", ["blf-dsc", "computed-torque"], overrides=["sim.duration=1"]
    ... )
    >>> result.names, [run.status for run in result.runs]
    (['blf-dsc', 'computed-torque'], ['held', 'held'])
    """
    specs = resolve_controllers(controllers)
    plant = as_plant(plant)
    if isinstance(timing_runs, bool) or not isinstance(timing_runs, int) or timing_runs < 1:
        raise ConfigError(f"timing_runs {timing_runs!r}: allowed range: >= 1", "timing_runs")
    base = _resolve_scenario(scenario, overrides)
    plant.check(base)  # refuse before any controller runs
    results = run_variants(
        base,
        [_variant(spec) for spec in specs],
        executor=executor or ThreadExecutor(1),
        progress=progress,
        plant=plant,
        timing_runs=timing_runs,
        rms_window=rms_window,
        keep_result=True,
    )
    runs = tuple(ControllerRun(s, o) for s, o in zip(specs, results.outcomes, strict=True))
    return ComparisonResult(
        scenario=name or base.name, base=base, runs=runs, results=results, plant=plant
    )


@dataclass(frozen=True)
class ComparisonResult:
    """Every controller's run on one scenario.

    Attributes
    ----------
    scenario : str
        Scenario name.
    base : Scenario
        The scenario, before any controller's changes.
    runs : tuple of ControllerRun
        One per controller, in the order requested.
    results : Results
        The engine's outcomes (the results table).
    plant : Plant
        Where they ran.
    """

    scenario: str
    base: Scenario = field(repr=False)
    runs: tuple[ControllerRun, ...]
    results: Results = field(repr=False)
    plant: Plant = RIGID_BODY

    @property
    def config(self) -> dict[str, Any]:
        """The base scenario's configuration, noise tables given by their parameters."""
        return self.base.parameters()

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
        """The runs whose status is not ``"held"``."""
        return [r for r in self.runs if r.failed]

    def to_frame(self) -> pd.DataFrame:
        """The results table, one row per controller (every metric, per axis as columns)."""
        frame = self.results.table()
        frame.insert(0, "scenario", self.scenario)
        return frame.drop(columns=["label"])

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`to_frame` as CSV.

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path
        """
        path = Path(path)
        self.to_frame().to_csv(path, index=False)
        return path
