"""The switching function of every sliding-mode law: sgn(s), or sat(s / phi) in a boundary layer.

The papers write the pure form sgn(s) (with sgn(0) = 0); a boundary layer of width phi > 0
replaces it by the linear saturation sat(s / phi), the usual remedy for chattering under a
sampled controller (Slotine & Li 1991, ch. 7.2). One function, so every law switches alike.
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.gains import GainRange, positive

# The gains of seed 002's l-psi sliding surface s = J e + K e_dot and reaching law
# s_dot = -kappa sgn(s) - eta s, shared by its proposed law and its comparison law.
LPSI_SMC_GAIN_RANGES: dict[str, GainRange] = {
    "J": positive("the sliding surface J e + e_dot is Hurwitz for J > 0"),
    "K": positive("s_dot = -kappa sgn(s) - eta s needs K > 0 in its Lyapunov argument"),
    "kappa": positive("reaching gain of -kappa sgn(s)"),
    "eta": positive("proportional reaching gain of -eta s"),
}


def switch(s: np.ndarray | float, boundary_layer: float | np.ndarray = 0.0) -> np.ndarray:
    """sgn(s) when `boundary_layer` == 0 (the papers' form), else sat(s / boundary_layer).

    Args:
        s: sliding surface value(s), any shape.
        boundary_layer: width phi >= 0 of the layer |s| <= phi where the output is s / phi; a float,
            or an array that broadcasts against `s` (one width per robot row, e.g. (n, 1)).

    Returns:
        An array of the shape of `s` with values in [-1, 1]; exactly 0 where s == 0.

    Raises:
        ValueError: if `boundary_layer` is negative.
    """
    phi = np.asarray(boundary_layer, dtype=float)
    if np.any(phi < 0.0):
        raise ValueError(f"boundary_layer must be >= 0, not {boundary_layer}")
    s = np.asarray(s, dtype=float)
    if not phi.any():
        return np.sign(s)
    if phi.all():
        return np.clip(s / phi, -1.0, 1.0)
    # rows with and without a layer: each row gets its own form
    return np.where(phi == 0.0, np.sign(s), np.clip(s / np.where(phi == 0.0, 1.0, phi), -1.0, 1.0))
