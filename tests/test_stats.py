"""formation_mj.stats against textbook values (Student t tables, exact binomial sums)."""

import math

import numpy as np
import pytest

from formation_mj.stats import betainc, paired_interval, sign_test, t_cdf, t_interval, t_quantile


@pytest.mark.parametrize(("df", "q"), [(1, 12.706204736), (2, 4.302652730), (4, 2.776445105), (9, 2.262157163),
                                       (19, 2.093024054), (30, 2.042272456), (99, 1.984216952)])
def test_t_quantile_matches_the_table(df, q):
    assert t_quantile(0.975, df) == pytest.approx(q, rel=1e-8)
    assert t_quantile(0.025, df) == pytest.approx(-q, rel=1e-8)


def test_t_cdf_and_betainc_known_values():
    assert t_cdf(0.0, 5) == 0.5
    assert t_cdf(1.0, 1) == pytest.approx(0.75)  # Cauchy: 1/2 + atan(1)/pi
    assert betainc(1.0, 1.0, 0.3) == pytest.approx(0.3)
    assert betainc(2.0, 3.0, 0.4) == pytest.approx(0.5248)  # 1 - sum of binomial terms, exact


def test_t_interval_values_and_small_samples():
    x = [1.0, 2.0, 3.0, 4.0, 5.0]
    mean, sd, lo, hi = t_interval(x)
    half = 2.776445105 * math.sqrt(2.5) / math.sqrt(5)
    assert (mean, sd) == (3.0, pytest.approx(math.sqrt(2.5)))
    assert (lo, hi) == (pytest.approx(3 - half), pytest.approx(3 + half))
    m2, _, lo2, hi2 = t_interval([1.0, 2.0])
    assert m2 == 1.5 and math.isnan(lo2) and math.isnan(hi2)


def test_paired_interval_removes_the_common_seed_effect():
    rng = np.random.default_rng(0)
    seed_effect = rng.normal(0, 1.0, 10)  # large spread between seeds, shared by both laws
    a, b = 5 + seed_effect, 5.1 + seed_effect + rng.normal(0, 0.01, 10)
    mean, _, _, hi = paired_interval(a, b)
    assert hi < 0 and mean == pytest.approx(-0.1, abs=0.02)
    _, _, lo_u, hi_u = t_interval(a - 0)  # unpaired, the same samples straddle anything near 5
    assert hi_u - lo_u > 1.0
    r_mean, _, _, r_hi = paired_interval([2.0, 4.0, 8.0], [4.0, 8.0, 16.0], log=True)
    assert r_mean == pytest.approx(math.log(0.5)) and r_hi == pytest.approx(math.log(0.5))
    with pytest.raises(ValueError):
        paired_interval([0.0, 1.0, 2.0], [1.0, 1.0, 1.0], log=True)


def test_sign_test_exact_binomial():
    assert sign_test([-1] * 10) == (10, 0, pytest.approx(2 / 1024))
    neg, pos, p = sign_test([-1, -1, -1, -1, -1, -1, -1, -1, 1, 1])
    assert (neg, pos) == (8, 2) and p == pytest.approx(2 * (1 + 10 + 45) / 1024)
    assert sign_test([0.0, 0.0])[2] == 1.0
