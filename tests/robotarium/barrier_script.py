"""Ten robots crossing an ellipse to the opposite point, in the Robotarium's style: a position
controller on the points ahead of the axles, a barrier certificate that keeps those points apart,
the single-integrator commands mapped to unicycles."""

from __future__ import annotations

import numpy as np
from rps_style import ahead, clip_norm, position_controller, si_barrier, si_to_uni

N = 10
LOOKAHEAD = 0.05  # m
# points 0.05 m ahead kept 0.2 m apart keep the points 0.025 m ahead (the too-close check's) 0.15 m
# apart, beyond COLLISION_DIAMETER = 0.135 m
SAFETY = 0.2
TOP = 0.09  # m/s: with the turn it implies, inside the wheel-speed limit
ANGLES = np.linspace(0, 2 * np.pi, N, endpoint=False) + 0.1
A, B = 1.1, 0.65  # the ellipse's half-axes [m]


VEER = -0.35  # rad: every robot veers right of its goal, so the crowd in the middle turns as a roundabout


def rotate(dxi: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.vstack([c * dxi[0] - s * dxi[1], s * dxi[0] + c * dxi[1]])


def initial() -> np.ndarray:
    heading = ANGLES + np.pi
    return np.vstack([A * np.cos(ANGLES), B * np.sin(ANGLES), np.arctan2(np.sin(heading), np.cos(heading))])


GOALS = np.vstack([A * np.cos(ANGLES + np.pi), B * np.sin(ANGLES + np.pi)])


def run(r, steps: int) -> np.ndarray:
    """Drive `r` for `steps` steps; returns the last points ahead (2, N)."""
    for _ in range(steps):
        x = r.get_poses()
        p = ahead(x, LOOKAHEAD)
        dxi = rotate(position_controller(p, GOALS, gain=1.0, top=TOP), VEER)
        dxi = clip_norm(si_barrier(dxi, p, SAFETY), TOP)
        r.set_velocities(np.arange(N), si_to_uni(dxi, x, LOOKAHEAD))
        r.step()
    return ahead(r.get_poses(), LOOKAHEAD)
