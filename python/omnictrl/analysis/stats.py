"""Statistics of study outcomes."""

from __future__ import annotations

__all__ = ["wilson_interval"]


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

    Examples
    --------
    >>> low, high = wilson_interval(50, 100)
    >>> round(low, 3), round(high, 3)
    (0.404, 0.596)
    """
    from scipy.stats import binomtest

    ci = binomtest(successes, n).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)
