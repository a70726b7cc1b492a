"""Fault studies: faults × sizes × controllers, each cell a small Monte Carlo.

Every cell runs its controller on the base scenario with one fault of one
size injected from ``start`` on (:data:`omnictrl.scenario.faults.FAULT_KINDS`),
``samples`` times with a different ``sim.seed`` each (the random faults and
any noise differ between samples). Each run is scored by the one metrics
module; a cell reports whether the true bounds held (the share of runs and
its 95 % Wilson interval), the peak true error, the time to recover into a
band around the reference, and what the controller flagged (runs whose own
constraint flag was raised, periods at a torque limit). The fault-free runs
of each controller are the table's first rows. The runs close their loops
on a :class:`~omnictrl.run.plants.Plant` (the core's rigid-body model unless
told otherwise), which says which faults it takes. The study is data: it
writes no file and draws no figure.

Examples
--------
>>> import omnictrl
>>> study = omnictrl.faults(
...     "paper",
...     {"delay": (10,)},
...     controllers=["blf-dsc"],
...     samples=1,
...     overrides=["sim.duration=3"],
...     start=1.0,
... )
>>> list(study.cells()["fault"]), study.counts()["held"]
(['none', 'delay'], 2)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..analysis.stats import wilson_interval
from ..errors import ConfigError
from ..run.plants import Plant, as_plant
from ..scenario import Scenario, load_scenario
from ..scenario.faults import FAULT_KINDS, FaultKind
from .controllers import ControllerSpec, resolve_controllers
from .engine import run_variants
from .executors import Executor
from .results import Outcome, Results, Variant

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DEFAULT_FAULT_CONTROLLERS",
    "DEFAULT_SIZES",
    "FaultStudy",
    "fault_study",
    "parse_fault",
    "recovery_time",
]

FloatArray = NDArray[np.float64]

#: Sizes of each fault when a study names none (:attr:`FaultKind.sizes`).
DEFAULT_SIZES: Mapping[str, tuple[float, ...]] = MappingProxyType(
    {name: kind.sizes for name, kind in FAULT_KINDS.items()}
)

#: The controllers of a study that names none: the paper's, the ablation
#: that drops its barrier, and the three baselines.
DEFAULT_FAULT_CONTROLLERS: tuple[str, ...] = (
    "blf-dsc",
    "quadratic",
    "computed-torque",
    "sliding-mode",
    "cascade-pi",
)

#: Points of the error envelope a run is sampled on (recovery times).
ENVELOPE_POINTS = 2001

#: The label of the fault-free cells.
NO_FAULT = "none"


def parse_fault(text: str) -> tuple[str, tuple[float, ...]]:
    """``NAME`` or ``NAME=SIZE,SIZE,...`` (the ``--fault`` syntax).

    Parameters
    ----------
    text : str

    Returns
    -------
    (str, tuple of float)
        The fault's name and its sizes (:data:`DEFAULT_SIZES` for a bare name).

    Raises
    ------
    ConfigError
        With field ``"faults"``, for an unknown fault (naming the known ones)
        or a size that is not a number.
    """
    name, eq, sizes = text.partition("=")
    name = name.strip()
    if name not in FAULT_KINDS:
        known = ", ".join(FAULT_KINDS)
        raise ConfigError(f"faults {name!r}: allowed values: {known}", "faults")
    if not eq:
        return name, tuple(DEFAULT_SIZES[name])
    try:
        values = tuple(float(s) for s in sizes.split(",") if s.strip())
    except ValueError:
        raise ConfigError(
            f"faults {text!r}: sizes must be numbers separated by commas", "faults"
        ) from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"faults {text!r}: allowed: one or more finite sizes", "faults")
    return name, values


def recovery_time(
    t: FloatArray, envelope: FloatArray | None, *, start: float, band: float
) -> float:
    """How long after ``start`` the error stays inside the band for good, s.

    Parameters
    ----------
    t : ndarray, shape (m,)
        The envelope's times, s.
    envelope : ndarray, shape (m, 3), or None
        ``|q_i - q_r,i|`` per axis at ``t``.
    band : float
        The band: every axis within it (m, and rad for the heading).
    start : float
        The fault's start, s.

    Returns
    -------
    float
        0 if the error never left the band after ``start``; ``inf`` if it is
        outside at the end of the run (never recovered); NaN without an
        envelope.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0, 3.0])
    >>> env = np.array([[0.0] * 3, [0.5] * 3, [0.01] * 3, [0.01] * 3])
    >>> recovery_time(t, env, start=0.5, band=0.1)
    1.5
    """
    if envelope is None:
        return math.nan
    err = np.max(np.where(np.isfinite(envelope), envelope, np.inf), axis=1)
    after = t >= start
    outside = after & (err > band)
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return math.inf
    return float(t[last + 1] - start)


@dataclass(frozen=True)
class FaultStudy:
    """The outcome of :func:`fault_study`.

    Attributes
    ----------
    base : Scenario
        The base scenario.
    faults : tuple of (str, tuple of float)
        The faults and their sizes, in order.
    controllers : tuple of ControllerSpec
    samples : int
        Runs per cell.
    seed : int
        The study's seed (each run's ``sim.seed`` is drawn from it).
    start : float
        When every fault starts, s.
    band : float
        The recovery band, m (and rad).
    plant : Plant
        Where the loops closed.
    t : ndarray, shape (m,)
        The envelope's time grid, s.
    results : Results
        One outcome per run, cell by cell.
    """

    base: Scenario
    faults: tuple[tuple[str, tuple[float, ...]], ...]
    controllers: tuple[ControllerSpec, ...]
    samples: int
    seed: int
    start: float
    band: float
    plant: Plant
    t: FloatArray
    results: Results

    def counts(self) -> dict[str, int]:
        """Runs per status."""
        return self.results.counts()

    def _recovery(self, o: Outcome) -> float:
        return recovery_time(self.t, o.envelope, start=self.start, band=self.band)

    def _peak(self, o: Outcome) -> float:
        """The largest ``|q_i - q_r,i|`` from the fault's start on (on the envelope's grid)."""
        if o.envelope is None:
            return max(o.metrics["tracking_error_max_abs"]) if o.metrics else math.nan
        after = o.envelope[self.t >= self.start]
        return float(np.max(np.where(np.isfinite(after), after, np.inf)))

    def runs(self) -> pd.DataFrame:
        """One row per run: fault, size, controller, sample, status, recovery and every metric.

        Returns
        -------
        pandas.DataFrame
        """
        frame = self.results.table(timing=False)
        frame["peak_error_m"] = [self._peak(o) for o in self.results.outcomes]
        frame["recovery_s"] = [self._recovery(o) for o in self.results.outcomes]
        return frame

    def cells(self) -> pd.DataFrame:
        """One row per cell (fault, size, controller), in study order.

        Columns: ``fault``, ``size``, ``unit``, ``controller``, ``runs``,
        ``held`` (runs whose true bounds held), ``hold_rate`` with its 95 %
        Wilson interval ``hold_low``, ``hold_high``, ``peak_error_m``
        (median over the runs of the largest ``|q_i - q_r,i|``),
        ``peak_error_max_m``, ``recovery_s`` (median; ``inf``: not recovered),
        ``recovered`` (runs back in the band at the end), ``flagged`` (runs
        whose controller raised its own constraint flag), ``sat_fraction``
        (mean share of periods at a torque limit), ``not_run`` (refused or
        failed runs).

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd

        groups: dict[tuple[str, float, str], list[Outcome]] = {}
        for o in self.results.outcomes:
            c = o.variant.columns
            groups.setdefault((c["fault"], c["size"], c["controller"]), []).append(o)
        rows = []
        for (fault, size, controller), outcomes in groups.items():
            ran = [o for o in outcomes if o.metrics is not None]
            held = sum(o.held for o in ran)
            low, high = wilson_interval(held, len(ran)) if ran else (math.nan, math.nan)
            peaks = [self._peak(o) for o in ran]
            recoveries = [self._recovery(o) for o in ran]
            flagged = sum(1 for o in ran if o.metrics and o.metrics["own_violation_rows"] > 0)
            sat = [float(o.metrics["sat_fraction"]) for o in ran if o.metrics]
            unit = FAULT_KINDS[fault].unit if fault in FAULT_KINDS else ""
            rows.append(
                {
                    "fault": fault,
                    "size": size,
                    "unit": unit,
                    "controller": controller,
                    "runs": len(outcomes),
                    "held": held,
                    "hold_rate": held / len(ran) if ran else math.nan,
                    "hold_low": low,
                    "hold_high": high,
                    "peak_error_m": float(np.median(peaks)) if peaks else math.nan,
                    "peak_error_max_m": max(peaks) if peaks else math.nan,
                    "recovery_s": float(np.median(recoveries)) if recoveries else math.nan,
                    "recovered": sum(1 for r in recoveries if math.isfinite(r)),
                    "flagged": flagged,
                    "sat_fraction": float(np.mean(sat)) if sat else math.nan,
                    "not_run": len(outcomes) - len(ran),
                }
            )
        return pd.DataFrame(rows)

    def command(self) -> str:
        """The command that runs this study again on its resolved scenario."""
        faults = " ".join(
            f"--fault {n}={','.join(f'{s:g}' for s in sizes)}" for n, sizes in self.faults
        )
        names = ",".join(c.name for c in self.controllers)
        return (
            f"omnictrl faults scenario.toml {faults} --controllers {names} --samples {self.samples}"
            f" --seed {self.seed} --start {self.start:g} --band {self.band:g}"
            f" --plant {self.plant.name}"
            " --out DIR"
        )

    def definition(self) -> dict[str, Any]:
        """What the study was (``faults.json``)."""
        from .._version import __version__

        return {
            "omnictrl_version": __version__,
            "scenario": self.base.name,
            "faults": {n: list(sizes) for n, sizes in self.faults},
            "controllers": [c.name for c in self.controllers],
            "samples": self.samples,
            "seed": self.seed,
            "start_s": self.start,
            "band_m": self.band,
            "plant": self.plant.name,
            "counts": self.counts(),
            "command": self.command(),
        }


def _variants(
    base: Scenario,
    faults: Sequence[tuple[str, tuple[float, ...]]],
    controllers: Sequence[ControllerSpec],
    *,
    samples: int,
    seed: int,
    start: float,
) -> list[Variant]:
    """Every run of the study, fault-free cells first."""
    seeds = np.random.default_rng(seed).integers(0, 2**63, size=samples)
    cells: list[tuple[str, float, dict[str, Any]]] = [(NO_FAULT, 0.0, {})]
    for name, sizes in faults:
        kind: FaultKind = FAULT_KINDS[name]
        for size in sizes:
            cells.append((name, size, kind.changes(size, start=start, duration=math.inf)))
    out = []
    for fault, size, changes in cells:
        for controller in controllers:
            for i, s in enumerate(seeds):
                label = (
                    f"{fault}={size:g} {controller.name} #{i}"
                    if fault != NO_FAULT
                    else f"{controller.name} #{i}"
                )
                out.append(
                    Variant(
                        label=label,
                        changes={**controller.changes(), **changes, "sim.seed": int(s)},
                        columns={
                            "fault": fault,
                            "size": size,
                            "controller": controller.name,
                            "sample": i,
                            "sim.seed": int(s),
                        },
                    )
                )
    return out


def fault_study(
    scenario: Scenario | str | Path,
    faults: Mapping[str, Sequence[float]] | Sequence[str] | None = None,
    *,
    controllers: Sequence[str] | str | None = None,
    samples: int = 8,
    seed: int = 0,
    start: float | None = None,
    band: float | None = None,
    plant: Plant | None = None,
    executor: Executor | None = None,
    overrides: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> FaultStudy:
    """Run faults × sizes × controllers on a scenario, each cell ``samples`` times.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The base scenario (loaded, a built-in name or a file).
    faults : mapping of name to sizes, sequence of str, or None
        The faults (:data:`~omnictrl.scenario.faults.FAULT_KINDS`) and their
        sizes, in each fault's unit (:attr:`FaultKind.unit`): a mapping
        ``{"delay": (10, 30)}``, or texts ``"delay=10,30"`` (a bare name
        takes :data:`DEFAULT_SIZES`); ``None``: every fault the plant takes,
        at its default sizes.
    controllers : sequence of str, str or None
        Registry names (:data:`~omnictrl.experiments.controllers.CONTROLLERS`);
        default :data:`DEFAULT_FAULT_CONTROLLERS`.
    samples : int, optional
        Runs per cell, 1..1000, each with its own ``sim.seed``.
    seed : int, optional
        Seed of the study, 0..2**63 - 1.
    start : float, optional
        When the faults start, s (default: a third of the run).
    band : float, optional
        Recovery band, m and rad (default: a tenth of the smallest ``b1``).
    plant : Plant, optional
        Where the loops close: default the core's rigid-body model, which
        takes every fault but the slip, or any other
        :class:`~omnictrl.run.plants.Plant` (its :attr:`Plant.faults` are
        those it takes).
    executor : Executor, optional
        Where the runs go (default: threads on every CPU).
    overrides : sequence of str, optional
        ``section.key=value`` overrides of the base scenario.
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    FaultStudy

    Raises
    ------
    ConfigError
        For an unknown fault or controller, a fault the plant does not take,
        or an argument out of range (naming it: ``faults``, ``controllers``,
        ``samples``, ``seed``, ``start``, ``band``, ``plant``).
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 1000:
        raise ConfigError(f"samples {samples!r}: allowed range: 1..1000", "samples")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(f"seed {seed!r}: allowed range: 0..{2**63 - 1}", "seed")
    plant = as_plant(plant)
    base = (
        scenario.with_overrides(list(overrides))
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=list(overrides))
    )
    if faults is None:
        chosen = [(n, DEFAULT_SIZES[n]) for n in FAULT_KINDS if plant.takes_fault(n)]
    elif isinstance(faults, Mapping):
        chosen = [
            (parse_fault(n)[0], tuple(float(s) for s in sizes)) for n, sizes in faults.items()
        ]
    else:
        chosen = [parse_fault(text) for text in faults]
    for name, _ in chosen:
        plant.check_fault(name)
    duration = base.sim.duration
    start = duration / 3.0 if start is None else float(start)
    if not 0.0 <= start < duration:
        raise ConfigError(
            f"start {start!r}: allowed range: 0 <= start < sim.duration = {duration:g} s", "start"
        )
    b1 = min(base.controller.b1)
    band = 0.1 * b1 if band is None else float(band)
    if not (math.isfinite(band) and band > 0):
        raise ConfigError(f"band {band!r}: allowed range: > 0 and finite (m)", "band")
    specs = resolve_controllers(DEFAULT_FAULT_CONTROLLERS if controllers is None else controllers)
    t_grid = np.linspace(0.0, duration, ENVELOPE_POINTS)
    variants = _variants(base, chosen, specs, samples=samples, seed=seed, start=start)
    results = run_variants(
        base, variants, executor=executor, progress=progress, t_grid=t_grid, plant=plant
    )
    return FaultStudy(
        base=base,
        faults=tuple(chosen),
        controllers=tuple(specs),
        samples=samples,
        seed=seed,
        start=start,
        band=band,
        plant=plant,
        t=t_grid,
        results=results,
    )
