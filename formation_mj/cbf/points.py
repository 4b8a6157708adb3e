"""Each robot's barrier point and how its command moves it (docs/safety-filter.md §1).

A unicycle's point is its look-ahead point p = c + d e(theta), which its (v, omega) steer in any
direction; an omni robot's point is its centre. A command enters the barriers through one affine
map: the point's velocity p' = J u (a velocity command, first order) or its acceleration
p'' = J u + c (acceleration, wrench and wheel-torque commands, second order). Car-like commands
(`drive_steer`) are not filtered: the robot is a moving obstacle to the others (§5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formation_mj.params import RobotParams

FIRST, SECOND = 1, 2  # barrier order: velocity commands, and commands that set an acceleration
LEVELS = {"velocity": FIRST, "acceleration": SECOND, "wrench": SECOND, "wheel_torque": SECOND}


@dataclass
class Point:
    """One robot at one step: its barrier point p, its velocity v = p', the order of its barrier
    (0: not filtered, a moving obstacle), the command map J (2, m) and drift c (2,) (second order:
    p'' = J u + c; first order: the point's acceleration while it holds its body velocities, what
    a second-order partner's row assumes of it), and for second order the command -> body
    acceleration map A, the command -> wheel torque map T (with offset t0) and the body velocities
    `body` that A's accelerations change; for first order, T maps the command to the wheel rates
    it needs."""

    p: np.ndarray
    v: np.ndarray
    level: int
    J: np.ndarray
    c: np.ndarray
    A: np.ndarray | None = None
    T: np.ndarray | None = None
    t0: np.ndarray | None = None
    body: np.ndarray | None = None  # second order: the body velocities its acceleration acts on
    turn: Turn | None = None  # a unicycle's heading terms (the pair barrier of §2a); None: omni, or unknown


@dataclass
class Turn:
    """What the heading-aware pair barrier needs of a unicycle: its point's offset d ahead of the
    origin, how much larger the disc about the point is than the one about the origin (`extra`,
    d for a round chassis), the heading's unit vectors e, n, the measured yaw rate, and the row
    that maps the command to the yaw rate (first order) or yaw acceleration (second order); None
    for a robot the filter does not steer."""

    d: float
    extra: float
    e: np.ndarray
    n: np.ndarray
    omega: float
    yaw: np.ndarray | None


def offset(params: RobotParams, ahead: float | None = None) -> float:
    """Distance d of the barrier point ahead of the body origin [m]: `ahead` where given, else a
    unicycle's look-ahead; 0 for omni robots (their centre moves in every direction)."""
    if params.holonomic:
        return 0.0
    return params.lookahead if ahead is None else ahead


def cover_radius(params: RobotParams, d: float) -> float:
    """Radius of the disc about the barrier point, d ahead of the origin, that covers the robot's
    footprint [m]."""
    fp = params.footprint
    if fp is None:
        return params.body_radius + d
    # the footprint is hull(vertices) + disc(radius) in the body frame (footprint.py)
    return float(np.max(np.hypot(fp.vertices[:, 0] - d, fp.vertices[:, 1]))) + fp.radius

def point(params: RobotParams, kind: str, width: int, row: np.ndarray, d: float) -> Point:
    """The robot's `Point`, d ahead of its origin, for a command of `kind` and `width` at the
    measured state row (x, y, theta, u, w, omega, ...)."""
    x, y, th, u, w, om = (float(v) for v in row[:6])
    e, n = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    p = np.array([x, y]) + d * e
    v = u * e + (w + d * om) * n
    level = LEVELS.get(kind, 0)
    holo = params.holonomic if kind == "wheel_torque" else width == 3
    # the point's velocity or acceleration per body value: (u, omega) or (u, w, omega)
    body = np.column_stack([e, n, np.zeros(2)]) if holo else np.column_stack([e, d * n])
    extra = cover_radius(params, d) - cover_radius(params, 0.0)
    if level == 0 or (kind == "wheel_torque" and width != params.n_wheels):
        turn = None if params.holonomic else Turn(d, extra, e, n, om, None)
        return Point(p, v, 0, np.zeros((2, width)), np.zeros(2), turn=turn)
    if level == FIRST:  # T: the wheel rates the velocities need (the rolling map B^T, params.py)
        rolling = params.wheel_matrix.T[:, [0, 1, 2] if holo else [0, 2]]
        turn = None if holo else Turn(d, extra, e, n, om, np.array([0.0, 1.0]))
        drift = om * np.array([-v[1], v[0]])  # the point at constant body velocities: turning with omega
        return Point(p, v, FIRST, body, drift, None, rolling, np.zeros(params.n_wheels), turn=turn)
    # second order: the body acceleration a the command sets, and its wheel torques
    exerted = slice(None) if holo else slice(None, None, 2)
    inertia = np.array([params.mass_effective, params.mass_effective, params.inertia_effective])[exerted]
    B = params.wheel_matrix[exerted]
    alloc = np.linalg.pinv(B)
    # a unicycle's drift: the Coriolis terms of the look-ahead point, and the CoM offset's (drive.py)
    c = np.zeros(2) if holo else u * om * n - d * om * om * e
    md = params.mass * params.com_offset
    bias = np.zeros(len(inertia)) if holo else np.array([-md * om * om, md * u * om])
    if kind == "acceleration":
        A, T = np.eye(width), alloc @ np.diag(inertia)
    elif kind == "wrench":
        A, T = np.diag(1.0 / inertia), alloc
    else:  # wheel torques: the body acceleration of their wrench
        A, T = (B / inertia[:, None]), np.eye(params.n_wheels)
    t0 = alloc @ bias if kind == "acceleration" else np.zeros(T.shape[0])
    turn = None if holo else Turn(d, extra, e, n, om, A[-1])
    return Point(p, v, SECOND, body @ A, c, A, T, t0, np.array([u, w, om])[exerted], turn=turn)


def torque_bounds(params: RobotParams, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) wheel torques the motors can deliver now: the current limit and the DC-motor
    line at +-V_max at the measured wheel rates (params.py)."""
    m = params.motor
    k, r, lim = m.k_wheel, m.resistance, m.torque_limit
    emf = k * np.asarray(rates, float)
    return np.maximum(-lim, k / r * (-m.v_max - emf)), np.minimum(lim, k / r * (m.v_max - emf))
