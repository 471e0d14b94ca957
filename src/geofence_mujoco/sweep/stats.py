"""Small-sample statistics for the sweep report: Wilson score interval, quantiles.

The containment rate of a group is a binomial proportion; its confidence interval is the
Wilson (1927) score interval, which unlike the normal ("Wald") interval stays inside
[0, 1] and keeps its coverage at 0 or n successes out of n, the common case here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from statistics import NormalDist

import numpy as np

CONFIDENCE = 0.95
"""Two-sided confidence level of the reported intervals [-]."""
Z_95 = NormalDist().inv_cdf(0.5 + CONFIDENCE / 2.0)
"""Standard normal quantile for :data:`CONFIDENCE`, 1.959964 [-]."""


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Args:
        successes: number of successes k, 0 <= k <= n [-].
        trials: number of trials n >= 0 [-].
        z: standard normal quantile of the confidence level [-].

    Returns:
        (low, high) within [0, 1]; (nan, nan) for no trials.

    Raises:
        ValueError: k outside [0, n] or z <= 0.
    """
    if trials < 0 or not 0 <= successes <= trials or not z > 0.0:
        raise ValueError(f"need 0 <= successes <= trials and z > 0, got {successes}/{trials}, z={z}")
    if trials == 0:
        return math.nan, math.nan
    n, p, z2 = float(trials), successes / trials, z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def quantile(values: Sequence[float], q: float) -> float | None:
    """The q-quantile (linear interpolation, numpy's default), or None for no values."""
    if not len(values):
        return None
    return float(np.quantile(np.asarray(values, dtype=float), q))
