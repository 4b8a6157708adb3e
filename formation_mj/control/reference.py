"""What the loop and the laws get as a leader reference: `Reference`, a function of time.

`sample(t)` gives one `ReferenceSample`; `sample_many(ts)` the same fields at many instants in one
vectorised evaluation (the loop tabulates every control instant with it); calling the object is
`sample`, so it stands as `Observation.reference`. The types scenario files name are built by
`formation_mj.scenario.profiles`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from formation_mj.control.base import ReferenceSample
from formation_mj.control.geometry import wrap

# peak_speed samples this densely [s].
_PEAK_STEP = 1e-3
_CHUNK = 200_000


class Reference(ABC):
    """A leader reference as a function of time t >= 0.

    theta is wrapped to (-pi, pi]; v is the signed forward speed, so v e(theta) = dp always.
    Calling the object is `sample`, so it can stand as `Observation.reference`.
    """

    def sample(self, t: float) -> ReferenceSample:
        """The reference at one instant."""
        s = self.sample_many(np.array([t], dtype=float))
        return ReferenceSample(
            p=s["p"][0].copy(), dp=s["dp"][0].copy(), ddp=s["ddp"][0].copy(), theta=float(s["theta"][0]),
            v=float(s["v"][0]), omega=float(s["omega"][0]), dv=float(s["dv"][0]), domega=float(s["domega"][0]),
        )

    __call__ = sample

    def sample_many(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """Vectorised samples at times t (n,).

        Returns:
            p, dp, ddp (n, 2); theta, v, omega, dv, domega (n,).
        """
        t = _check_times(t)
        out = self._eval(t)
        out["theta"] = np.asarray(wrap(out["theta"]), dtype=float)
        return out

    def peak_speed(self, duration: float) -> tuple[float, float]:
        """(max |v|, max |omega|) over [0, duration], sampled every millisecond."""
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f"duration must be finite and >= 0, got {duration}")
        n = max(2, math.ceil(duration / _PEAK_STEP) + 1)
        v_max = w_max = 0.0
        for start in range(0, n, _CHUNK):
            t = np.arange(start, min(start + _CHUNK, n)) * (duration / (n - 1))
            v, w = self._rates(t)
            v_max, w_max = max(v_max, float(np.max(np.abs(v)))), max(w_max, float(np.max(np.abs(w))))
        return v_max, w_max

    @abstractmethod
    def _eval(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """All sample fields at valid times t (n,); theta need not be wrapped."""

    def _rates(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = self._eval(t)
        return s["v"], s["omega"]


def _check_times(t: Any) -> np.ndarray:
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError(f"sample times must be a 1-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError("sample times must be finite and >= 0")
    return t
