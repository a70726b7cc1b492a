"""Monte Carlo robustness studies: one scenario, many randomly perturbed copies.

A study draws ``samples`` variants of a scenario, each with some parameters
perturbed at random (:class:`Variation`), runs them all in the native core
(in parallel threads: the core releases the GIL while it simulates) and
tabulates each run's metrics, its constraint outcome and the spread of the
true tracking error over time.

Perturbing the true robot (``plant.*``) leaves the controller's nominal
model where it was: a scenario without a ``[model]`` section gets one equal
to its ``[plant]`` before the plant is perturbed, so a study of ``plant.m``
is a study of model mismatch, not of a different, exactly known robot.

Sample ``i`` is drawn from the random generator seeded with ``(seed, i)``,
so a sample does not depend on how many samples are drawn nor on the number
of worker threads; when ``vary_noise_seed`` is set (the default) each
sample's ``sim.seed`` is drawn too, so seeded noise differs between samples.

Example
-------
>>> from omnictrl.study import monte_carlo, parse_variation
>>> study = monte_carlo(  # doctest: +SKIP
...     "paper",
...     samples=50,
...     variations=[parse_variation("plant.m=30%"), parse_variation("initial.q=0.05")],
...     seed=1,
... )
>>> study.summary()  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..output.files import add_output_arguments, check_out_dir, write_atomically, write_json
from ..scenario import Scenario, load_scenario

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "ENVELOPE_POINTS",
    "STATUSES",
    "StudyResult",
    "Variation",
    "add_montecarlo_arguments",
    "evaluate",
    "main_montecarlo",
    "monte_carlo",
    "parse_variation",
    "sample_scenario",
    "wilson_interval",
]

FloatArray = NDArray[np.float64]

#: Outcome of one sample: ran and held its bounds; ran and left them; its
#: perturbed scenario was invalid (e.g. an initial error outside the
#: bounds), or the run raised.
STATUSES: tuple[str, ...] = ("held", "violated", "invalid", "failed")

#: Number of time points of the stored tracking-error envelope of each sample.
ENVELOPE_POINTS = 600

#: The per-run metrics a study (and a sweep) keeps (see ``omnictrl.metrics.METRIC_DOCS``),
#: with the labels of their components.
_KEPT_METRICS: dict[str, tuple[str, ...]] = {
    "margin_min": ("",),
    "first_violation_t": ("",),
    "tracking_error_max_abs": ("x", "y", "theta"),
    "rms_error_last": ("x", "y", "theta"),
    "iae": ("x", "y", "theta"),
    "tau_max_abs": ("1", "2", "3"),
    "sat_fraction": ("",),
    "control_energy": ("",),
}

_AXES = ("x", "y", "theta")
_SPREAD = re.compile(r"^(?:(uniform|normal):)?\s*(.+?)\s*$")


# ----------------------------------------------------------------------------
# variations
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Variation:
    """A random perturbation of one numeric scenario field.

    Attributes
    ----------
    field : str
        Dotted field name, ``"section.key"``, of a number or a 3-vector
        (e.g. ``"plant.m"``, ``"initial.q"``, ``"controller.k1"``).
    dist : {"uniform", "normal"}
        ``uniform``: the value moves by up to ``± spread``; ``normal``: by a
        normal draw of standard deviation ``spread``.
    spread : tuple of float
        One spread per component (a single value for a scalar field), in
        the field's unit, or as a fraction of the nominal value when
        ``relative``; >= 0 and finite.
    relative : bool
        Whether ``spread`` is a fraction of the nominal value.
    """

    field: str
    dist: Literal["uniform", "normal"] = "uniform"
    spread: tuple[float, ...] = (0.0,)
    relative: bool = False

    def describe(self) -> str:
        """The variation in the syntax :func:`parse_variation` reads."""
        if self.relative:
            parts = [f"{100.0 * s:g}%" for s in self.spread]
        else:
            parts = [f"{s:g}" for s in self.spread]
        text = parts[0] if len(parts) == 1 else "[" + ",".join(parts) + "]"
        return f"{self.field}={self.dist}:{text}"

    def perturb(self, nominal: float | Sequence[float], rng: np.random.Generator) -> Any:
        """A perturbed value of the field.

        Parameters
        ----------
        nominal : float or sequence of float
            The field's value in the base scenario (length 3 for a vector).
        rng : numpy.random.Generator
            Where the draws come from (one per component, in order).

        Returns
        -------
        float or list of float
            Same shape as ``nominal``.
        """
        values = np.atleast_1d(np.asarray(nominal, dtype=np.float64))
        spread = np.broadcast_to(np.asarray(self.spread, dtype=np.float64), values.shape)
        if self.dist == "uniform":
            unit = rng.uniform(-1.0, 1.0, size=values.shape)
        else:
            unit = rng.standard_normal(size=values.shape)
        scale = spread * np.abs(values) if self.relative else spread
        out = values + scale * unit
        if np.ndim(nominal) == 0:
            return float(out[0])
        return [float(v) for v in out]


def parse_variation(text: str) -> Variation:
    """Read a variation written as ``FIELD=[DIST:]SPREAD``.

    ``SPREAD`` is a number in the field's unit, a percentage of the nominal
    value (``30%``), or a bracketed list of either, one per component.
    ``DIST`` is ``uniform`` (the default: ``± SPREAD``) or ``normal``
    (standard deviation ``SPREAD``).

    Parameters
    ----------
    text : str
        E.g. ``"plant.m=30%"``, ``"plant.Iv=normal:10%"``,
        ``"initial.q=[0.05,0.05,0.1]"``.

    Returns
    -------
    Variation

    Raises
    ------
    ConfigError
        With ``field`` ``"--vary"`` when the text is malformed. Whether the
        field exists is checked against a scenario by :func:`monte_carlo`.

    Examples
    --------
    >>> parse_variation("plant.m=30%")
    Variation(field='plant.m', dist='uniform', spread=(0.3,), relative=True)
    >>> parse_variation("initial.q=normal:[0.01,0.01,0.02]").spread
    (0.01, 0.01, 0.02)
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*", name):
        raise ConfigError(
            f"--vary {text!r}: expected FIELD=[uniform:|normal:]SPREAD, "
            "e.g. plant.m=30% or initial.q=normal:[0.01,0.01,0.02]",
            "--vary",
        )
    match = _SPREAD.match(rest)
    dist = (match.group(1) if match else None) or "uniform"
    body = match.group(2) if match else ""
    items = body[1:-1].split(",") if body.startswith("[") and body.endswith("]") else [body]
    items = [item.strip() for item in items]
    percent = [item.endswith("%") for item in items]
    if len(set(percent)) != 1 or len(items) not in (1, 3):
        raise ConfigError(
            f"--vary {text!r}: the spread is one number or a list of 3, "
            "all in the field's unit or all in % of the nominal value",
            "--vary",
        )
    try:
        numbers = [float(item.rstrip("%")) for item in items]
    except ValueError:
        raise ConfigError(
            f"--vary {text!r}: spread {body!r} is not a number (allowed: >= 0 and finite, "
            "optionally with %)",
            "--vary",
        ) from None
    if not all(math.isfinite(v) and v >= 0.0 for v in numbers):
        raise ConfigError(
            f"--vary {text!r}: spread {body!r}: allowed range: >= 0 and finite", "--vary"
        )
    relative = percent[0]
    spread = tuple(v / 100.0 for v in numbers) if relative else tuple(numbers)
    return Variation(field=name, dist=dist, spread=spread, relative=relative)  # type: ignore[arg-type]


def _nominal_table(raw: Mapping[str, Any], section: str) -> Mapping[str, Any]:
    if section == "model" and "model" not in raw:
        return raw["plant"]
    table = raw.get(section)
    return table if isinstance(table, Mapping) else {}


def _check_variation(base: Scenario, variation: Variation) -> None:
    """Raise ConfigError unless ``variation`` names a numeric field of ``base``."""
    raw = base.to_dict()
    section, _, key = variation.field.partition(".")
    field_name = f"--vary {variation.field}"
    if section not in raw and section != "model":
        raise ConfigError(f"{field_name}: no section [{section}] in the scenario", "--vary")
    table = _nominal_table(raw, section)
    if key not in table:
        names = ", ".join(sorted(table)) or "none"
        raise ConfigError(f"{field_name}: no key {key!r} in [{section}] (keys: {names})", "--vary")
    value = table[key]
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    vector = (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    )
    if not (numeric or vector):
        raise ConfigError(
            f"{field_name}: {value!r} is not a number or a 3-vector; only those can vary",
            "--vary",
        )
    if numeric and len(variation.spread) != 1:
        raise ConfigError(f"{field_name}: a scalar field takes one spread", "--vary")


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
        The drawn values, one entry per component (``"plant.m"``,
        ``"initial.q[0]"``, ...), plus the integer ``"sim.seed"`` when drawn.

    Raises
    ------
    ConfigError
        If the perturbed scenario is invalid (e.g. a negative mass or an
        initial error outside the barrier bounds).
    """
    rng = np.random.default_rng([seed, index])
    raw = base.to_dict()
    if "model" not in raw:
        raw["model"] = dict(raw["plant"])  # the controller keeps the nominal robot
    drawn: dict[str, float | int] = {}
    for variation in variations:
        section, _, key = variation.field.partition(".")
        value = variation.perturb(raw[section][key], rng)
        raw[section] = {**raw[section], key: value}
        if isinstance(value, list):
            for i, v in enumerate(value):
                drawn[f"{variation.field}[{i}]"] = v
        else:
            drawn[variation.field] = value
    if vary_noise_seed:
        sim_seed = int(rng.integers(0, 2**63))
        raw["sim"] = {**raw["sim"], "seed": sim_seed}
        drawn["sim.seed"] = sim_seed
    scenario = Scenario.from_dict(raw, name=f"{base.name}#{index}")
    return scenario, drawn


# ----------------------------------------------------------------------------
# running
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Sample:
    index: int
    status: str
    drawn: dict[str, float | int]
    metrics: dict[str, float]
    envelope: FloatArray | None  # (ENVELOPE_POINTS, 3) of |q - q_r|
    message: str = ""


def _metric_row(metrics: Mapping[str, Any]) -> dict[str, float]:
    row: dict[str, float] = {}
    for name, labels in _KEPT_METRICS.items():
        value = metrics.get(name)
        values = value if isinstance(value, list) else [value]
        for label, v in zip(labels, values, strict=True):
            key = f"{name}_{label}" if label else name
            row[key] = math.nan if v is None else float(v)
    return row


def evaluate(
    scenario: Scenario, *, t_grid: FloatArray | None = None
) -> tuple[str, dict[str, float], FloatArray | None, str]:
    """Run one scenario and classify its outcome (never raises for a failed run).

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    t_grid : ndarray, shape (m,), optional
        Times (s) at which to sample ``|q - q_r|`` for the error envelope.

    Returns
    -------
    status : str
        ``"held"``, ``"violated"`` or ``"failed"`` (see :data:`STATUSES`).
    metrics : dict of str to float
        The kept metrics, one entry per component (empty if it failed).
    envelope : ndarray, shape (m, 3), or None
        ``|q - q_r|`` per axis at ``t_grid`` (None without a grid or on failure).
    message : str
        When the run left its constraint set, or why it failed.
    """
    from ..analysis.metrics import tracking_error
    from ..run.simulate import simulate

    try:
        result = simulate(scenario)
        metrics = result.metrics()
        envelope = None
        if t_grid is not None:
            err = np.abs(tracking_error(result))
            envelope = np.stack([np.interp(t_grid, result.t, err[:, i]) for i in range(3)], axis=1)
    except Exception as exc:  # a run that fails is an outcome of the study, not a crash
        return "failed", {}, None, f"{type(exc).__name__}: {exc}"
    status = "held" if metrics["constraint_held"] else "violated"
    message = ""
    if status == "violated":
        message = f"left the constraint set at t = {metrics['first_violation_t']} s"
    return status, _metric_row(metrics), envelope, message


def _run_sample(
    base: Scenario,
    variations: Sequence[Variation],
    *,
    seed: int,
    index: int,
    vary_noise_seed: bool,
    t_grid: FloatArray,
) -> _Sample:
    try:
        scenario, drawn = sample_scenario(
            base, variations, seed=seed, index=index, vary_noise_seed=vary_noise_seed
        )
    except ConfigError as exc:
        return _Sample(index, "invalid", {}, {}, None, f"{exc.field}: {exc.message}")
    status, metrics, envelope, message = evaluate(scenario, t_grid=t_grid)
    return _Sample(index, status, drawn, metrics, envelope, message)


def monte_carlo(
    scenario: Scenario | str | Path,
    *,
    samples: int,
    variations: Sequence[Variation],
    seed: int = 0,
    workers: int | None = None,
    vary_noise_seed: bool = True,
    overrides: Sequence[str] = (),
    progress: Callable[[int, int], None] | None = None,
) -> StudyResult:
    """Run a Monte Carlo study of a scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The nominal scenario (loaded, a built-in name or a file).
    samples : int
        Number of perturbed runs, 1..100000.
    variations : sequence of Variation
        The perturbed fields (may be empty when only the noise seed varies).
    seed : int
        Seed of the study, 0..2**63 - 1.
    workers : int or None
        Threads running samples at once; ``None``: the number of CPUs.
    vary_noise_seed : bool
        Give each sample its own ``sim.seed``.
    overrides : sequence of str
        ``section.key=value`` overrides applied to the nominal scenario first.
    progress : callable or None
        Called as ``progress(done, samples)`` after each finished sample.

    Returns
    -------
    StudyResult

    Raises
    ------
    ConfigError
        If the nominal scenario, a variation or an argument is invalid
        (invalid perturbed samples are recorded, not raised).
    """
    if not isinstance(samples, int) or not 1 <= samples <= 100_000:
        raise ConfigError(f"--samples {samples!r}: allowed range: 1..100000", "--samples")
    if not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(f"--seed {seed!r}: allowed range: 0..{2**63 - 1}", "--seed")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"--workers {workers!r}: allowed range: >= 1", "--workers")
    base = (
        scenario.with_overrides(overrides)
        if isinstance(scenario, Scenario)
        else load_scenario(scenario, overrides=overrides)
    )
    fields_seen: set[str] = set()
    for variation in variations:
        if variation.field in fields_seen:
            raise ConfigError(f"--vary {variation.field}: given twice", "--vary")
        fields_seen.add(variation.field)
        _check_variation(base, variation)
    t_grid = np.linspace(0.0, base.sim.duration, ENVELOPE_POINTS)
    n_workers = workers or os.cpu_count() or 1

    def one(index: int) -> _Sample:
        return _run_sample(
            base,
            variations,
            seed=seed,
            index=index,
            vary_noise_seed=vary_noise_seed,
            t_grid=t_grid,
        )

    results: list[_Sample] = []
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for sample in pool.map(one, range(samples)):
            results.append(sample)
            if progress is not None:
                progress(len(results), samples)
    return StudyResult(
        base=base,
        variations=tuple(variations),
        seed=seed,
        vary_noise_seed=vary_noise_seed,
        t=t_grid,
        samples_=tuple(results),
    )


# ----------------------------------------------------------------------------
# results
# ----------------------------------------------------------------------------


def wilson_interval(successes: int, n: int, *, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes : int
        Number of successes, 0..n.
    n : int
        Number of trials, > 0.
    level : float
        Confidence level, 0 < level < 1.

    Returns
    -------
    (float, float)
        Lower and upper bound of the proportion.
    """
    from scipy.stats import binomtest

    ci = binomtest(successes, n).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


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
    """

    base: Scenario
    variations: tuple[Variation, ...]
    seed: int
    vary_noise_seed: bool
    t: FloatArray
    samples_: tuple[_Sample, ...] = field(repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.samples_)

    def counts(self) -> dict[str, int]:
        """Number of samples per outcome (every key of :data:`STATUSES`)."""
        counts = dict.fromkeys(STATUSES, 0)
        for sample in self.samples_:
            counts[sample.status] += 1
        return counts

    def held_fraction(self) -> tuple[float, float, float]:
        """Fraction of all samples that held their bounds, with its 95 % Wilson interval.

        Returns
        -------
        (float, float, float)
            The fraction, the interval's lower and upper bound.
        """
        held = self.counts()["held"]
        low, high = wilson_interval(held, self.n)
        return held / self.n, low, high

    def samples(self) -> pd.DataFrame:
        """One row per sample: its number, outcome, drawn values and metrics.

        Returns
        -------
        pandas.DataFrame, shape (samples, n_columns)
            ``sample``, ``status``, ``message``, the drawn values (one column
            per component) and the kept metrics (one column per component:
            ``rms_error_last_x`` ..., SI units); NaN where a sample did not run.
        """
        import pandas as pd

        drawn_cols = list(dict.fromkeys(k for s in self.samples_ for k in s.drawn))
        metric_cols = [
            f"{name}_{label}" if label else name
            for name, labels in _KEPT_METRICS.items()
            for label in labels
        ]
        rows = []
        for s in self.samples_:
            row: dict[str, Any] = {"sample": s.index, "status": s.status, "message": s.message}
            row.update({k: s.drawn.get(k, math.nan) for k in drawn_cols})
            row.update({k: s.metrics.get(k, math.nan) for k in metric_cols})
            rows.append(row)
        frame = pd.DataFrame(
            rows, columns=["sample", "status", "message", *drawn_cols, *metric_cols]
        )
        if "sim.seed" in frame:
            seeds = [s.drawn.get("sim.seed") for s in self.samples_]
            frame["sim.seed"] = pd.array(seeds, dtype="UInt64")
        return frame

    def summary(self) -> pd.DataFrame:
        """Distribution of each metric over the samples that ran.

        Returns
        -------
        pandas.DataFrame
            One row per metric column; columns ``mean``, ``std``, ``min``,
            ``p05``, ``p50``, ``p95``, ``max`` and ``n`` (samples with a
            finite value).
        """
        import pandas as pd

        frame = self.samples()
        ran = frame[frame["status"].isin(["held", "violated"])]
        rows = {}
        for name, labels in _KEPT_METRICS.items():
            for label in labels:
                key = f"{name}_{label}" if label else name
                values = ran[key].to_numpy(dtype=np.float64)
                values = values[np.isfinite(values)]
                if values.size == 0:
                    rows[key] = dict.fromkeys(
                        ("mean", "std", "min", "p05", "p50", "p95", "max"), math.nan
                    ) | {"n": 0}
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
        stack = [s.envelope for s in self.samples_ if s.envelope is not None]
        if not stack:
            return np.full((3, self.t.size, 3), math.nan)
        return np.percentile(np.stack(stack), [5.0, 50.0, 95.0], axis=0)

    def definition(self) -> dict[str, Any]:
        """What defines the study: enough to run it again."""
        from .. import __version__

        vary = " ".join(f"--vary {v.describe()}" for v in self.variations)
        noise = "" if self.vary_noise_seed else " --fixed-noise-seed"
        return {
            "omnictrl_version": __version__,
            "scenario": self.base.name,
            "samples": self.n,
            "seed": self.seed,
            "vary_noise_seed": self.vary_noise_seed,
            "variations": [v.describe() for v in self.variations],
            "command": (
                f"omnictrl montecarlo scenario.toml --samples {self.n} --seed {self.seed}"
                f"{(' ' + vary) if vary else ''}{noise} --out DIR"
            ),
        }

    # -- figures ---------------------------------------------------------------

    def plot_envelope(self) -> Figure:
        """``|q - q_r|`` per axis over time: median and 5–95 % band, with the bound b1."""
        from matplotlib.figure import Figure

        env = self.envelope()
        fig = Figure(figsize=(9.0, 6.5), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
        units = ("m", "m", "rad")
        for i, ax in enumerate(axes):
            ax.fill_between(self.t, env[0, :, i], env[2, :, i], alpha=0.3, label="5–95 %")
            ax.plot(self.t, env[1, :, i], lw=1.2, label="median")
            ax.axhline(self.base.controller.b1[i], color="r", ls="--", lw=1, label="b1")
            ax.set_ylabel(f"|{_AXES[i]} − {_AXES[i]}_r| ({units[i]})")
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(f"True tracking error over {self.n} samples of “{self.base.name}”")
        return fig

    def plot_histograms(self) -> Figure:
        """Histograms of the RMS error over the last window and of the smallest margin."""
        from matplotlib.figure import Figure

        frame = self.samples()
        ran = frame[frame["status"].isin(["held", "violated"])]
        fig = Figure(figsize=(10.0, 3.2), layout="constrained")
        axes = fig.subplots(1, 4)
        for i, axis in enumerate(_AXES):
            values = ran[f"rms_error_last_{axis}"].dropna()
            axes[i].hist(values, bins=20)
            axes[i].set_xlabel(f"RMS error {axis} ({'rad' if axis == 'theta' else 'm'})")
        axes[3].hist(ran["margin_min"].dropna(), bins=20, color="C2")
        axes[3].axvline(0.0, color="r", ls="--", lw=1)
        axes[3].set_xlabel("smallest barrier margin")
        axes[0].set_ylabel("samples")
        return fig

    def plot_scatter(self) -> Figure:
        """Each drawn value against the RMS error of the last window, coloured by outcome."""
        from matplotlib.figure import Figure

        frame = self.samples()
        drawn = [c for s in self.samples_ for c in s.drawn if c != "sim.seed"]
        drawn = list(dict.fromkeys(drawn))[:6]
        fig = Figure(figsize=(3.2 * max(1, len(drawn)), 3.2), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, max(1, len(drawn))))
        worst = frame[["rms_error_last_x", "rms_error_last_y"]].max(axis=1)
        held = frame["status"] == "held"
        for ax, column in zip(axes, drawn, strict=False):
            ax.scatter(frame.loc[held, column], worst[held], s=10, label="held")
            ax.scatter(frame.loc[~held, column], worst[~held], s=10, c="r", label="not held")
            ax.set_xlabel(column)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("RMS error of the last window, max of x, y (m)")
        axes[0].legend(fontsize=8)
        if not drawn:
            axes[0].text(0.5, 0.5, "no varied parameter", ha="center", transform=axes[0].transAxes)
        return fig

    # -- writing ---------------------------------------------------------------

    def to_markdown(self) -> str:
        """The outcome counts and the metric distribution as Markdown."""
        counts = self.counts()
        frac, low, high = self.held_fraction()
        lines = [
            f"# Monte Carlo study of “{self.base.name}”",
            "",
            f"{self.n} samples, seed {self.seed}; varied: "
            + (", ".join(f"`{v.describe()}`" for v in self.variations) or "noise seed only"),
            "",
            "| outcome | samples |",
            "|---|---|",
            *(f"| {k} | {v} |" for k, v in counts.items()),
            "",
            f"Held the bounds: {100 * frac:.1f} % (95 % Wilson interval "
            f"{100 * low:.1f}–{100 * high:.1f} %).",
            "",
            "| metric | mean | std | min | p05 | p50 | p95 | max | n |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for key, row in self.summary().iterrows():
            cells = " | ".join(
                _fmt(row[c]) for c in ("mean", "std", "min", "p05", "p50", "p95", "max")
            )
            lines.append(f"| `{key}` | {cells} | {int(row['n'])} |")
        failures = [s for s in self.samples_ if s.status in ("invalid", "failed")]
        if failures:
            lines += ["", "Samples that did not run:", ""]
            lines += [f"- sample {s.index} ({s.status}): {s.message}" for s in failures[:20]]
        return "\n".join(lines) + "\n"

    def write(self, out: Path) -> list[str]:
        """Write the study into ``out`` (atomically; see :mod:`omnictrl.outputs`).

        Files: ``samples.csv``, ``summary.csv``, ``summary.md``,
        ``study.json``, ``scenario.toml`` (the nominal scenario, resolved),
        ``envelope.png``, ``histograms.png``, ``scatter.png`` and
        ``report.html``.

        Parameters
        ----------
        out : Path
            Destination directory (replaced if it exists).

        Returns
        -------
        list of str
            The names of the files written.
        """
        figures = {
            "envelope": self.plot_envelope,
            "histograms": self.plot_histograms,
            "scatter": self.plot_scatter,
        }
        names: list[str] = []

        def write(tmp: Path) -> None:
            self.samples().to_csv(tmp / "samples.csv", index=False)
            self.summary().to_csv(tmp / "summary.csv", index_label="metric")
            (tmp / "summary.md").write_text(self.to_markdown(), encoding="utf-8")
            write_json(tmp / "study.json", self.definition() | {"counts": self.counts()})
            (tmp / "scenario.toml").write_text(self.base.to_toml(), encoding="utf-8")
            paths = {}
            for stem, make in figures.items():
                paths[stem] = tmp / f"{stem}.png"
                make().savefig(paths[stem], dpi=110)
            (tmp / "report.html").write_text(self._html(paths), encoding="utf-8")
            names.extend(sorted(p.name for p in tmp.iterdir()))

        write_atomically(out, write)
        return names

    def _html(self, figures: Mapping[str, Path]) -> str:
        from ..output.report import markdown_page

        return markdown_page(
            f"omnictrl Monte Carlo — {self.base.name}",
            self.to_markdown(),
            figures,
            footer=self.definition()["command"],
        )


def _fmt(value: Any) -> str:
    v = float(value)
    return "n/a" if not math.isfinite(v) else f"{v:.4g}"


# ----------------------------------------------------------------------------
# command line
# ----------------------------------------------------------------------------


def add_montecarlo_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``montecarlo`` subcommand's options (besides NAME_OR_FILE and --set).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--samples", "-n", type=int, default=100, help="number of runs (100)")
    parser.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="FIELD=[DIST:]SPREAD",
        help=(
            "perturb a field: plant.m=30%% (uniform, +-30 %% of nominal), "
            "plant.Iv=normal:10%% (std 10 %%), initial.q=[0.05,0.05,0.1] (absolute); repeatable"
        ),
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the study (0)")
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel runs (default: number of CPUs)"
    )
    parser.add_argument(
        "--fixed-noise-seed",
        action="store_true",
        help="keep the scenario's sim.seed in every sample (default: draw one per sample)",
    )
    add_output_arguments(parser)


def main_montecarlo(args: argparse.Namespace) -> int:
    """Run ``omnictrl montecarlo``; ConfigError propagates (exit status 2).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (see :func:`add_montecarlo_arguments`).

    Returns
    -------
    int
        0 on success, 1 when the output directory cannot be written.
    """
    variations = [parse_variation(text) for text in args.vary]
    problem = check_out_dir(args.out, force=args.force)
    if problem is not None:
        print(f"omnictrl: error: {problem}", file=sys.stderr)
        return 1
    os.environ.setdefault("MPLBACKEND", "Agg")
    from rich.progress import Progress

    base = load_scenario(args.scenario, overrides=args.overrides)
    with Progress(transient=True, disable=not sys.stderr.isatty()) as bar:
        task = bar.add_task("samples", total=args.samples)
        study = monte_carlo(
            base,
            samples=args.samples,
            variations=variations,
            seed=args.seed,
            workers=args.workers,
            vary_noise_seed=not args.fixed_noise_seed,
            progress=lambda done, total: bar.update(task, completed=done),
        )
    study.write(args.out)
    counts = study.counts()
    frac, low, high = study.held_fraction()
    print(
        f"{study.n} samples of {base.name}: "
        + ", ".join(f"{k} {v}" for k, v in counts.items())
        + f"; held {100 * frac:.1f} % (95 % CI {100 * low:.1f}–{100 * high:.1f} %)"
    )
    print(f"written: {args.out}")
    return 0
