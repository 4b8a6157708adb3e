"""The barrier constraints of one world at one step, G u >= b on the stacked commands u of its
filtered robots (docs/safety-filter.md §2-§3).

For robots i, j with barrier points p_i, p_j and safe distance D, h = |p_i - p_j|^2 - D^2. A
first-order robot (velocity command) keeps h' >= -gamma h + max(0, -2 dp . (e_i - e_j)) (e: the
tracking error of its drive over the last period, the point's measured velocity minus the one
its command asked for: counted where it would bring the robots closer); a second-order robot
(acceleration, wrench, wheel torque) keeps h'' + 2 gamma h' + gamma^2 h >= 0. A pair of mixed
orders writes one row per order: the first-order row with the other robot moving at its measured
velocity, the second-order row with the other robot holding its body velocities (its drift, a
turning leader's centripetal acceleration); a robot that is not filtered is such a moving obstacle
to everyone. A pair of unicycles whose points lie ahead of their axles keeps their origins apart
through the points, h = |p_i - p_j|^2 - (D0 + sigma)^2 with sigma >= |d_i e_i - d_j e_j| (§2a): as
tight as the chassis for robots side by side, the look-ahead discs' for robots nose to nose. Obstacles are discs (a box:
its circumscribed disc), walls are half-planes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.cbf.points import FIRST, SECOND, Point

HEADING_EPS = 0.005  # m: how much sigma = sqrt(|q|^2 + eps^2) exceeds |q| at most (smooth where q = 0)


@dataclass
class Rows:
    """G u >= b, with h of each row and the robots each row involves."""

    G: np.ndarray
    b: np.ndarray
    h: np.ndarray
    robots: list[tuple[int, ...]]


def columns(points: Sequence[Point]) -> list[slice | None]:
    """Each robot's columns in the stacked command vector (None: not filtered)."""
    out: list[slice | None] = []
    start = 0
    for pt in points:
        if pt.level:
            width = pt.J.shape[1]
            out.append(slice(start, start + width))
            start += width
        else:
            out.append(None)
    return out


def world_rows(points: Sequence[Point], safe: np.ndarray, gain: float, errors: np.ndarray,
               discs: Sequence[tuple[np.ndarray, np.ndarray]], walls: tuple[float, float] | None,
               radii: np.ndarray) -> Rows:
    """All constraints of one world: every pair (safe[i, j]: their safe distance; NaN: not
    covered), every robot against each disc (centre, each robot's safe distance from it) and the walls
    at +-walls (each robot's `radii` plus the margin from them)."""
    cols = columns(points)
    n_var = sum(pt.J.shape[1] for pt in points if pt.level)
    G: list[np.ndarray] = []
    b: list[float] = []
    h: list[float] = []
    who: list[tuple[int, ...]] = []

    def add(row: tuple[np.ndarray, float, float], robots: tuple[int, ...]) -> None:
        G.append(row[0])
        b.append(row[1])
        h.append(row[2])
        who.append(robots)

    n = len(points)
    for i in range(n):
        for j in range(i + 1, n):
            if np.isnan(safe[i, j]) or not (points[i].level or points[j].level):
                continue
            for level in {points[i].level, points[j].level} - {0}:
                add(_pair(points, cols, n_var, i, j, level, safe[i, j], gain, errors), (i, j))
        if not points[i].level:
            continue
        for centre, dist in discs:
            add(_static(points[i], cols[i], n_var, centre, float(dist[i]), gain, errors[i]), (i,))
        if walls is not None:
            for axis in (0, 1):
                for sign in (1.0, -1.0):
                    add(_wall(points[i], cols[i], n_var, axis, sign, walls[axis] - radii[i], gain, errors[i]), (i,))
    return Rows(np.array(G).reshape(len(G), n_var), np.array(b, float), np.array(h, float), who)


def shared(rows: Rows, cols: Sequence[slice | None]) -> Rows:
    """The decentralised form: each row that binds several filtered robots split into one row per
    robot, each with its own terms and an equal share of the bound (the shares add up to the row:
    if each robot keeps its own, the pair's barrier holds)."""
    G, b, h, who = [], [], [], []
    for g, bound, value, robots in zip(rows.G, rows.b, rows.h, rows.robots, strict=True):
        mine = [i for i in robots if (col := cols[i]) is not None and np.any(g[col] != 0.0)]
        if len(mine) <= 1:
            G.append(g), b.append(bound), h.append(value), who.append(robots)  # type: ignore[func-returns-value]
            continue
        for i in mine:
            own = np.zeros_like(g)
            own[cols[i]] = g[cols[i]]
            G.append(own), b.append(bound / len(mine)), h.append(value), who.append((i,))  # type: ignore[func-returns-value]
    return Rows(np.array(G).reshape(len(G), rows.G.shape[1]), np.array(b, float), np.array(h, float), who)


def _pair(points: Sequence[Point], cols: Sequence[slice | None], n_var: int, i: int, j: int, level: int,
          dist: float, gain: float, errors: np.ndarray) -> tuple[np.ndarray, float, float]:
    """One row of pair (i, j) for the robots of `level` (the other one: a moving obstacle)."""
    a, c = points[i], points[j]
    dp, dv = a.p - c.p, a.v - c.v
    k = _heading(a, c, dist)
    D = dist if k is None else k.D
    h = float(dp @ dp - D * D)
    hdot = float(2.0 * dp @ dv) - (0.0 if k is None else 2.0 * D * k.sdot)
    g = np.zeros(n_var)
    bound = 0.0
    for pt, col, sign in ((a, cols[i], 1.0), (c, cols[j], -1.0)):
        mine = pt.level == level and col is not None
        if mine:
            g[col] = sign * 2.0 * (dp @ pt.J)
            if level == SECOND:
                bound -= sign * 2.0 * float(dp @ pt.c)
        elif level == SECOND:  # the other robot: its drift, what it does holding its body velocities
            bound -= sign * 2.0 * float(dp @ pt.c)
        if k is not None and pt.turn is not None and pt.turn.d > 0.0:
            # -2 D sigma' (first order) or -2 D sigma'' (second): this robot's yaw rate or acceleration
            coef = -2.0 * D * sign * pt.turn.d * float(k.q @ pt.turn.n) / k.sigma
            if mine and pt.turn.yaw is not None:
                g[col] += coef * pt.turn.yaw
            elif level == FIRST:
                bound -= coef * pt.turn.omega  # the other robot turning at its measured rate
    if level == FIRST:
        # the other robot's velocity is a constant: h' = 2 dp . (J_i u_i - v_j) (or -i, +j)
        for pt, sign in ((a, 1.0), (c, -1.0)):
            if pt.level != FIRST:
                bound -= sign * 2.0 * float(dp @ pt.v)
        lag = sum((sign * errors[k_] for k_, pt, sign in ((i, a, 1.0), (j, c, -1.0)) if pt.level == FIRST), np.zeros(2))
        bound += -gain * h + max(0.0, -2.0 * float(dp @ lag))
    else:
        bound += -2.0 * float(dv @ dv) - 2.0 * gain * hdot - gain * gain * h
        if k is not None:
            bound += 2.0 * k.sdot * k.sdot + 2.0 * D * k.sdd0
    return g, bound, h


@dataclass
class _Headings:
    """The heading terms of a unicycle pair: q = d_i e_i - d_j e_j, sigma = sqrt(|q|^2 + eps^2),
    its rate sdot and the part of its second derivative that no command sets (sdd0), and the
    pair's safe distance D = D0 + sigma between the points (D0: between the origins)."""

    q: np.ndarray
    sigma: float
    sdot: float
    sdd0: float
    D: float


def _heading(a: Point, c: Point, dist: float) -> _Headings | None:
    """The heading terms of pair (a, c), None unless both are unicycles and one point lies ahead."""
    if a.turn is None or c.turn is None or (a.turn.d == 0.0 and c.turn.d == 0.0):
        return None
    ta, tc = a.turn, c.turn
    q = ta.d * ta.e - tc.d * tc.e
    qd = ta.d * ta.omega * ta.n - tc.d * tc.omega * tc.n
    sigma = float(np.sqrt(q @ q + HEADING_EPS * HEADING_EPS))
    sdot = float(q @ qd) / sigma
    curl = ta.d * ta.omega ** 2 * float(q @ ta.e) - tc.d * tc.omega ** 2 * float(q @ tc.e)
    sdd0 = (float(qd @ qd) - sdot * sdot - curl) / sigma
    return _Headings(q, sigma, sdot, sdd0, dist - ta.extra - tc.extra + sigma)


def _static(pt: Point, col: slice | None, n_var: int, centre: np.ndarray, dist: float, gain: float,
            error: np.ndarray) -> tuple[np.ndarray, float, float]:
    """One robot against a disc: the pair row with a partner at rest."""
    dp = pt.p - centre
    h = float(dp @ dp - dist * dist)
    g = np.zeros(n_var)
    g[col] = 2.0 * (dp @ pt.J)
    if pt.level == FIRST:
        return g, -gain * h + max(0.0, -2.0 * float(dp @ error)), h
    return g, -2.0 * float(pt.v @ pt.v) - 2.0 * float(dp @ pt.c) - 4.0 * gain * float(dp @ pt.v) - gain * gain * h, h


def _wall(pt: Point, col: slice | None, n_var: int, axis: int, sign: float, reach: float, gain: float,
          error: np.ndarray) -> tuple[np.ndarray, float, float]:
    """One robot against the wall at sign * (reach + its radius) on `axis`: h = reach - sign p."""
    h = float(reach - sign * pt.p[axis])
    g = np.zeros(n_var)
    g[col] = -sign * pt.J[axis]
    if pt.level == FIRST:
        return g, -gain * h + max(0.0, sign * float(error[axis])), h
    return g, sign * float(pt.c[axis]) + 2.0 * gain * sign * float(pt.v[axis]) - gain * gain * h, h
