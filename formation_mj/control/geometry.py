"""Leader-follower geometry: l-psi (Desai/Das) and leader-frame Cartesian offsets.

Convention (README, docs/models.md §0-§1.2): angles CCW from +x; psi is the CCW angle from
the leader's heading to the ray from the leader's origin to the follower's look-ahead point
P_j = p_j + d e(theta_j); psi = pi is straight behind; gamma = theta_i + psi - theta_j.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def wrap(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def rot(theta: float) -> np.ndarray:
    """R(theta), body -> world."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


class LPsi(NamedTuple):
    l: float
    psi: float
    gamma: float


def l_psi(leader_pose: np.ndarray, follower_pose: np.ndarray, d: float) -> LPsi:
    """Separation l, bearing psi and gamma of a follower's look-ahead point from its leader.

    Args:
        leader_pose, follower_pose: (x, y, theta).
        d: the follower's look-ahead distance.
    """
    # scalar math: called every control step per follower, where numpy's per-call cost dominates
    xi, yi, ti = (float(v) for v in leader_pose)
    xj, yj, tj = (float(v) for v in follower_pose)
    px, py = xj + d * math.cos(tj) - xi, yj + d * math.sin(tj) - yi
    psi = _wrap1(math.atan2(py, px) - ti)
    return LPsi(math.hypot(px, py), psi, _wrap1(ti + psi - tj))


def l_psi_many(leader_pose: np.ndarray, follower_pose: np.ndarray, d: float | np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`l_psi` of many pairs at once: (n, 3) poses (x, y, theta) and d of shape () or (n,).

    Returns:
        (l, psi, gamma), each (n,).
    """
    ti, tj = leader_pose[:, 2], follower_pose[:, 2]
    px = follower_pose[:, 0] + d * np.cos(tj) - leader_pose[:, 0]
    py = follower_pose[:, 1] + d * np.sin(tj) - leader_pose[:, 1]
    psi = wrap(np.arctan2(py, px) - ti)
    return np.hypot(px, py), psi, wrap(ti + psi - tj)


def _wrap1(a: float) -> float:
    """`wrap` for one float."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def l_psi_rates(lp: LPsi, v_i: float, w_i: float, v_j: float, w_j: float, d: float) -> tuple[float, float]:
    """(l_dot, psi_dot) from the l-psi kinematics (docs/models.md §1.2); floats for one pair, (n,) arrays
    where `lp` and the velocities are arrays of n pairs."""
    l, psi, g = lp
    l_dot = v_j * np.cos(g) - v_i * np.cos(psi) + d * w_j * np.sin(g)
    psi_dot = (v_i * np.sin(psi) - v_j * np.sin(g) + d * w_j * np.cos(g)) / l - w_i
    if np.ndim(l_dot) == 0:
        return float(l_dot), float(psi_dot)
    return l_dot, psi_dot


def leader_frame_offset(leader_pose: np.ndarray, follower_pose: np.ndarray, d: float | np.ndarray) -> np.ndarray:
    """(l_X, l_Y): the follower's look-ahead point in the leader frame (docs/models.md §1.1).

    Poses (x, y, theta) of shape (3,), or (n, 3) rows with d of shape () or (n,): then (n, 2).
    """
    leader_pose, follower_pose = np.asarray(leader_pose), np.asarray(follower_pose)
    xi, yi, ti = (leader_pose[..., k] for k in range(3))
    xj, yj, tj = (follower_pose[..., k] for k in range(3))
    px, py = xj + d * np.cos(tj) - xi, yj + d * np.sin(tj) - yi
    c, s = np.cos(ti), np.sin(ti)
    return np.stack([c * px + s * py, -s * px + c * py], axis=-1)


def slot_position(leader_pose: np.ndarray, l_d: float, psi_d: float) -> np.ndarray:
    """Where the follower's look-ahead point should be: p_leader + l_d e(theta_leader + psi_d)."""
    x, y, t = leader_pose
    return np.array([x + l_d * np.cos(t + psi_d), y + l_d * np.sin(t + psi_d)])
