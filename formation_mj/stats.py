"""Small statistics over the seeds of a batch."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def t_interval(values: Iterable[float], level: float = 0.95) -> tuple[float, float, float, float]:
    """(mean, sample sd, lo, hi): the Student-t confidence interval of the mean of the finite
    values; lo = hi = nan below 3 values (two points give an interval too wide to mean anything)."""
    from scipy import stats

    x = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if x.size == 0:
        return math.nan, math.nan, math.nan, math.nan
    mean = float(np.mean(x))
    sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
    if x.size < 3:
        return mean, sd, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + level / 2, x.size - 1)) * sd / math.sqrt(x.size)
    return mean, sd, mean - half, mean + half
