"""A leader and three followers in the Robotarium's style: the leader drives its look-ahead point to
a goal, the followers hold a square with it by the distance-based formation law over the complete
graph's Laplacian (rps_style.formation_law); every command goes through set_velocities."""

from __future__ import annotations

import numpy as np
from rps_style import ahead, clip_norm, formation_law, position_controller, si_to_uni

N = 4
LOOKAHEAD = 0.05  # m: the point each robot's single-integrator command moves
SIDE = 0.3
# the square: leader 0 at the front right, follower 1 behind it, 2 diagonal, 3 beside it
SHAPE = np.array([[0.0, -SIDE, -SIDE, 0.0], [0.0, 0.0, -SIDE, -SIDE]])
EDGES = [(i, j) for i in range(N) for j in range(i + 1, N)]
SPACING = {(i, j): float(np.linalg.norm(SHAPE[:, i] - SHAPE[:, j])) for i, j in EDGES}
# follower 3 starts below the arena (y < -1: outside BOUNDARIES), followers 1 and 2 0.13 m apart (too close)
INITIAL = np.array([[-1.2, -1.45, -1.45, -1.2], [-0.6, -0.55, -0.68, -1.05], [0.0, 0.0, 0.0, 0.3]])
GOAL = np.array([[0.2], [-0.6]])
STEPS = 900


def run(r) -> np.ndarray:
    """Drive `r` (a Robotarium) for STEPS steps; returns the last look-ahead points (2, N)."""
    for _ in range(STEPS):
        x = r.get_poses()
        p = ahead(x, LOOKAHEAD)
        dxi = clip_norm(formation_law(p, EDGES, SPACING, gain=10.0), 0.15)
        dxi[:, :1] = position_controller(p[:, :1], GOAL, gain=1.0, top=0.08)
        r.set_velocities(np.arange(N), si_to_uni(dxi, x, LOOKAHEAD))
        r.step()
    return ahead(r.get_poses(), LOOKAHEAD)


def spacing_errors(points: np.ndarray) -> np.ndarray:
    """| |p_i - p_j| - d_ij | of every edge with a follower (all edges here)."""
    return np.array([abs(np.linalg.norm(points[:, i] - points[:, j]) - SPACING[(i, j)]) for i, j in EDGES])
