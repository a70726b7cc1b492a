"""What a tuning study searches and scores: parameters, objectives, the study's definition."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from ...errors import ConfigError
from ...scenario import Scenario
from ..variations import Variation

__all__ = [
    "AGGREGATES",
    "CMAES_PENALTY",
    "LOG_RATIO",
    "MAX_ROBUST_SAMPLES",
    "MAX_TRIALS",
    "NSGA2_POPULATION",
    "SAMPLERS",
    "SUMMARY_METRICS",
    "Objective",
    "TuneDefinition",
    "TuneParam",
    "check_int",
    "check_start",
    "hold_columns",
    "parse_objective",
    "parse_param",
    "summary_columns",
    "trial_changes",
]

#: Most trials one study runs.
MAX_TRIALS = 100_000
#: Most robust samples per trial.
MAX_ROBUST_SAMPLES = 10_000
#: The search algorithms (``auto``: NSGA-II for several objectives, TPE for one).
SAMPLERS: tuple[str, ...] = ("auto", "tpe", "cmaes", "nsga2", "random")
#: How a metric is reduced over the robust samples.
AGGREGATES: tuple[str, ...] = ("mean", "max")
#: Ranges with HI / LO above this are searched on a log scale unless told otherwise.
LOG_RATIO = 10.0
#: Individuals per generation of NSGA-II.
NSGA2_POPULATION = 16
#: What every trial records besides its objectives (mean over the samples; ``tau_peak``
#: the largest, ``margin_min`` the smallest), for the tables of the report.
SUMMARY_METRICS: dict[str, tuple[str, str]] = {
    "rms_error_last_total": ("mean", "RMS error, last window (norm over the axes)"),
    "control_energy": ("mean", "control energy, N²m²s"),
    "chattering": ("mean", "torque variation, N·m/s"),
    "tau_peak": ("max", "peak torque, N·m"),
    "sat_fraction": ("mean", "share of the time a wheel saturates"),
    "margin_min": ("min", "smallest barrier margin"),
}
#: The labels a component of a 3-vector field may be given by, besides its index.
_COMPONENTS = {"x": 0, "y": 1, "theta": 2, "0": 0, "1": 1, "2": 2}
#: An offset that puts every infeasible trial behind every feasible one for CMA-ES,
#: which has no constraint function (it ranks values, so the size is arbitrary).
CMAES_PENALTY = 1e12


# ----------------------------------------------------------------------------
# what is tuned, and against what
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TuneParam:
    """One searched setting: a number, a whole 3-vector, or one component of one.

    Attributes
    ----------
    field : str
        Dotted scenario field, ``"section.key"`` (e.g. ``"controller.k1"``).
    low, high : float
        The search range, ``low < high``, in the field's unit.
    log : bool
        Search ``log(value)`` uniformly (needs ``low > 0``).
    component : int or None
        ``None``: the whole field (a 3-vector field gets the same value on
        every axis); 0, 1 or 2: that component only, the others keeping the
        base scenario's values (or another parameter's).
    """

    field: str
    low: float
    high: float
    log: bool = False
    component: int | None = None

    @property
    def name(self) -> str:
        """Its name in tables and in the study: ``controller.k1`` or ``controller.k1[0]``."""
        return self.field if self.component is None else f"{self.field}[{self.component}]"

    def describe(self) -> str:
        """The parameter in the syntax :func:`parse_param` reads."""
        scale = ":log" if self.log else ":linear"
        return f"{self.name}={self.low:g}:{self.high:g}{scale}"


_PARAM = re.compile(
    r"^(?P<field>[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*)"
    r"(?:\[(?P<component>[^\]]*)\])?$"
)


def parse_param(text: str) -> list[TuneParam]:
    """Read a searched setting written as ``FIELD[COMPONENT]=LO:HI[:log|:linear]``.

    ``FIELD=LO:HI`` searches one value (a 3-vector field gets it on every
    axis); ``FIELD[i]=LO:HI`` (``i`` = 0, 1, 2 or x, y, theta) one
    component; ``FIELD[*]=LO:HI`` each component on its own (three
    parameters). The scale is logarithmic when ``LO > 0`` and ``HI / LO >
    10`` unless ``:linear`` is given; ``:log`` asks for it.

    Parameters
    ----------
    text : str
        E.g. ``"controller.k1=0.1:10"``, ``"controller.k2[*]=0.05:50:log"``,
        ``"controller.b1[theta]=0.2:0.6"``.

    Returns
    -------
    list of TuneParam
        One, or three for ``[*]``.

    Raises
    ------
    ConfigError
        With field ``"param"`` when the text is malformed or the range is
        empty (``LO >= HI``), not finite, or not positive on a log scale.
        Whether the field exists and is numeric is checked against a
        scenario by :func:`tune`.

    Examples
    --------
    >>> parse_param("controller.k1=0.1:10")
    [TuneParam(field='controller.k1', low=0.1, high=10.0, log=True, component=None)]
    >>> [p.name for p in parse_param("controller.k2[*]=1:5")]
    ['controller.k2[0]', 'controller.k2[1]', 'controller.k2[2]']
    """
    name, sep, body = text.partition("=")
    match = _PARAM.match(name.strip())
    example = "e.g. controller.k1=0.1:10, controller.k2[*]=0.05:50:log"
    if not sep or match is None:
        raise ConfigError(
            f"param {text!r}: expected FIELD=LO:HI or FIELD[i]=LO:HI, {example}", "param"
        )
    parts = [p.strip() for p in body.split(":")]
    scale: str | None = None
    if len(parts) == 3:
        scale = parts.pop()
        if scale not in ("log", "linear"):
            raise ConfigError(
                f"param {text!r}: scale {scale!r}: allowed values: log, linear", "param"
            )
    if len(parts) != 2:
        raise ConfigError(f"param {text!r}: expected a range LO:HI, {example}", "param")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(
            f"param {text!r}: the range {body!r} is not two numbers LO:HI", "param"
        ) from None
    field_name = match.group("field")
    if not (math.isfinite(low) and math.isfinite(high)) or not low < high:
        raise ConfigError(
            f"param {field_name}: range {low:g}:{high:g}: allowed: finite LO < HI", "param"
        )
    if scale == "log" and low <= 0.0:
        raise ConfigError(
            f"param {field_name}: range {low:g}:{high:g}: a log scale needs LO > 0", "param"
        )
    log = scale == "log" or (scale is None and low > 0.0 and high / low > LOG_RATIO)
    spec = match.group("component")
    if spec is None:
        return [TuneParam(field_name, low, high, log)]
    spec = spec.strip()
    if spec == "*":
        return [TuneParam(field_name, low, high, log, i) for i in range(3)]
    if spec not in _COMPONENTS:
        raise ConfigError(
            f"param {text!r}: component [{spec}]: allowed: 0, 1, 2, x, y, theta or *", "param"
        )
    return [TuneParam(field_name, low, high, log, _COMPONENTS[spec])]


@dataclass(frozen=True)
class Objective:
    """A metric to minimise (or maximise) over the robust samples.

    Attributes
    ----------
    metric : str
        A scalar column of the results table (``rms_error_last_total``,
        ``control_energy``, ``chattering``, ``rms_error_last_x``, ...).
    direction : {"minimize", "maximize"}
        Which way is better.
    """

    metric: str
    direction: Literal["minimize", "maximize"] = "minimize"

    def describe(self) -> str:
        """The objective as :func:`parse_objective` reads it."""
        return self.metric if self.direction == "minimize" else f"{self.metric}:max"

    def better(self, a: float, b: float) -> bool:
        """Whether ``a`` is strictly better than ``b``."""
        return a < b if self.direction == "minimize" else a > b


def parse_objective(text: str) -> Objective:
    """Read an objective written as ``METRIC`` or ``METRIC:min`` / ``METRIC:max``.

    Parameters
    ----------
    text : str
        E.g. ``"rms_error_last_total"``, ``"margin_min:max"``.

    Returns
    -------
    Objective
        Whether the metric exists is checked by :func:`tune`.

    Raises
    ------
    ConfigError
        With field ``"objective"`` for a malformed text.

    Examples
    --------
    >>> parse_objective("margin_min:max")
    Objective(metric='margin_min', direction='maximize')
    """
    metric, sep, way = text.strip().partition(":")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", metric) or way not in (
        ("", "min", "max") if sep else ("",)
    ):
        raise ConfigError(
            f"objective {text!r}: expected METRIC, METRIC:min or METRIC:max, "
            "e.g. rms_error_last_total",
            "objective",
        )
    return Objective(metric, "maximize" if way == "max" else "minimize")


# ----------------------------------------------------------------------------
# one trial
# ----------------------------------------------------------------------------


def trial_changes(
    params: Sequence[TuneParam], values: Mapping[str, float], base: Scenario
) -> dict[str, Any]:
    """The typed scenario changes of a trial's values."""
    raw = base.to_dict()
    changes: dict[str, Any] = {}
    for p in params:
        section, _, key = p.field.partition(".")
        current = raw.get("plant" if section == "model" and "model" not in raw else section, {})
        nominal = current.get(key)
        value = float(values[p.name])
        if p.component is None:
            changes[p.field] = (value,) * 3 if isinstance(nominal, list) else value
        else:
            vector = list(changes.get(p.field, nominal))
            vector[p.component] = value
            changes[p.field] = tuple(vector)
    return changes


def check_int(value: Any, name: str, *, low: int, high: int) -> int:
    """``value`` if it is an integer in ``low..high``; else a ConfigError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(f"{name} {value!r}: allowed range: {low}..{high}", name)
    return value


@dataclass(frozen=True)
class TuneDefinition:
    """Everything that defines a study except its length (so it can be resumed).

    Attributes
    ----------
    scenario : str
        The base scenario's name.
    scenario_toml : str
        The base scenario, resolved (every field).
    params : tuple of TuneParam
    objectives : tuple of Objective
    robust : tuple of Variation
    robust_samples : int
    seed : int
    hold_rate : float or None
    sampler : str
        The resolved sampler (never ``"auto"``).
    aggregate : str
    batch : int
        Trials asked of the sampler at once.
    start : tuple of dict
        Points tried first (parameter name -> value), e.g. the best trials
        of a cheaper study; the sampler takes over after them.
    """

    scenario: str
    scenario_toml: str
    params: tuple[TuneParam, ...]
    objectives: tuple[Objective, ...]
    robust: tuple[Variation, ...]
    robust_samples: int
    seed: int
    hold_rate: float | None
    sampler: str
    aggregate: str
    batch: int
    start: tuple[dict[str, float], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready form (what a resumed study must match)."""
        return {
            "scenario": self.scenario,
            "scenario_toml": self.scenario_toml,
            "params": [p.describe() for p in self.params],
            "objectives": [o.describe() for o in self.objectives],
            "robust": [v.describe() for v in self.robust],
            "robust_samples": self.robust_samples,
            "seed": self.seed,
            "hold_rate": self.hold_rate,
            "sampler": self.sampler,
            "aggregate": self.aggregate,
            "batch": self.batch,
            "start": [dict(point) for point in self.start],
        }

    def command(self, trials: int) -> str:
        """The command that runs this study (on its resolved scenario file)."""
        parts = ["omnictrl tune scenario.toml"]
        parts += [f"--param {p.describe()}" for p in self.params]
        parts += [f"--objective {o.describe()}" for o in self.objectives]
        parts += [f"--robust {v.describe()}" for v in self.robust]
        if self.robust_samples:
            parts.append(f"--robust-samples {self.robust_samples}")
        if self.hold_rate is not None:
            parts.append(f"--hold-rate {self.hold_rate:g}")
        parts += [
            f"--sampler {self.sampler}",
            f"--aggregate {self.aggregate}",
            f"--batch {self.batch}",
            *(["--start START.csv"] if self.start else []),
            f"--trials {trials}",
            f"--seed {self.seed}",
            "--out DIR",
        ]
        return " ".join(parts)


def check_start(
    points: Sequence[Mapping[str, Any]], params: Sequence[TuneParam]
) -> tuple[dict[str, float], ...]:
    """Warm-start points checked against the searched ranges.

    Parameters
    ----------
    points : sequence of Mapping
        Each maps every parameter name (:attr:`TuneParam.name`) to a value;
        other keys (a trials table's objectives, say) are ignored.
    params : sequence of TuneParam
        What is searched.

    Returns
    -------
    tuple of dict
        One ``{name: float}`` per point, in order.

    Raises
    ------
    ConfigError
        With field ``"start"`` for a point that misses a parameter or lies
        outside its range.
    """
    checked = []
    for i, point in enumerate(points):
        values: dict[str, float] = {}
        for p in params:
            if p.name not in point:
                raise ConfigError(f"start point {i}: no value of {p.name}", "start")
            try:
                value = float(point[p.name])
            except (TypeError, ValueError):
                raise ConfigError(
                    f"start point {i}: {p.name} = {point[p.name]!r} is not a number", "start"
                ) from None
            if not p.low <= value <= p.high:
                raise ConfigError(
                    f"start point {i}: {p.name} = {value:g}: allowed range: "
                    f"{p.low:g}..{p.high:g} (the --param range)",
                    "start",
                )
            values[p.name] = value
        checked.append(values)
    return tuple(checked)


def summary_columns(summary: Mapping[str, float]) -> dict[str, float]:
    """The summary metrics as columns named by their reduction: ``mean_control_energy``."""
    return {f"{SUMMARY_METRICS[k][0]}_{k}": v for k, v in summary.items()}


def hold_columns(feasible: bool, held: int, n: int, low: float) -> dict[str, Any]:
    return {
        "feasible": bool(feasible),
        "held": int(held),
        "n": int(n),
        "hold_rate": held / n if n else math.nan,
        "hold_rate_low": low,
    }
