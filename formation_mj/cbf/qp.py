"""The filter's quadratic program: min |u - u_hat|^2 subject to the barriers G u >= b, the input
limits low <= u <= high and the wheel-torque limits, solved by DAQP (a dual active-set solver,
docs/safety-filter.md §4: exact on these small dense problems, two-sided rows and simple bounds
natively, an exit flag for infeasibility, and deterministic)."""

from __future__ import annotations

from ctypes import c_int

import daqp
import numpy as np

BIG = 1e30  # DAQP's "no bound"


def solve(u_hat: np.ndarray, G: np.ndarray, b: np.ndarray, low: np.ndarray, high: np.ndarray,
          T: np.ndarray, t_low: np.ndarray, t_high: np.ndarray) -> np.ndarray | None:
    """The closest u to `u_hat` with G u >= b, low <= u <= high, t_low <= T u <= t_high; None when
    the problem is infeasible or the solver fails (DAQP's exit flag below 1)."""
    n = len(u_hat)
    A = np.vstack([G, T]).reshape(-1, n)
    upper = np.concatenate([np.minimum(high, BIG), np.full(len(b), BIG), t_high])
    lower = np.concatenate([np.maximum(low, -BIG), b, t_low])
    sense = np.zeros(len(upper), dtype=c_int)
    try:
        x, _, flag, _ = daqp.solve(np.eye(n), -np.asarray(u_hat, float), np.ascontiguousarray(A),
                                   np.ascontiguousarray(upper), np.ascontiguousarray(lower), sense)
    except Exception:  # a solver error is a failed solve: the caller brakes and counts it
        return None
    x = np.asarray(x, float)
    if flag < 1 or not np.isfinite(x).all():
        return None
    return x
