"""Output-rate observers for seed 003: the saturated nonlinear velocity observer (eqs. 21-22,
reconstructed, docs/models.md §5.3 step 6) and the Tee & Ge (2006) high-gain observer (§5.4).

Both estimate ḣ from samples of h alone. The saturated observer injects k Tanh(h̃/ε_o), so a
large initial or noisy output error drives the estimate with a bounded rate (no peaking); the
high-gain observer injects linearly with gains 1/ε, 1/ε², and peaks.

Each observes one robot (float gains, (2,) estimates) or the rows of a block ((n,) gains, (n, 2)
estimates, a period dt of (n, 1)), every row to the last bit the robot's own observer.
"""

from __future__ import annotations

import numpy as np


def _per_row(x: float | np.ndarray) -> float | np.ndarray:
    """One robot's gain as a float, or (n,) gains as an (n, 1) column against (n, 2) estimates."""
    x = np.asarray(x, float)
    return float(x) if x.ndim == 0 else x[:, None]


def _zeros(gain: float | np.ndarray) -> np.ndarray:
    """(2,) zeros for one robot, (n, 2) for n rows."""
    return np.zeros((*np.shape(gain)[:-1], 2))


class SaturatedVelocityObserver:
    """ĥ̇ = ẑ + k_o1 Tanh(h̃/ε_o),  ẑ̇ = a_model + k_o2 Tanh(h̃/ε_o),  h̃ = h - ĥ.

    a_model is the model acceleration of h (Ĝ_h τ_applied + f̂_h). Small-signal poles are the
    roots of s² + (k_o1/ε_o) s + k_o2/ε_o.

    Args:
        k1, k2: injection gains k_o1 [m/s], k_o2 [m/s²].
        eps: ε_o [m], the width of the linear region of the injection.
    """

    def __init__(self, k1: float | np.ndarray, k2: float | np.ndarray, eps: float | np.ndarray):
        self.k1, self.k2, self.eps = _per_row(k1), _per_row(k2), _per_row(eps)
        self.h_hat = _zeros(self.k1)
        self.z_hat = _zeros(self.k1)

    def reset(self, h0: np.ndarray, z0: np.ndarray | None = None) -> None:
        """ĥ(0) = h(0); ẑ(0) = z0, zero by default (robot at rest)."""
        self.h_hat = np.array(h0, float)
        self.z_hat = np.zeros_like(self.h_hat) if z0 is None else np.array(z0, float)

    def step(self, h: np.ndarray, a_model: np.ndarray, dt: float | np.ndarray) -> None:
        """One explicit Euler step from the measurement h taken at the current estimate's time."""
        inj = np.tanh((np.asarray(h, float) - self.h_hat) / self.eps)
        self.h_hat = self.h_hat + dt * (self.z_hat + self.k1 * inj)
        self.z_hat = self.z_hat + dt * (np.asarray(a_model, float) + self.k2 * inj)


class HighGainObserver:
    """Tee & Ge high-gain observer per output channel: ε π̇₁ = π₂, ε π̇₂ = -λ₁ π₂ - π₁ + h.

    ḣ ≈ π₂/ε. The poles are the roots of (ε s)² + λ₁ (ε s) + 1, at -1/ε (double) for λ₁ = 2. It is
    integrated with explicit Euler sub-steps, because one 20 ms step is unstable for small ε.

    Args:
        eps: ε [s].
        lam1: λ₁.
        substep: integration sub-step [s].
    """

    def __init__(self, eps: float | np.ndarray, lam1: float | np.ndarray, substep: float | np.ndarray = 1e-3):
        self.eps, self.lam1, self.substep = _per_row(eps), _per_row(lam1), _per_row(substep)
        self.pi1 = _zeros(self.eps)
        self.pi2 = _zeros(self.eps)

    def reset(self, pi1: np.ndarray, pi2: np.ndarray | None = None) -> None:
        self.pi1 = np.array(pi1, float)
        self.pi2 = np.zeros_like(self.pi1) if pi2 is None else np.array(pi2, float)

    @property
    def h_dot(self) -> np.ndarray:
        """Estimate of ḣ, π₂/ε."""
        return self.pi2 / self.eps

    def step(self, h: np.ndarray, dt: float | np.ndarray) -> None:
        """Integrate over dt with h held (zero-order hold of the sampled output)."""
        h = np.asarray(h, float)
        counts = np.maximum(1, np.ceil(dt / self.substep - 1e-9).astype(int))  # sub-steps, per row
        k = dt / counts / self.eps
        fewest = np.min(counts)
        for i in range(int(np.max(counts))):
            pi1 = self.pi1 + k * self.pi2
            pi2 = self.pi2 + k * (-self.lam1 * self.pi2 - self.pi1 + h)
            if i >= fewest:  # rows of fewer sub-steps have integrated their dt: they keep their state
                done = i >= counts
                pi1, pi2 = np.where(done, self.pi1, pi1), np.where(done, self.pi2, pi2)
            self.pi1, self.pi2 = pi1, pi2
