"""What a Robotarium user's script imports from `rps.utilities`, written here for the tests (rps is
not needed): the single-integrator <-> unicycle maps through a point ahead of the axle, a
single-integrator barrier certificate lifted to unicycles, a position controller, and the
distance-based formation law over a graph's Laplacian."""

from __future__ import annotations

import numpy as np


def ahead(poses: np.ndarray, distance: float) -> np.ndarray:
    """(2, N) points `distance` ahead of each robot's axle."""
    return poses[:2] + distance * np.vstack([np.cos(poses[2]), np.sin(poses[2])])


def si_to_uni(dxi: np.ndarray, poses: np.ndarray, distance: float) -> np.ndarray:
    """(2, N) velocities of the points ahead -> (v, omega) that move them so."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / distance])


def clip_norm(dxi: np.ndarray, top: float) -> np.ndarray:
    norms = np.linalg.norm(dxi, axis=0)
    return dxi * np.minimum(1.0, top / np.maximum(norms, 1e-12))


def qp_project(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray, iterations: int = 300) -> np.ndarray:
    """argmin ||u - u_nom||^2 subject to A u <= b: accelerated projected gradient on the dual
    (lambda >= 0 minimising 1/2 lambda' A A' lambda + lambda' (b - A u_nom)), u = u_nom - A' lambda."""
    G, c = A @ A.T, A @ u_nom - b
    step = 1.0 / max(np.linalg.eigvalsh(G)[-1], 1e-12)
    lam = y = np.zeros(len(b))
    t = 1.0
    for _ in range(iterations):
        new = np.maximum(0.0, y - step * (G @ y - c))
        t_next = (1 + np.sqrt(1 + 4 * t * t)) / 2
        y, lam, t = new + (t - 1) / t_next * (new - lam), new, t_next
    return u_nom - A.T @ lam


def si_barrier(dxi: np.ndarray, points: np.ndarray, safety: float, gamma: float = 100.0, near: float = 0.5) -> np.ndarray:
    """Velocities of the points nearest `dxi` that keep each pair at least `safety` apart:
    h = |p_i - p_j|^2 - safety^2, -2 (p_i - p_j).(u_i - u_j) <= gamma h^3, for the pairs nearer than `near`."""
    n = points.shape[1]
    rows, bounds = [], []
    for i in range(n - 1):
        for j in range(i + 1, n):
            e = points[:, i] - points[:, j]
            h = e @ e - safety ** 2
            if e @ e > near ** 2:
                continue  # far apart: the constraint cannot bind this step
            row = np.zeros(2 * n)
            row[2 * i:2 * i + 2], row[2 * j:2 * j + 2] = -2 * e, 2 * e
            rows.append(row)
            bounds.append(gamma * h ** 3)
    if not rows:
        return dxi
    u = qp_project(dxi.T.reshape(-1), np.array(rows), np.array(bounds))
    return u.reshape(n, 2).T


def position_controller(points: np.ndarray, goals: np.ndarray, gain: float, top: float) -> np.ndarray:
    return clip_norm(gain * (goals - points), top)


def formation_law(points: np.ndarray, edges: list[tuple[int, int]], spacing: dict[tuple[int, int], float],
                  gain: float) -> np.ndarray:
    """Distance-based formation control over the graph Laplacian's edges:
    u_i = gain * sum_j (|p_j - p_i|^2 - d_ij^2) (p_j - p_i)."""
    u = np.zeros_like(points)
    for i, j in edges:
        e = points[:, j] - points[:, i]
        w = e @ e - spacing[(i, j)] ** 2
        u[:, i] += gain * w * e
        u[:, j] -= gain * w * e
    return u
