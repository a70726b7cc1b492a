"""Running several controllers on the same scenario and comparing them.

:func:`compare` runs every selected controller of the registry
(:mod:`omnictrl.experiments.controllers`) on one scenario, on the
experiment engine: each controller is a variant (typed ``[controller]``
changes), validated, timed, scored with the one metrics module and
classified with the one status vocabulary. A controller that is refused or
fails gets a status and a note, not an exception.
:meth:`ComparisonResult.write` writes ``comparison.csv``,
``comparison.parquet``, ``comparison.md``, three overlay figures and
``report.html``.

Example
-------
>>> from omnictrl.experiments.compare import compare  # doctest: +SKIP
>>> result = compare("paper-tight", controllers=["blf-dsc", "no-aux", "computed-torque"])
>>> print(result.to_markdown())  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..analysis.metrics import DEFAULT_RMS_WINDOW, METRIC_DOCS
from ..errors import ConfigError
from ..format import MISSING, format_number, format_param, format_value
from ..output.page import Card, Figures, Note, Page, Table, Text
from ..scenario import Scenario, load_scenario
from .controllers import ControllerSpec, resolve_controllers
from .engine import PLANTS, Executor, Outcome, Results, ThreadExecutor, Variant, run_variants

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..run.simulate import SimResult

__all__ = [
    "OUTPUT_FILES",
    "ComparisonResult",
    "ControllerRun",
    "compare",
    "run_controller",
]

#: Files :meth:`ComparisonResult.write` produces.
OUTPUT_FILES: tuple[str, ...] = (
    "comparison.csv",
    "comparison.parquet",
    "comparison.md",
    "comparison_path.png",
    "comparison_errors.png",
    "comparison_torque.png",
    "report.html",
)

#: Metrics of the summary table: (header, metric key, per-axis).
_SUMMARY: tuple[tuple[str, str, bool], ...] = (
    ("IAE", "iae_total", False),
    ("ISE", "ise_total", False),
    ("ITAE", "itae_total", False),
    ("RMS last 10 s (x / y / θ)", "rms_error_last", True),
    ("max abs(q - q_r) (x / y / θ)", "tracking_error_max_abs", True),
    ("viol. rows", "true_violation_rows", False),
    ("viol. time (s)", "true_violation_time_s", False),
    ("own flag held", "own_constraint_held", False),
    ("saturated (%)", "sat_fraction", False),
    ("energy (N²m²s)", "control_energy", False),
    ("TV (N·m/s)", "chattering", False),
)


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
    plant: str = "ideal",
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
    plant : {"ideal", "mujoco"}, optional
        The native simulator's model, or the MuJoCo robot.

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
    *,
    controllers: Iterable[str | ControllerSpec] | str | None = None,
    overrides: Sequence[str] = (),
    name: str | None = None,
    timing_runs: int = 1,
    rms_window: float = DEFAULT_RMS_WINDOW,
    plant: str = "ideal",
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
        Simulations per controller; the fastest is the compute time.
    rms_window : float, optional
        Trailing window of the RMS error, s.
    plant : {"ideal", "mujoco"}, optional
        Where every controller runs: the native simulator's model, or the
        MuJoCo robot (needs the ``mujoco`` extra).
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
        invalid scenario, override or option.
    """
    specs = resolve_controllers(controllers)
    if plant not in PLANTS:
        raise ConfigError(f'plant {plant!r}: allowed values: "ideal", "mujoco"', "plant")
    if isinstance(timing_runs, bool) or not isinstance(timing_runs, int) or timing_runs < 1:
        raise ConfigError(f"timing_runs {timing_runs!r}: allowed range: >= 1", "timing_runs")
    base = _resolve_scenario(scenario, overrides)
    if plant == "mujoco":
        from ..mujoco.model import ModelOptions
        from ..mujoco.run import check_runnable

        check_runnable(base.to_config(), ModelOptions())  # refuse before any controller runs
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
    plant : {"ideal", "mujoco"}
        Where they ran.
    """

    scenario: str
    base: Scenario = field(repr=False)
    runs: tuple[ControllerRun, ...]
    results: Results = field(repr=False)
    plant: str = "ideal"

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

    def summary_table(self) -> tuple[list[str], list[list[str]]]:
        """Header and formatted cells of the summary table.

        Returns
        -------
        headers : list of str
        cells : list of list of str
            One row per controller.
        """
        headers = ["controller", "status", *(h for h, _, _ in _SUMMARY), "µs/step"]
        cells = []
        for run in self.runs:
            m = run.metrics or {}
            row = [run.name, run.status]
            for _, key, _ in _SUMMARY:
                value = m.get(key)
                if key == "sat_fraction" and isinstance(value, float):
                    value = 100.0 * value
                row.append(format_value(value, 3 if key.endswith("abs") else 4) if m else MISSING)
            row.append(format_number(run.us_per_step, 3))
            cells.append(row)
        return headers, cells

    def page(self, figures: dict[str, Path] | None = None) -> Page:
        """The comparison's report page (also its Markdown summary)."""
        from ..output.compare_figures import CAPTIONS

        headers, cells = self.summary_table()
        ctrl = self.base.controller
        sim = self.base.sim
        on = " on the MuJoCo robot" if self.plant == "mujoco" else ""
        held = sum(not r.failed for r in self.runs)
        page = Page(
            title=f"Controller comparison: scenario “{self.scenario}”{on}",
            subtitle=(
                f"{format_number(sim.duration)} s at dt = {format_number(sim.dt)} s; "
                f"b1 = {format_param(ctrl.b1)}, b2 = {format_param(ctrl.b2)}; torque limits "
                f"{format_param(ctrl.tau_min)} … {format_param(ctrl.tau_max)} N·m"
            ),
            cards=[Card("held the bounds", f"{held} / {len(self.runs)}", held == len(self.runs))],
        )
        kinds = ("mono", "verdict", *["num"] * (len(headers) - 2))
        page.add(
            "Summary",
            Text(
                "Errors are the true errors q − q_r and V − V_r, scored against the "
                "scenario's bounds b1, b2 for every controller (the baselines do not "
                "enforce them). “own flag held”: the controller's own constraint_ok flag, "
                "computed on the errors it controls (e1 = q − q_r − β1 for the paper's "
                "controller). µs/step: wall time of the fastest simulation (with its log) "
                "per controller period."
            ),
            Table(headers, cells, kinds=kinds),
        )
        page.add(
            "Runs that did not hold",
            *(
                [Note(f"{r.name} — {r.status}: {r.note}") for r in self.failed]
                or [Text("Every controller held the bounds.")]
            ),
        )
        if figures:
            page.add("Figures", Figures(figures, CAPTIONS))
        page.add(
            "Controllers",
            Table(
                ["controller", "kind", "description", "options set", "gains (from the scenario)"],
                [
                    [
                        r.name,
                        r.spec.kind,
                        r.spec.description,
                        ", ".join(f"{k} = {format_param(v)}" for k, v in r.spec.settings.items())
                        or "the scenario's own",
                        ", ".join(
                            f"{k} = {format_param(v)}"
                            for k, v in r.spec.effective_parameters(self.base).items()
                        )
                        or MISSING,
                    ]
                    for r in self.runs
                ],
            ),
        )
        page.add(
            "Metrics",
            Table(
                ["metric", "definition", "unit"], [[k, d, u] for k, (d, u) in METRIC_DOCS.items()]
            ),
        )
        return page

    def to_markdown(self, *, full: bool = True) -> str:
        """The comparison as Markdown.

        Parameters
        ----------
        full : bool, optional
            Everything of the report page but its figures (default); with
            ``False`` only the summary table and the runs that did not hold.

        Returns
        -------
        str
        """
        headers, cells = self.summary_table()
        if full:
            return self.page().to_markdown()
        kinds = ("mono", "verdict", *["num"] * (len(headers) - 2))
        lines = [Table(headers, cells, kinds=kinds).markdown()]
        lines += [f"- {r.name} ({r.status}): {r.note}" for r in self.failed]
        return "\n".join(lines) + "\n"

    def figures(self) -> dict[str, Figure]:
        """The overlay figures: ``comparison_path``, ``_errors`` and ``_torque``."""
        from ..output.compare_figures import plot_errors, plot_paths, plot_torques

        return {
            "comparison_path": plot_paths(self),
            "comparison_errors": plot_errors(self),
            "comparison_torque": plot_torques(self),
        }

    def write(self, folder: Path, *, dpi: int = 110) -> dict[str, Path]:
        """Write the comparison's files into an existing (temporary) folder.

        Parameters
        ----------
        folder : Path
            Where to write.
        dpi : int, optional
            Resolution of the PNG figures.

        Returns
        -------
        dict of str to Path
            File name -> path, for every file of :data:`OUTPUT_FILES`.
        """
        from ..output.files import write_table

        write_table(self.to_frame(), folder, "comparison")
        (folder / "comparison.md").write_text(self.to_markdown(), encoding="utf-8")
        pngs: dict[str, Path] = {}
        for stem, fig in self.figures().items():
            pngs[stem] = folder / f"{stem}.png"
            fig.savefig(pngs[stem], dpi=dpi)
        self.page(pngs).write(folder)
        return {name: folder / name for name in OUTPUT_FILES}
