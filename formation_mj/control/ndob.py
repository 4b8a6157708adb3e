"""Nonlinear disturbance observer with a linear gain (Chen et al. 2000; seed 002 eq. 12-15, docs/models.md §1.4).

For x_dot = f(x) + g1(x) u + g2 d with p(x) = L x the observer is

    p_dot = -L g2 p - L (g2 L x + f(x) + g1(x) u),      d_hat = p + L x,

so that d_hat_dot = H (d - d_hat) with H = L g2: for constant d the estimate error decays as
exp(-H t). Seed 002 uses the l-psi state space of its eq. 8, x = (l, l_dot, psi, psi_dot),
x_dot = A x + B1 u + B2 d, with B1 from `lpsi_input_matrix` (derivation in docs/seed002.md §2).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.control.geometry import matvec

# Seed 002 eq. 8: two double integrators (l and psi); d enters the accelerations.
LPSI_A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
LPSI_B2 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
# Seed 002 §V, the literal reading of the garbled print (docs/models.md §4.5): H = L B2 = [[2, 0.1], [2, 1]].
SEED002_GAIN = ((0.0, 2.0, 0.0, 0.1), (0.0, 2.0, 0.0, 1.0))


def lpsi_input_matrix(G: np.ndarray) -> np.ndarray:
    """B1 (4, 2) of seed 002 eq. 8, or (n, 4, 2) for G (n, 2, 2): the rows of G in the l_ddot and psi_ddot rows."""
    b1 = np.zeros((*G.shape[:-2], 4, 2))
    b1[..., 1, :], b1[..., 3, :] = G[..., 0, :], G[..., 1, :]
    return b1


class DisturbanceObserver:
    """The NDOB above for a state of size n and a disturbance of size m, for one robot or for rows of robots.

    The internal state p is advanced by explicit Euler over each sampling interval, with x and u
    held at their values at the start of the interval (the input is zero-order held, so this
    is what the plant saw). Euler on the linear part -H p is stable for dt < 2 / max Re eig(H)
    (0.92 s for seed 002's gain); the sampled x leaves an estimate lag of about dt / 2.

    Rows: a gain of shape (r, m, n) runs r observers, one per robot, each on its own row of x
    (r, n), f and g1 u (r, n), dt () or (r,); p, d_hat are (r, m). Every operation is row by row.

    Args:
        gain: L (m, n), or (r, m, n) one per row.
        g2: the disturbance input matrix (n, m), constant, shared by the rows.

    Raises:
        ValueError: if the shapes disagree or an eigenvalue of H = L g2 has a non-positive real part
            (the estimate error would not decay).
    """

    def __init__(self, gain: np.ndarray | Sequence[Sequence[float]], g2: np.ndarray):
        self.gain = np.array(gain, dtype=float)
        self.g2 = np.array(g2, dtype=float)
        if self.gain.ndim < 2 or self.g2.shape != self.gain.shape[-2:][::-1]:
            raise ValueError(f"gain L {self.gain.shape} and g2 {self.g2.shape} must be (m, n) and (n, m)")
        self.H = self.gain @ self.g2
        if np.any(np.linalg.eigvals(self.H).real <= 0.0):
            raise ValueError(f"H = L g2 = {self.H.tolist()} needs eigenvalues with positive real parts")
        self.p = np.zeros(self.gain.shape[:-1])

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of H: the decay rates of the estimate error [1/s], (m,) or (r, m)."""
        return np.linalg.eigvals(self.H)

    def reset(self, x: np.ndarray, d_hat: np.ndarray | None = None) -> None:
        """p(0) = d_hat(0) - L x(0); d_hat(0) = 0 unless given."""
        d0 = np.zeros(self.gain.shape[:-1]) if d_hat is None else np.asarray(d_hat, float)
        self.p = d0 - matvec(self.gain, np.asarray(x, float))

    def estimate(self, x: np.ndarray) -> np.ndarray:
        """d_hat = p + L x at the current state x (n,) or (r, n)."""
        return self.p + matvec(self.gain, np.asarray(x, float))

    def update(self, x: np.ndarray, f: np.ndarray, g1u: np.ndarray, dt: float | np.ndarray) -> None:
        """Advance p over one interval dt from the state x, drift f(x) and input term g1(x) u at its start."""
        x = np.asarray(x, float)
        drive = matvec(self.g2, matvec(self.gain, x)) + np.asarray(f, float) + g1u
        p_dot = matvec(-self.H, self.p) - matvec(self.gain, drive)
        self.p = self.p + np.asarray(dt, float)[..., None] * p_dot


def lpsi_observer(gain: np.ndarray | Sequence[Sequence[float]] = SEED002_GAIN) -> DisturbanceObserver:
    """The NDOB on seed 002's l-psi state space (x = (l, l_dot, psi, psi_dot), d in the accelerations);
    gain (2, 4), or (r, 2, 4) for r robots."""
    return DisturbanceObserver(gain, LPSI_B2)
