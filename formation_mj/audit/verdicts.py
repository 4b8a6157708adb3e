"""How the audit decides, at alpha = 0.05, from one value per seed (the worst robot's).

- Threshold claims (`below`, `above`, `within`): the 95 % Student t interval of the mean over the
  seeds. `holds` when the whole interval lies on the claimed side of the threshold, `does not
  hold` when it lies wholly on the other side, `inconclusive` when it straddles the threshold
  (and below 3 seeds, where there is no interval).
- Comparative claims (`less_than`: the claimed law's value < threshold x each other law's), per
  seed pair: d = log(a / b) - log(threshold) (`paired = "ratio"`) or d = a - threshold b
  (`"difference"`, for values that can be 0), against the claim's margin delta (log(1 + margin)
  for a ratio, the margin itself for a difference). With `method = "t"` the 95 % t interval of
  mean d: `holds` when it lies below -delta against every other law, `does not hold` when it lies
  above +delta against some law, else `inconclusive`: an effect inside the margin never holds.
  With `method = "sign"` (or when some of the other law's values are not finite, e.g. it never
  settles), the exact two-sided sign test of d against -delta (holds) and +delta (does not hold)
  decides at p < 0.05. A sign test over fewer than 6 seeds cannot reach p < 0.05 (its smallest
  p is 2 / 2^n): the decision is then marked unreachable (`undecidable in --quick` in quick mode).
- A seed whose claimed value is not finite (the run failed, or the event never happened) makes
  the claim `does not hold`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.stats import sign_test, t_interval

ALPHA = 0.05
LEVEL = 1.0 - ALPHA
HOLDS, FAILS, INCONCLUSIVE, NOT_APPLICABLE = "holds", "does not hold", "inconclusive", "not applicable"
BY_CONSTRUCTION = "not applicable (by construction)"  # the plant makes the claim true whatever the law does
UNDECIDABLE = "undecidable in --quick"  # the quick run is too short or has too few seeds to decide
VERDICTS = (HOLDS, FAILS, INCONCLUSIVE, NOT_APPLICABLE, BY_CONSTRUCTION, UNDECIDABLE)
TESTS = ("below", "above", "within", "less_than")


@dataclass(frozen=True)
class Decision:
    verdict: str
    detail: str  # the statistic that decided, in words
    reachable: bool = True  # False: the test cannot reach alpha with this many seeds


def sign_test_can_decide(n: int) -> bool:
    """Whether an exact two-sided sign test over n seeds can reach p < alpha (smallest p: 2 / 2^n)."""
    return 2.0 * 0.5**n < ALPHA


def _g(x: float) -> str:
    return f"{x:.4g}"


def decide_threshold(test: str, threshold: float, values: Sequence[float]) -> Decision:
    """Verdict of `below` / `above` / `within` from the seeds' values."""
    x = np.asarray(values, float)
    bad = int(np.sum(~np.isfinite(x)))
    if bad:
        return Decision(FAILS, f"{bad} of {x.size} seeds give no finite value (the event did not happen in the window, "
                               "or the run failed)")
    mean, _, lo, hi = t_interval(x, LEVEL)
    detail = f"mean {_g(mean)}, 95 % CI [{_g(lo)}, {_g(hi)}], n = {x.size}"
    if not math.isfinite(lo):
        return Decision(INCONCLUSIVE, f"mean {_g(mean)}, n = {x.size}: no interval below 3 seeds", reachable=False)
    if test == "below":
        ok, bad_side = hi < threshold, lo > threshold
    elif test == "above":
        ok, bad_side = lo > threshold, hi < threshold
    else:  # within: |value - 1| <= threshold
        ok = 1.0 - threshold <= lo and hi <= 1.0 + threshold
        bad_side = hi < 1.0 - threshold or lo > 1.0 + threshold
    return Decision(HOLDS if ok else FAILS if bad_side else INCONCLUSIVE, detail)


def paired_d(a: np.ndarray, b: np.ndarray, threshold: float, paired: str) -> np.ndarray:
    """Per-seed d of the claimed law (a) against another (b); d < 0 where the claim holds.
    A non-finite b (the other law never got there) counts as the claimed law lower."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if paired == "ratio":
            if np.any(a <= 0) or np.any(b[np.isfinite(b)] <= 0):
                raise ValueError("a ratio comparison needs positive values; use paired = \"difference\"")
            d = np.log(a) - np.log(b) - math.log(threshold)
        else:
            d = a - threshold * b
    return np.where(np.isfinite(b), d, -np.inf)


def margin_delta(margin: float, paired: str) -> float:
    """The margin on the scale of d: log(1 + margin) for a ratio, the margin itself for a difference."""
    return math.log1p(margin) if paired == "ratio" else margin


def _compare_one(d: np.ndarray, method: str, delta: float) -> tuple[str, str, bool]:
    if method == "t" and np.all(np.isfinite(d)):
        mean, _, lo, hi = t_interval(d, LEVEL)
        if not math.isfinite(lo):
            return INCONCLUSIVE, f"mean d {_g(mean)}: no interval below 3 seeds", False
        verdict = HOLDS if hi < -delta else FAILS if lo > delta else INCONCLUSIVE
        return verdict, f"d mean {_g(mean)}, 95 % CI [{_g(lo)}, {_g(hi)}], margin +-{_g(delta)}", True
    how = "sign test" + ("" if method == "sign" else " (another law's value is not finite)")
    if not sign_test_can_decide(d.size):
        return INCONCLUSIVE, f"{how}: {d.size} seeds cannot reach p < {ALPHA:g} (needs 6)", False
    neg, _, p_low = sign_test(d + delta)  # lower than the other by more than the margin
    _, pos, p_high = sign_test(d - delta)  # higher by more than the margin
    verdict = HOLDS if p_low < ALPHA and neg > d.size / 2 else FAILS if p_high < ALPHA and pos > d.size / 2 \
        else INCONCLUSIVE
    return verdict, (f"{how}, margin +-{_g(delta)}: {neg} lower, p = {p_low:.3g}; {pos} higher, "
                     f"p = {p_high:.3g}"), True


def decide_comparison(claimed: Sequence[float], others: Sequence[Sequence[float]], threshold: float, *,
                      paired: str = "ratio", method: str = "t", margin: float = 0.0) -> Decision:
    """Verdict of `less_than`: the claimed law's values against each other law's, seed by seed;
    an effect inside `margin` (relative for a ratio, absolute for a difference) is inconclusive."""
    a = np.asarray(claimed, float)
    bad = int(np.sum(~np.isfinite(a)))
    if bad:
        return Decision(FAILS, f"{bad} of {a.size} seeds of the claimed law give no finite value")
    delta = margin_delta(margin, paired)
    verdicts, details, reachable = [], [], True
    for k, b in enumerate(others, start=1):
        v, detail, ok = _compare_one(paired_d(a, np.asarray(b, float), threshold, paired), method, delta)
        verdicts.append(v)
        details.append(f"vs #{k}: {detail}")
        reachable = reachable and ok
    verdict = FAILS if FAILS in verdicts else HOLDS if all(v == HOLDS for v in verdicts) else INCONCLUSIVE
    # a rival that already fails decides, whatever the others could not
    return Decision(verdict, f"n = {a.size}; " + "; ".join(details), reachable or verdict == FAILS)


def decide(test: str, threshold: float, per_law: Sequence[Sequence[float]], *, paired: str = "ratio",
           method: str = "t", margin: float = 0.0) -> Decision:
    """per_law: the seeds' values of the claimed law, then of each law it is compared with."""
    if test == "less_than":
        return decide_comparison(per_law[0], per_law[1:], threshold, paired=paired, method=method, margin=margin)
    return decide_threshold(test, threshold, per_law[0])


def nearest_flips(verdict_at: Callable[[float], str], x0: float, candidates: Sequence[float],
                  refine: int = 30) -> list[tuple[float, str]]:
    """The nearest values below and above x0 (among `candidates`, then bisected `refine` times)
    at which `verdict_at` gives another verdict than at x0: [(value, verdict there)], 0-2 items."""
    here = verdict_at(x0)
    out = []
    for side in (sorted((c for c in candidates if c < x0), reverse=True), sorted(c for c in candidates if c > x0)):
        inside = x0
        for c in side:
            v = verdict_at(c)
            if v != here:
                outside = c
                for _ in range(refine):
                    mid = 0.5 * (inside + outside)
                    if verdict_at(mid) == here:
                        inside = mid
                    else:
                        outside = mid
                out.append((outside, verdict_at(outside)))
                break
            inside = c
    return out


def threshold_candidates(threshold: float) -> list[float]:
    """A geometric grid from threshold / 1000 to threshold x 1000 (4 points per octave)."""
    return [threshold * 2.0 ** (k / 4) for k in range(-40, 41) if k]
