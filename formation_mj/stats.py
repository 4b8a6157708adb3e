"""Small-sample statistics over seeds: Student t intervals, paired comparisons and the sign test.

Pure numpy and math (no scipy dependency): the t quantile is found by bisection on the Student t
distribution function, written through the regularised incomplete beta function (continued
fraction, as in Numerical Recipes §6.4). docs/audit.md states how the audit uses these.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

MIN_INTERVAL = 3  # fewer values: no interval (lo = hi = nan)


def _beta_cf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        m2 = 2 * m
        for aa in (m * (b - m) * x / ((qam + m2) * (a + m2)), -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + aa / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function I_x(a, b), 0 <= x <= 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_cf(a, b, x) / a
    return 1.0 - front * _beta_cf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with `df` degrees of freedom."""
    tail = 0.5 * betainc(0.5 * df, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, df: float) -> float:
    """The p-quantile of Student's t (0 < p < 1), by bisection to 1e-12."""
    if not 0.0 < p < 1.0:
        raise ValueError("expected 0 < p < 1")
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < p:
        hi *= 2.0
    while hi - lo > 1e-12 * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if t_cdf(mid, df) < p else (lo, mid)
    return 0.5 * (lo + hi)


def t_interval(values: Sequence[float] | np.ndarray, level: float = 0.95) -> tuple[float, float, float, float]:
    """(mean, sample sd, lo, hi): the two-sided `level` t confidence interval of the mean.

    Non-finite values are not dropped: a nan makes every output nan. Below 3 values lo = hi = nan
    (and sd = nan for a single value)."""
    x = np.asarray(values, float)
    n = x.size
    if n == 0:
        return (math.nan,) * 4
    mean = float(np.mean(x))
    sd = float(np.std(x, ddof=1)) if n > 1 else math.nan
    if n < MIN_INTERVAL or not math.isfinite(sd):
        return mean, sd, math.nan, math.nan
    half = t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n)
    return mean, sd, mean - half, mean + half


def paired_differences(a: Sequence[float], b: Sequence[float], *, log: bool = False) -> np.ndarray:
    """a_i - b_i per pair, or log(a_i / b_i) (both positive) when `log`."""
    x, y = np.asarray(a, float), np.asarray(b, float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length ({x.size} vs {y.size})")
    if log:
        if np.any(x <= 0) or np.any(y <= 0):
            raise ValueError("a ratio comparison needs positive values")
        return np.log(x) - np.log(y)
    return x - y


def paired_interval(a: Sequence[float], b: Sequence[float], level: float = 0.95, *,
                    log: bool = False) -> tuple[float, float, float, float]:
    """t interval of the mean paired difference (of log ratios when `log`): (mean, sd, lo, hi)."""
    return t_interval(paired_differences(a, b, log=log), level)


def sign_test(differences: Sequence[float] | np.ndarray) -> tuple[int, int, float]:
    """Two-sided exact sign test of median 0: (n negative, n positive, p). Zeros are dropped."""
    d = np.asarray(differences, float)
    neg, pos = int(np.sum(d < 0)), int(np.sum(d > 0))
    n = neg + pos
    if n == 0:
        return 0, 0, 1.0
    k = min(neg, pos)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return neg, pos, min(1.0, 2.0 * tail)
