"""Leader-follower geometry: l-psi (Desai/Das) and leader-frame Cartesian offsets.

Convention (README, docs/models.md §0-§1.2): angles CCW from +x; psi is the CCW angle from
the leader's heading to the ray from the leader's origin to the follower's look-ahead point
P_j = p_j + d e(theta_j); psi = pi is straight behind; gamma = theta_i + psi - theta_j.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, overload

import numpy as np


@overload
def wrap(angle: float) -> float: ...


@overload
def wrap(angle: np.ndarray) -> np.ndarray: ...


def wrap(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def rot(theta: float) -> np.ndarray:
    """R(theta), body -> world."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def rotations(theta: float | np.ndarray) -> np.ndarray:
    """R(theta): (2, 2) for a float, (n, 2, 2) C-ordered for (n,) angles. `matvec(rotations(th), v)`
    is, row for row and to the last bit, `rot(th_j) @ v_j`, and `matvec(rotations(th).transpose(0, 2, 1), v)`
    is `rot(th_j).T @ v_j` (hand-written sums of products are not: the 2-D product may fuse them)."""
    c, s = np.cos(theta), np.sin(theta)
    r = np.empty((*np.shape(c), 2, 2))
    r[..., 0, 0], r[..., 0, 1], r[..., 1, 0], r[..., 1, 1] = c, -s, s, c
    return r


def pair(a: float | np.ndarray, b: float | np.ndarray) -> np.ndarray:
    """(a, b) as a (2,) vector, or as (n, 2) rows of (n,) a and b (one of them may be a float), as
    `np.stack(..., -1)` gives them, in fewer calls."""
    out = np.empty((*np.shape(a if np.ndim(a) >= np.ndim(b) else b), 2))
    out[..., 0], out[..., 1] = a, b
    return out


def pow2(x: float | np.ndarray) -> np.ndarray:
    """x² by the C library's pow, as a Python float's `x ** 2` gives it: numpy's `arr ** 2`, and
    `np.power` of a 0-d array or with a scalar exponent, square instead (x * x), which rounds
    apart now and then."""
    if np.ndim(x) == 0:
        return np.float64(x) ** 2
    return np.power(x, np.full_like(x, 2.0))


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x row by row: A (..., m, k) (or one (m, k) for all rows), x (..., k) -> (..., m).

    Each row is the same BLAS product as the 2-D `A @ x` of one robot, to the last bit (a
    hand-written sum of products is not: BLAS may fuse them).
    """
    return (A @ x[..., None])[..., 0]


class LPsi(NamedTuple):
    """Separation, bearing and gamma: floats for one pair, (n,) arrays for n pairs."""

    l: float | np.ndarray
    psi: float | np.ndarray
    gamma: float | np.ndarray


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


def l_psi_rates(lp: LPsi, v_i: float | np.ndarray, w_i: float | np.ndarray, v_j: float | np.ndarray,
                w_j: float | np.ndarray, d: float | np.ndarray) -> tuple[Any, Any]:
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
