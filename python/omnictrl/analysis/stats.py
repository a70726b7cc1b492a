"""Statistics of study outcomes."""

from __future__ import annotations

__all__ = ["wilson_interval"]


def wilson_interval(successes: int, n: int, *, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (without continuity correction).

    As Newcombe (1998) writes it, with ``z`` the normal quantile of
    ``(1 + level) / 2``; the bound at ``successes = 0`` is 0 and at
    ``successes = n`` is 1.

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
    from math import sqrt

    from scipy.special import ndtri  # scipy.stats would take a second to import

    if not 0 <= successes <= n or n < 1:
        raise ValueError(f"successes = {successes}, n = {n}: allowed: 0 <= successes <= n, n >= 1")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level = {level}: allowed range: > 0 and < 1")
    p = successes / n
    z = ndtri(0.5 + 0.5 * level)
    denom = 2 * (n + z**2)
    centre = (2 * n * p + z**2) / denom
    delta = z / denom * sqrt(4 * n * p * (1 - p) + z**2)
    low = 0.0 if successes == 0 else centre - delta
    high = 1.0 if successes == n else centre + delta
    return float(low), float(high)
