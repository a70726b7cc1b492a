"""What a study is made of and what it gives: variants, outcomes, the results table."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..analysis.claims import STATUSES
from ..scenario import Scenario

if TYPE_CHECKING:
    import pandas as pd

    from ..run.simulate import SimResult

__all__ = ["Outcome", "Results", "Variant", "flat_metrics"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Variant:
    """One run of a study: typed changes of the base scenario.

    Attributes
    ----------
    label : str
        Its name in tables (a controller name, ``"#12"``, ``"k1=0.5, k2=0.1"``).
    changes : Mapping of str to Any
        Dotted scenario field -> new value (``{"controller.k1": (1, 1, 1)}``),
        applied in order; a ``"model"`` field of a scenario without a
        ``[model]`` section first copies ``[plant]`` into it.
    columns : Mapping of str to Any
        What the results table shows for this variant besides its metrics
        (drawn values, grid coordinates, a controller's kind).
    """

    label: str
    changes: Mapping[str, Any] = field(default_factory=dict)
    columns: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Outcome:
    """What one variant gave.

    Attributes
    ----------
    variant : Variant
        The variant run.
    status : str
        One of :data:`~omnictrl.analysis.claims.STATUSES`.
    note : str
        Why it is not ``"held"``, with the time; ``""`` when it held.
    metrics : dict or None
        Its metrics (``None`` when it did not run).
    wall_s : float or None
        Wall time of the fastest simulation, s.
    n_steps : int
        Controller periods simulated.
    result : SimResult or None
        The trajectory, when the study keeps it.
    envelope : ndarray, shape (m, 3), or None
        ``|q - q_r|`` per axis on the study's time grid, when asked for.
    """

    variant: Variant
    status: str
    note: str = ""
    metrics: dict[str, Any] | None = None
    wall_s: float | None = None
    n_steps: int = 0
    result: SimResult | None = field(default=None, repr=False)
    envelope: FloatArray | None = field(default=None, repr=False)

    @property
    def label(self) -> str:
        """The variant's label."""
        return self.variant.label

    @property
    def held(self) -> bool:
        """Whether the run held every bound."""
        return self.status == "held"

    @property
    def us_per_step(self) -> float | None:
        """Wall time per controller period, µs."""
        if self.wall_s is None or self.n_steps <= 0:
            return None
        return self.wall_s / self.n_steps * 1e6


# ----------------------------------------------------------------------------
# the results table
# ----------------------------------------------------------------------------


def flat_metrics(metrics: Mapping[str, Any] | None) -> dict[str, Any]:
    """Metrics as scalar columns: per-axis lists as ``name_x``, ``name_y``, ``name_theta``.

    Per-wheel lists are ``name_1`` .. ``name_N``; ``None`` becomes NaN.
    """
    from ..analysis.metrics import AXES

    row: dict[str, Any] = {}
    for key, value in (metrics or {}).items():
        if isinstance(value, list):
            per_wheel = key.startswith("tau") or key.endswith("_wheel")
            labels = tuple(str(w) for w in range(1, len(value) + 1)) if per_wheel else AXES
            for label, v in zip(labels, value, strict=False):
                row[f"{key}_{label}"] = math.nan if v is None else v
        else:
            row[key] = math.nan if value is None else value
    return row


@dataclass(frozen=True)
class Results:
    """Every outcome of a study, and the one table of them.

    Attributes
    ----------
    base : Scenario
        The base scenario.
    outcomes : tuple of Outcome
        In variant order.
    """

    base: Scenario
    outcomes: tuple[Outcome, ...]

    def __len__(self) -> int:
        return len(self.outcomes)

    def __iter__(self) -> Iterator[Outcome]:
        return iter(self.outcomes)

    def counts(self) -> dict[str, int]:
        """Number of outcomes per status, every status listed (in :data:`STATUSES` order)."""
        return {s: sum(o.status == s for o in self.outcomes) for s in STATUSES}

    def held_rate(self, *, level: float = 0.95) -> tuple[float, float, float]:
        """Share of the runs that held, with its Wilson interval.

        Parameters
        ----------
        level : float, optional
            Confidence level of the interval.

        Returns
        -------
        (float, float, float)
            Share, lower and upper bound.
        """
        from ..analysis.stats import wilson_interval

        n = len(self.outcomes)
        k = sum(o.held for o in self.outcomes)
        low, high = wilson_interval(k, n, level=level)
        return k / n, low, high

    def table(self, *, timing: bool = True) -> pd.DataFrame:
        """One row per variant: label, status, note, the variant's columns, every metric.

        Parameters
        ----------
        timing : bool, optional
            Add the wall-time columns ``wall_s`` and ``us_per_step`` (they
            differ from run to run; a study that must reproduce its table
            bit for bit leaves them out).

        Returns
        -------
        pandas.DataFrame
            Missing values are NaN; per-axis metrics are ``name_x`` /
            ``name_y`` / ``name_theta`` (per wheel ``name_1`` ..).
        """
        import pandas as pd

        rows = []
        for o in self.outcomes:
            row: dict[str, Any] = {"label": o.label, "status": o.status, "note": o.note}
            row.update(o.variant.columns)
            row.update(flat_metrics(o.metrics))
            if timing:
                row["wall_s"] = math.nan if o.wall_s is None else o.wall_s
                row["us_per_step"] = math.nan if o.us_per_step is None else o.us_per_step
            rows.append(row)
        return pd.DataFrame(rows)
