"""The check that comes first, for every filtered world of a loop at once (docs/safety-filter.md §4,
"Checked first"): which worlds' commands already satisfy every barrier, so that they pass on
untouched without building a program.

It evaluates the first-order barrier conditions of §2 at the laws' commands, on arrays over all
the robots, pairs, discs and walls of all the worlds: for each robot its barrier point p, its
measured velocity p', the velocity its command asks for (J u) and its drive's tracking error; for
each row the condition's slack (its left side less its right); a pair of unicycles with a point
ahead uses the heading-aware distance and yaw-rate terms of §2a, as `barriers._pair` does
(`_headings`). A world passes when every slack
exceeds `TOL`, far beyond the rounding of either evaluation, so a world that passes here passes
the world's own exact check as well (`WorldFilter.filter`). Every other world, and every world
with a second-order robot (whose rows need the torque maps of `points.point`), goes to its own
filter, which checks exactly and solves where needed: the outcome is the same bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.cbf.barriers import HEADING_EPS
from formation_mj.cbf.points import FIRST, SECOND, cover_radius
from formation_mj.cbf.world_filter import WorldFilter

TOL = 1e-9  # a row's slack that passes for certain [m^2/s]: some 1e5 x the rounding of its terms


@dataclass
class Layout:
    """The constant part of the worlds' barriers, as index arrays over the loop's robot rows:
    `robots` (N,) the rows checked, with their barrier point offsets `ahead`, whether the filter
    covers them, their wheel counts and `world` (the position of their world in the list);
    `pairs` (P, 2) with safe distances `safe`; `discs` (Q,) robot rows with centres (Q, 2) and
    safe distances; `walls` (S,) robot rows with axis, sign and reach (h = reach - sign p[axis]);
    the gain and form of each world."""

    robots: np.ndarray
    ahead: np.ndarray
    extra: np.ndarray  # how much the disc about the barrier point exceeds the one about the origin (§2a)
    holonomic: np.ndarray
    covered: np.ndarray
    wheels: np.ndarray
    world: np.ndarray
    pairs: np.ndarray
    safe: np.ndarray
    pair_world: np.ndarray
    discs: np.ndarray
    centres: np.ndarray
    disc_safe: np.ndarray
    walls: np.ndarray
    axes: np.ndarray
    signs: np.ndarray
    reach: np.ndarray
    gain: np.ndarray
    shared: np.ndarray  # (W,) bool: decentralised (each pair's row split between its robots)


def layout(worlds: Sequence[tuple[range, WorldFilter]]) -> Layout:
    """The `Layout` of worlds given as (their rows in the loop, their filter)."""
    robots: list[int] = []
    ahead, covered, wheels, world, pairs, safe, pw = [], [], [], [], [], [], []
    extra: list[float] = []
    holonomic: list[bool] = []
    discs, centres, dsafe, walls, axes, signs, reach = [], [], [], [], [], [], []
    for w, (rows, f) in enumerate(worlds):
        base, n = len(robots), len(rows)
        robots += list(rows)
        ahead += list(f.ahead)
        extra += [cover_radius(p, d) - cover_radius(p, 0.0) for p, d in zip(f.params, f.ahead, strict=True)]
        holonomic += [p.holonomic for p in f.params]
        covered += list(f.covered)
        wheels += [p.n_wheels for p in f.params]
        world += [w] * n
        for i in range(n):
            for j in range(i + 1, n):
                if not np.isnan(f.safe[i, j]):
                    pairs.append((base + i, base + j)), safe.append(f.safe[i, j]), pw.append(w)  # type: ignore[func-returns-value]
            for centre, dist in f.discs:
                discs.append(base + i), centres.append(centre), dsafe.append(dist[i])  # type: ignore[func-returns-value]
            for axis in (0, 1) if f.walls is not None else ():
                for sign in (1.0, -1.0):
                    walls.append(base + i), axes.append(axis), signs.append(sign)  # type: ignore[func-returns-value]
                    reach.append(f.walls[axis] - f.wall_radii[i])  # type: ignore[index]
    return Layout(np.array(robots, int), np.array(ahead, float), np.array(extra, float), np.array(holonomic, bool),
                  np.array(covered, bool), np.array(wheels, int),
                  np.array(world, int), np.array(pairs, int).reshape(-1, 2), np.array(safe, float), np.array(pw, int),
                  np.array(discs, int), np.array(centres, float).reshape(-1, 2), np.array(dsafe, float),
                  np.array(walls, int), np.array(axes, int), np.array(signs, float), np.array(reach, float),
                  np.array([f.gain for _, f in worlds], float), np.array([f.decentralised for _, f in worlds], bool))


def levels(lay: Layout, raw: np.ndarray, torque: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """(N,) each checked robot's barrier order at this step (0: not filtered, a moving obstacle),
    as `points.point` gives it: `raw` the order of its command's kind (`points.LEVELS`), none for a
    wheel-torque command (`torque`) whose width is not the robot's wheel count, none where the
    filter does not cover the robot."""
    level = np.where(torque & (widths != lay.wheels), 0, raw)
    return np.where(lay.covered, level, 0)


def passing(lay: Layout, rows: np.ndarray, u_hat: np.ndarray, widths: np.ndarray, level: np.ndarray,
            last: np.ndarray, last_width: np.ndarray) -> np.ndarray:
    """(W,) bool: the worlds whose laws' commands satisfy every barrier row by more than `TOL`.

    Args:
        rows: (N, >=6) the checked robots' measured states (x, y, theta, u, w, omega, ...).
        u_hat: (N, 3) their commands after the input limits (the first `widths` values).
        level: (N,) their barrier orders (`levels`).
        last, last_width: (N, 3) and (N,) each first-order robot's last applied command.
    """
    th, d = rows[:, 2], lay.ahead
    e = np.column_stack([np.cos(th), np.sin(th)])
    n = np.column_stack([-e[:, 1], e[:, 0]])
    p = rows[:, :2] + d[:, None] * e
    v = rows[:, 3:4] * e + (rows[:, 4] + d * rows[:, 5])[:, None] * n
    # the point velocity J u of a first-order robot: (v, omega) -> v e + d omega n; (u, w, omega) -> u e + w n
    lever = np.where(widths == 3, 1.0, d)
    first = level == FIRST
    q = np.where(first[:, None], u_hat[:, :1] * e + (lever * u_hat[:, 1])[:, None] * n, v)
    tracked = first & (last_width == widths)
    err = np.where(tracked[:, None], v - (last[:, :1] * e + (lever * last[:, 1])[:, None] * n), 0.0)
    bad = np.zeros(len(lay.gain), bool)
    bad[lay.world[level == SECOND]] = True  # a second-order robot: the world's own filter checks it
    gain = lay.gain[lay.world]
    i, j = lay.pairs[:, 0], lay.pairs[:, 1]
    live = first[i] | first[j]
    dp = p[i] - p[j]
    g = gain[i]
    qi, qj = 2.0 * (dp * q[i]).sum(axis=1), 2.0 * (dp * q[j]).sum(axis=1)
    D, ti, tj = _headings(lay, level, widths, e, n, np.where(first, u_hat[:, 1], rows[:, 5]), i, j)
    qi, qj = qi + ti, qj - tj
    h = (dp * dp).sum(axis=1) - D * D
    bound = -g * h + np.maximum(0.0, -2.0 * (dp * (err[i] - err[j])).sum(axis=1))
    split = lay.shared[lay.pair_world] & first[i] & first[j]
    slack = np.where(split, np.minimum(qi - 0.5 * bound, -qj - 0.5 * bound), qi - qj - bound)
    bad[lay.pair_world[live & ~(slack > TOL)]] = True
    k = lay.discs
    dp = p[k] - lay.centres
    h = (dp * dp).sum(axis=1) - lay.disc_safe * lay.disc_safe
    slack = 2.0 * (dp * q[k]).sum(axis=1) + gain[k] * h - np.maximum(0.0, -2.0 * (dp * err[k]).sum(axis=1))
    bad[lay.world[k[first[k] & ~(slack > TOL)]]] = True
    k, ax, s = lay.walls, lay.axes, lay.signs
    h = lay.reach - s * p[k, ax]
    slack = -s * q[k, ax] + gain[k] * h - np.maximum(0.0, s * err[k, ax])
    bad[lay.world[k[first[k] & ~(slack > TOL)]]] = True
    return ~bad


def _headings(lay: Layout, level: np.ndarray, widths: np.ndarray, e: np.ndarray, n: np.ndarray, yaw: np.ndarray,
              i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs' safe distances and the heading terms of the pair barrier of §2a
    (`barriers._heading`): for a pair of unicycles with a point ahead, D = D0 + sigma with
    sigma = sqrt(|q|^2 + eps^2), q = d_i e_i - d_j e_j, and each robot's term -2 D sign d (q . n) / sigma
    times its yaw rate (`yaw`: commanded for a first-order robot, else measured); elsewhere
    D = the safe distance and no terms."""
    d = lay.ahead
    turn = lay.covered & (((level == FIRST) & (widths != 3)) | ((level == 0) & ~lay.holonomic))
    on = turn[i] & turn[j] & ((d[i] != 0.0) | (d[j] != 0.0))
    q = d[i, None] * e[i] - d[j, None] * e[j]
    sigma = np.sqrt((q * q).sum(axis=1) + HEADING_EPS * HEADING_EPS)
    D = np.where(on, lay.safe - lay.extra[i] - lay.extra[j] + sigma, lay.safe)
    ti = np.where(on, -2.0 * D * d[i] * (q * n[i]).sum(axis=1) / sigma * yaw[i], 0.0)
    tj = np.where(on, 2.0 * D * d[j] * (q * n[j]).sum(axis=1) / sigma * yaw[j], 0.0)
    return D, ti, tj
