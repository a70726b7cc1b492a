"""Monte Carlo robustness studies: one scenario, many randomly perturbed copies.

A study draws ``samples`` variants of a scenario, each with some parameters
perturbed at random (:class:`Variation`), runs them on the experiment
engine and tabulates each run's metrics, its outcome and the spread of the
true tracking error over time.

Perturbing the true robot (``plant.*``) leaves the controller's nominal
model where it was: a scenario without a ``[model]`` section gets one equal
to its ``[plant]`` before the plant is perturbed, so a study of ``plant.m``
is a study of model mismatch, not of a different, exactly known robot.

Sample ``i`` is drawn from the random generator seeded with ``(seed, i)``,
so a sample does not depend on how many samples are drawn nor on the
executor; when ``vary_noise_seed`` is set (the default) each sample's
``sim.seed`` is drawn too, so seeded noise differs between samples.

The study is data: it writes no file and draws no figure.

Example
-------
>>> import omnictrl
>>> study = omnictrl.monte_carlo(  # doctest: +SKIP
...     "paper", ["plant.m=30%", "initial.q=0.05"], samples=50, seed=1
... )
>>> study.summary()  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..scenario import Scenario, load_scenario
from .engine import Executor, Outcome, Results, Variant, apply_changes, run_variants
from .results import flat_metrics
from .variations import Variation, parse_variation

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "ENVELOPE_POINTS",
    "KEPT_METRICS",
    "StudyResult",
    "Variation",
    "check_variation",
    "monte_carlo",
    "parse_variation",
    "pin_model",
    "sample_scenario",
    "sample_variant",
    "sample_variants",
    "spread_warnings",
]

FloatArray = NDArray[np.float64]

#: Number of time points of the stored tracking-error envelope of each sample.
ENVELOPE_POINTS = 600

#: The per-run metrics the summary tabulates, with the labels of their components.
KEPT_METRICS: dict[str, tuple[str, ...]] = {
    "margin_min": ("",),
    "first_violation_t": ("",),
    "tracking_error_max_abs": ("x", "y", "theta"),
    "rms_error_last": ("x", "y", "theta"),
    "iae": ("x", "y", "theta"),
    "tau_max_abs": ("1", "2", "3"),
    "sat_fraction": ("",),
    "control_energy": ("",),
}


# ----------------------------------------------------------------------------
# variations
# ----------------------------------------------------------------------------


def pin_model(base: Scenario) -> Scenario:
    """The scenario with its nominal model written out (the controller keeps it)."""
    raw = base.to_dict()
    if "model" in raw:
        return base
    raw["model"] = dict(raw["plant"])
    return Scenario.from_dict(raw, name=base.name)


def check_variation(base: Scenario, variation: Variation) -> None:
    """Raise ConfigError unless ``variation`` names a numeric field of ``base``."""
    raw = base.to_dict()
    section, _, key = variation.field.partition(".")
    name = f"variation {variation.field}"
    if section not in raw:
        raise ConfigError(f"{name}: no section [{section}] in the scenario", "variation")
    table = raw[section] if isinstance(raw[section], Mapping) else {}
    if key not in table:
        names = ", ".join(sorted(table)) or "none"
        raise ConfigError(f"{name}: no key {key!r} in [{section}] (keys: {names})", "variation")
    value = table[key]
    numeric = isinstance(value, int | float) and not isinstance(value, bool)
    vector = (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    )
    if not (numeric or vector):
        raise ConfigError(
            f"{name}: {value!r} is not a number or a 3-vector; only those can vary", "variation"
        )
    if numeric and len(variation.spread) != 1:
        raise ConfigError(f"{name}: a scalar field takes one spread", "variation")


def spread_warnings(base: Scenario, variations: Sequence[Variation]) -> list[str]:
    """Warnings for absolute spreads as large as the nominal value (a missing ``%``?).

    ``plant.m=30`` on a 9 kg robot moves the mass by up to ±30 kg: almost
    always meant as ``plant.m=30%``. Such a spread is allowed (it may be
    meant), but worth a word.

    Parameters
    ----------
    base : Scenario
        The nominal scenario.
    variations : sequence of Variation
        The perturbations, checked to name numeric fields.

    Returns
    -------
    list of str
        One message per such variation (naming the field, the spread and the
        nominal value), empty when none.
    """
    raw = pin_model(base).to_dict()
    messages = []
    for variation in variations:
        if variation.relative:
            continue
        section, _, key = variation.field.partition(".")
        nominal = np.atleast_1d(np.asarray(raw.get(section, {}).get(key, []), dtype=np.float64))
        if nominal.size == 0:
            continue
        spread = np.broadcast_to(np.asarray(variation.spread, dtype=np.float64), nominal.shape)
        large = (spread >= np.abs(nominal)) & (np.abs(nominal) > 0.0)
        if np.any(large):
            i = int(np.flatnonzero(large)[0])
            where = "" if nominal.size == 1 else f"[{i}]"
            messages.append(
                f"variation {variation.describe()}: the spread {spread[i]:g} is absolute (in the "
                f"field's unit) and at least the nominal value {variation.field}{where} = "
                f"{nominal[i]:g}; for a fraction of it write a percentage "
                f"({variation.field}={spread[i]:g}%)"
            )
    return messages


def sample_variant(
    base: Scenario,
    variations: Sequence[Variation],
    *,
    seed: int,
    index: int,
    vary_noise_seed: bool = True,
) -> Variant:
    """Sample ``index`` of a study as a variant: its drawn values as typed changes.

    Parameters
    ----------
    base : Scenario
        The nominal scenario, with its ``[model]`` written out.
    variations : sequence of Variation
        What to perturb, drawn in this order.
    seed : int
        The study's seed, >= 0.
    index : int
        The sample's number, >= 0.
    vary_noise_seed : bool
        Draw the sample's ``sim.seed`` too.

    Returns
    -------
    Variant
        Labelled ``#index``; its columns are ``sample`` and the drawn values,
        one per component (``"plant.m"``, ``"initial.q[0]"``, ...), plus the
        integer ``"sim.seed"`` when drawn.
    """
    return sample_variants(
        base, variations, seed=seed, indices=[index], vary_noise_seed=vary_noise_seed
    )[0]


def sample_variants(
    base: Scenario,
    variations: Sequence[Variation],
    *,
    seed: int,
    indices: Sequence[int],
    vary_noise_seed: bool = True,
) -> list[Variant]:
    """Samples ``indices`` of a study as variants (:func:`sample_variant` of each).

    Sample ``i`` draws from ``numpy.random.default_rng([seed, i])``: for each
    variation in order one unit draw per component, then its ``sim.seed``;
    the draws of all samples are then scaled at once, as arrays.

    Parameters
    ----------
    base : Scenario
        The nominal scenario, with its ``[model]`` written out.
    variations : sequence of Variation
        What to perturb, drawn in this order.
    seed : int
        The study's seed, >= 0.
    indices : sequence of int
        The samples' numbers, each >= 0.
    vary_noise_seed : bool
        Draw each sample's ``sim.seed`` too.

    Returns
    -------
    list of Variant
        One per index, in order.
    """
    raw = base.to_dict()
    nominal = [raw[v.field.partition(".")[0]][v.field.partition(".")[2]] for v in variations]
    sizes = [int(np.size(value)) for value in nominal]
    n = len(indices)
    units = [np.empty((n, size)) for size in sizes]
    seeds: list[int] = []
    for row, index in enumerate(indices):
        rng = np.random.default_rng([seed, index])
        for variation, size, drawn in zip(variations, sizes, units, strict=True):
            drawn[row] = variation.draw(size, rng)
        if vary_noise_seed:
            seeds.append(int(rng.integers(0, 2**63)))
    values = [
        v.apply(value, u).tolist() for v, value, u in zip(variations, nominal, units, strict=True)
    ]
    variants = []
    for row, index in enumerate(indices):
        changes: dict[str, Any] = {}
        columns: dict[str, Any] = {"sample": index}
        for variation, value, drawn in zip(variations, nominal, values, strict=True):
            if np.ndim(value) == 0:
                changes[variation.field] = columns[variation.field] = drawn[row][0]
                continue
            changes[variation.field] = tuple(drawn[row])
            for i, v in enumerate(drawn[row]):
                columns[f"{variation.field}[{i}]"] = v
        if vary_noise_seed:
            changes["sim.seed"] = columns["sim.seed"] = seeds[row]
        variants.append(Variant(label=f"#{index}", changes=changes, columns=columns))
    return variants


def sample_scenario(
    base: Scenario,
    variations: Sequence[Variation],
    *,
    seed: int,
    index: int,
    vary_noise_seed: bool = True,
) -> tuple[Scenario, dict[str, float | int]]:
    """Sample ``index`` of a study: the perturbed scenario and its drawn values.

    Parameters
    ----------
    base : Scenario
        The nominal scenario.
    variations : sequence of Variation
        What to perturb, drawn in this order.
    seed : int
        The study's seed, >= 0.
    index : int
        The sample's number, >= 0.
    vary_noise_seed : bool
        Draw the sample's ``sim.seed`` too.

    Returns
    -------
    scenario : Scenario
        The validated, perturbed scenario.
    drawn : dict of str to float or int
        The drawn values (see :func:`sample_variant`).

    Raises
    ------
    ConfigError
        If the perturbed scenario is invalid (e.g. a negative mass or an
        initial error outside the barrier bounds).
    """
    pinned = pin_model(base)
    variant = sample_variant(
        pinned, variations, seed=seed, index=index, vary_noise_seed=vary_noise_seed
    )
    scenario = apply_changes(pinned, variant.changes, name=f"{base.name}#{index}")
    drawn = {k: v for k, v in variant.columns.items() if k != "sample"}
    return scenario, drawn


# ----------------------------------------------------------------------------
# running
# ----------------------------------------------------------------------------


def monte_carlo(
    scenario: Scenario | str | Path,
    variations: Sequence[Variation | str] | str = (),
    *,
    samples: int = 100,
    seed: int = 0,
    executor: Executor | None = None,
    vary_noise_seed: bool = True,
    overrides: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> StudyResult:
    """Run a Monte Carlo study of a scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The nominal scenario (loaded, a built-in name or a file).
    variations : sequence of Variation or str, or str, optional
        The perturbed fields, as :class:`Variation` or in the ``--vary``
        syntax of :func:`parse_variation` (``"plant.m=30%"``: uniform within
        ±30 % of nominal; ``"plant.Iv=normal:10%"``; ``"initial.q=0.05"``:
        ±0.05 in the field's unit, m and rad); empty when only the noise
        seed varies.
    samples : int, optional
        Number of perturbed runs, 1..100000.
    seed : int, optional
        Seed of the study, 0..2**63 - 1.
    executor : Executor, optional
        Where the samples run (default: threads on every CPU).
    vary_noise_seed : bool, optional
        Give each sample its own ``sim.seed``.
    overrides : sequence of str, optional
        ``section.key=value`` overrides applied to the nominal scenario first.
    progress : callable or None, optional
        Called as ``progress(done, samples)`` after each finished sample.

    Returns
    -------
    StudyResult

    Raises
    ------
    ConfigError
        If the nominal scenario, a variation or an argument is invalid
        (invalid perturbed samples are recorded, not raised).

    Examples
    --------
    >>> import omnictrl
    >>> study = omnictrl.monte_carlo(
    ...     "paper", ["plant.m=10%"], samples=3, seed=1, overrides=["sim.duration=2"]
    ... )
    >>> study.n, study.counts()["held"]
    (3, 3)
    """
    given = [variations] if isinstance(variations, str) else variations
    varied = tuple(parse_variation(v) if isinstance(v, str) else v for v in given)
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 100_000:
        raise ConfigError(f"samples {samples!r}: allowed range: 1..100000", "samples")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(f"seed {seed!r}: allowed range: 0..{2**63 - 1}", "seed")
    base = (
        scenario.with_overrides(overrides)
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=overrides)
    )
    pinned = pin_model(base)
    fields_seen: set[str] = set()
    for variation in varied:
        if variation.field in fields_seen:
            raise ConfigError(f"variation {variation.field}: given twice", "variation")
        fields_seen.add(variation.field)
        check_variation(pinned, variation)
    t_grid = np.linspace(0.0, base.sim.duration, ENVELOPE_POINTS)
    variants = sample_variants(
        pinned, varied, seed=seed, indices=range(samples), vary_noise_seed=vary_noise_seed
    )
    results = run_variants(pinned, variants, executor=executor, progress=progress, t_grid=t_grid)
    return StudyResult(
        base=base,
        variations=varied,
        seed=seed,
        vary_noise_seed=vary_noise_seed,
        t=t_grid,
        results=results,
    )


# ----------------------------------------------------------------------------
# results
# ----------------------------------------------------------------------------


#: The table columns of :data:`KEPT_METRICS`, one per component.
_KEPT_COLUMNS: tuple[str, ...] = tuple(
    f"{name}_{label}" if label else name
    for name, labels in KEPT_METRICS.items()
    for label in labels
)


def _kept(outcome: Outcome) -> dict[str, float]:
    """The kept metrics of one outcome, one entry per component (NaN if it did not run).

    A robot of more than three wheels adds the per-wheel components of its
    extra wheels (``tau_max_abs_4``, ...).
    """
    flat = flat_metrics(outcome.metrics)
    kept = {key: float(flat.get(key, math.nan)) for key in _KEPT_COLUMNS}
    wheel = 4
    while f"tau_max_abs_{wheel}" in flat:
        kept[f"tau_max_abs_{wheel}"] = float(flat[f"tau_max_abs_{wheel}"])
        wheel += 1
    return kept


@dataclass(frozen=True)
class StudyResult:
    """The outcome of :func:`monte_carlo`.

    Attributes
    ----------
    base : Scenario
        The nominal scenario.
    variations : tuple of Variation
        What was perturbed.
    seed : int
        The study's seed.
    vary_noise_seed : bool
        Whether each sample drew its own ``sim.seed``.
    t : ndarray, shape (ENVELOPE_POINTS,)
        Time grid of the error envelopes, s.
    results : Results
        One outcome per sample.
    """

    base: Scenario
    variations: tuple[Variation, ...]
    seed: int
    vary_noise_seed: bool
    t: FloatArray
    results: Results

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.results)

    def counts(self) -> dict[str, int]:
        """Number of samples per status (every status listed)."""
        return self.results.counts()

    def held_fraction(self) -> tuple[float, float, float]:
        """Fraction of all samples that held their bounds, with its 95 % Wilson interval.

        Returns
        -------
        (float, float, float)
            The fraction, the interval's lower and upper bound.
        """
        return self.results.held_rate()

    def drawn_columns(self) -> list[str]:
        """Names of the drawn values, in draw order."""
        names = (k for o in self.results.outcomes for k in o.variant.columns if k != "sample")
        return list(dict.fromkeys(names))

    def samples(self) -> pd.DataFrame:
        """One row per sample: its number, status, note, drawn values and kept metrics.

        Returns
        -------
        pandas.DataFrame, shape (samples, n_columns)
            ``sample``, ``status``, ``note``, the drawn values (one column per
            component) and the kept metrics (one column per component:
            ``rms_error_last_x`` ..., SI units); NaN where a sample did not run.
        """
        return self._samples.copy()

    @cached_property
    def _kept_rows(self) -> list[dict[str, float]]:
        """:func:`_kept` of each outcome, in order (the tables and figures read it)."""
        return [_kept(o) for o in self.results.outcomes]

    @cached_property
    def _samples(self) -> pd.DataFrame:
        import pandas as pd

        drawn = self.drawn_columns()
        rows = []
        for o, kept in zip(self.results.outcomes, self._kept_rows, strict=True):
            row: dict[str, Any] = {"sample": o.variant.columns["sample"], "status": o.status}
            row["note"] = o.note
            row.update({k: o.variant.columns.get(k, math.nan) for k in drawn})
            row.update(kept)
            rows.append(row)
        frame = pd.DataFrame(rows)
        if "sim.seed" in frame:
            seeds = [o.variant.columns.get("sim.seed") for o in self.results.outcomes]
            frame["sim.seed"] = pd.array(seeds, dtype="UInt64")
        return frame

    def summary(self) -> pd.DataFrame:
        """Distribution of each kept metric over the samples that ran.

        Returns
        -------
        pandas.DataFrame
            One row per metric column; columns ``mean``, ``std``, ``min``,
            ``p05``, ``p50``, ``p95``, ``max`` and ``n`` (samples with a
            finite value).
        """
        return self._summary.copy()

    @cached_property
    def _summary(self) -> pd.DataFrame:
        import pandas as pd

        outcomes = self.results.outcomes
        table = [k for o, k in zip(outcomes, self._kept_rows, strict=True) if o.metrics is not None]
        rows = {}
        for key in _KEPT_COLUMNS:
            values = np.array([r[key] for r in table], dtype=np.float64)
            values = values[np.isfinite(values)]
            if values.size == 0:
                empty = dict.fromkeys(("mean", "std", "min", "p05", "p50", "p95", "max"), math.nan)
                rows[key] = empty | {"n": 0}
                continue
            p05, p50, p95 = np.percentile(values, [5.0, 50.0, 95.0])
            rows[key] = {
                "mean": float(values.mean()),
                "std": float(values.std(ddof=1)) if values.size > 1 else 0.0,
                "min": float(values.min()),
                "p05": float(p05),
                "p50": float(p50),
                "p95": float(p95),
                "max": float(values.max()),
                "n": int(values.size),
            }
        return pd.DataFrame.from_dict(rows, orient="index")

    def envelope(self) -> FloatArray:
        """The 5th, 50th and 95th percentiles of ``|q - q_r|`` over the runs.

        Returns
        -------
        ndarray, shape (3, ENVELOPE_POINTS, 3)
            Percentile (5, 50, 95) x time (:attr:`t`) x axis (m, m, rad);
            NaN when no sample ran.
        """
        stack = [o.envelope for o in self.results.outcomes if o.envelope is not None]
        if not stack:
            return np.full((3, self.t.size, 3), math.nan)
        return np.percentile(np.stack(stack), [5.0, 50.0, 95.0], axis=0)

    def command(self) -> str:
        """The command that runs this study again on its resolved scenario."""
        vary = "".join(f" --vary {v.describe()}" for v in self.variations)
        noise = "" if self.vary_noise_seed else " --fixed-noise-seed"
        return (
            f"omnictrl montecarlo scenario.toml --samples {self.n} --seed {self.seed}"
            f"{vary}{noise} --out DIR"
        )

    def definition(self) -> dict[str, Any]:
        """What defines the study: enough to run it again."""
        from .._version import __version__

        return {
            "omnictrl_version": __version__,
            "scenario": self.base.name,
            "samples": self.n,
            "seed": self.seed,
            "vary_noise_seed": self.vary_noise_seed,
            "variations": [v.describe() for v in self.variations],
            "command": self.command(),
        }
