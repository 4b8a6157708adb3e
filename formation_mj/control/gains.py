"""The sign and range each law's stability argument needs for its gains, and the check that
enforces them when a scenario is validated (docs/limits.md, "Gains").

A law declares `gain_ranges = {"alpha1": rate("exponential convergence of e_l"), ...}` for
every gain in its `defaults`; a `rate` (the decay rate of a first-order error, e' = -k e) is bounded
by the control period T as well, k T < 2, where the sampled loop stays stable. A number outside its
range is refused with the law's name and the reason, unless the scenario opts out with `allow_unstable_gains = "why"` (a study of
instability); a value of the wrong kind (a string for a number) is refused always.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # control.base builds on GainRange
    from formation_mj.control.base import Controller


@dataclass(frozen=True)
class GainRange:
    """What one gain may be.

    kind `number`: a number, or an array of numbers (each checked), within lo..hi (open ends
    where `lo_open` / `hi_open`); `flag`: true or false; `choice`: one of `choices`; `free`: any
    value the law's own `check` accepts (names, matrices whose condition is not elementwise).
    """

    why: str
    kind: str = "number"
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    integer: bool = False
    per_period: float | None = None  # a decay rate k of e' = -k e: k T must stay below this at period T

    def describe(self) -> str:
        if self.kind == "flag":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        what = "an integer" if self.integer else "a number"
        return f"{what} in {left}{self.lo:g}, {self.hi:g}{right}"

    def holds(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below


RATE_PER_PERIOD = 2.0  # the stability bound of e[n+1] = (1 - k T) e[n]: |1 - k T| < 1


def positive(why: str) -> GainRange:
    return GainRange(why, lo=0.0, lo_open=True, hi_open=True)


def rate(why: str) -> GainRange:
    """A positive rate k of a first-order error decay e' = -k e, which the law closes through a
    command held over each control period T: then e[n+1] = (1 - k T) e[n] (forward Euler, what a
    zero-order hold of the command gives to first order), which decays only for 0 < k T < 2 and
    oscillates with growing amplitude beyond; k T < 1 keeps it from overshooting."""
    return GainRange(why, lo=0.0, lo_open=True, hi_open=True, per_period=RATE_PER_PERIOD)


def non_negative(why: str) -> GainRange:
    return GainRange(why, lo=0.0, hi_open=True)


def between(lo: float, hi: float, why: str, *, lo_open: bool = False, hi_open: bool = False,
            integer: bool = False) -> GainRange:
    return GainRange(why, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, integer=integer)


def any_number(why: str) -> GainRange:
    return GainRange(why, lo_open=True, hi_open=True)


def flag(why: str) -> GainRange:
    return GainRange(why, kind="flag")


def choice(*values: Any, why: str) -> GainRange:
    return GainRange(why, kind="choice", choices=values)


def free(why: str) -> GainRange:
    return GainRange(why, kind="free")


class GainError(Exception):
    """A gain outside its range (`unstable`) or of the wrong kind; `key` is the gain's name."""

    def __init__(self, key: str, message: str, unstable: bool):
        self.key, self.message, self.unstable = key, message, unstable
        super().__init__(message)


def _numbers(value: Any) -> list[Any] | None:
    """The numbers of a number or a (nested) array of numbers; None when anything else is in it."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return [value]
    if isinstance(value, list | tuple):
        out: list[Any] = []
        for v in value:
            inner = _numbers(v)
            if inner is None:
                return None
            out += inner
        return out
    return None


def check_gains(law: str, ranges: Mapping[str, GainRange], gains: Mapping[str, Any], defaults: Mapping[str, Any],
                on_error: Callable[[GainError], None], period: float | None = None) -> None:
    """Check every declared gain of `law`; `on_error` receives each violation (it may raise).
    With the control `period`, a rate gain (`rate`) is checked against its sampled-loop bound too."""
    for key, value in gains.items():
        rng = ranges.get(key)
        if rng is None or rng.kind == "free" or (value is None and defaults.get(key) is None):
            continue
        if rng.kind == "flag":
            if not isinstance(value, bool):
                on_error(GainError(key, f"{law}: expected true or false ({rng.why}), got {value!r}", False))
            continue
        if rng.kind == "choice":
            if value not in rng.choices:
                on_error(GainError(key, f"{law}: expected {rng.describe()} ({rng.why}), got {value!r}", False))
            continue
        numbers = _numbers(value)
        scalar_only = defaults.get(key) is not None and not isinstance(defaults.get(key), list | tuple)
        if numbers is None or (scalar_only and isinstance(value, list | tuple)):
            shown = value if not isinstance(value, str) else f"the string {value!r}"
            on_error(GainError(key, f"{law}: expected {rng.describe()} ({rng.why}), got {shown}", False))
            continue
        for x in numbers:
            try:
                xf = float(x)
            except OverflowError:
                xf = math.inf if x > 0 else -math.inf
            if not math.isfinite(xf):
                on_error(GainError(key, f"{law}: expected a finite number, got {x}", False))
                break
            if rng.integer and not float(xf).is_integer():
                on_error(GainError(key, f"{law}: expected {rng.describe()} ({rng.why}), got {x}", False))
                break
            if not rng.holds(xf):
                on_error(GainError(key, f"{law}: {x:g} is outside {rng.describe()}, which its proof needs: {rng.why}",
                                   True))
                break
            if rng.per_period is not None and period is not None and not xf * period < rng.per_period:
                on_error(GainError(key, f"{law}: {key} = {x:g} at the control period of {period:g} s gives {key} T = "
                                        f"{xf * period:.3g}; the sampled loop e[n+1] = (1 - {key} T) e[n] decays only "
                                        f"for {key} T < {rng.per_period:g}: expected {key} < "
                                        f"{rng.per_period / period:.4g} ({rng.why})", True))
                break


def gain_rows(laws: Sequence[Controller], *keys: str) -> list[np.ndarray]:
    """Each gain of `keys` as an (n,) float array over a block's laws, row j the gain of laws[j]."""
    return [np.array([float(law.gains[k]) for law in laws]) for k in keys]
