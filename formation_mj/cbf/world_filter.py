"""The centralised filter of one world: one quadratic program per step for all its robots, the
check that passes a safe command untouched, and the braking fallback (docs/safety-filter.md §4).
Each world has its own filter and numbers, so a world in a batch is filtered as it is alone."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.cbf import qp
from formation_mj.cbf.barriers import Rows, columns, shared, world_rows
from formation_mj.cbf.points import FIRST, SECOND, Point, point, torque_bounds
from formation_mj.params import RobotParams


@dataclass
class Outcome:
    """What the filter did to one world's commands at one step, per robot."""

    commands: list[np.ndarray]
    changed: np.ndarray  # bool: the command differs from the law's
    deviation: np.ndarray  # |u - u_hat|^2 in the command's units
    deviation_acc: np.ndarray  # |J (u - u_hat)|^2 as the barrier point's acceleration [(m/s^2)^2]
    fallback: np.ndarray  # bool: braked because the program was infeasible or failed
    failed: bool  # the program was infeasible or failed this step


class WorldFilter:
    """One world's robots: their parameters, which are filtered (`covered`), the safe distance of
    every pair (`safe`, NaN where not covered), the discs (centre, safe distance of each robot's
    point from it: (n,) array), the walls' half sizes (None: no walls) with each robot's reach,
    the class-K gain [1/s], the control period [s], each robot's barrier point offset d [m] and
    the turn [rad] of the right-hand rule (0: none), and the form: one program for all (centralised)
    or one per robot with each pair's barrier shared (decentralised)."""

    def __init__(self, params: Sequence[RobotParams], ahead: np.ndarray, covered: np.ndarray, safe: np.ndarray,
                 discs: Sequence[tuple[np.ndarray, np.ndarray]], walls: tuple[float, float] | None,
                 wall_radii: np.ndarray, gain: float, period: float, turn: float = 0.0,
                 decentralised: bool = False):
        self.params, self.ahead, self.covered, self.safe = list(params), ahead, covered, safe
        self.discs, self.walls, self.wall_radii = discs, walls, wall_radii
        self.gain, self.period, self.turn, self.decentralised = gain, period, turn, decentralised
        n = len(self.params)
        self.errors = np.zeros((n, 2))  # first-order robots' tracking errors of the point [m/s]
        # each first-order robot's last applied command (its first `last_width` values; width 0: none).
        # The loop's filter may replace both by views of its own arrays (sim/safety_filter.py), so
        # that it reads and writes them for all its worlds at once.
        self.last, self.last_width = np.zeros((n, 3)), np.zeros(n, int)

    def filter(self, kinds: Sequence[str], u_hat: Sequence[np.ndarray], rows: np.ndarray,
               rates: Sequence[np.ndarray], bounds: Sequence[tuple[np.ndarray, np.ndarray]]) -> Outcome:
        """The filtered commands of the world's robots (kind and law's command each, after input
        limits, with those limits `bounds`), at the measured state rows and wheel rates."""
        n = len(u_hat)
        points = [point(p, k, len(u), r, d) if cov else _still(p, r, len(u), d)
                  for p, k, u, r, cov, d in zip(self.params, kinds, u_hat, rows, self.covered, self.ahead, strict=True)]
        self._track(points)
        out = Outcome([np.asarray(u) for u in u_hat], np.zeros(n, bool), np.zeros(n), np.zeros(n), np.zeros(n, bool),
                      False)
        cols = columns(points)
        n_var = sum(pt.J.shape[1] for pt in points if pt.level)
        if n_var == 0:
            return out
        stacked = np.concatenate([u_hat[i] for i in range(n) if cols[i] is not None])
        rows_ = world_rows(points, self.safe, self.gain, self.errors, self.discs, self.walls, self.wall_radii)
        if self.decentralised:
            rows_ = shared(rows_, cols)
        violated = rows_.G @ stacked < rows_.b
        if not violated.any():  # safe already: passed on bit for bit, no solve
            self._remember(out.commands, points)
            return out
        involved = sorted({i for k in np.nonzero(violated)[0] for i in rows_.robots[k] if cols[i] is not None})
        target = self._turned(stacked, points, cols, involved)
        if self.decentralised:
            for i in involved:
                self._program([i], target, rows_, points, cols, bounds, rates, u_hat, out)
        else:
            self._program(involved, target, rows_, points, cols, bounds, rates, u_hat, out)
        for i, col in enumerate(cols):
            if col is None:
                continue
            diff = out.commands[i] - u_hat[i]
            out.changed[i] = bool((diff != 0).any())
            out.deviation[i] = float(diff @ diff)
            acc = points[i].J @ diff / (self.period if points[i].level == FIRST else 1.0)
            out.deviation_acc[i] = float(acc @ acc)
        self._remember(out.commands, points)
        return out

    def _program(self, involved: Sequence[int], target: np.ndarray, rows: Rows, points: Sequence[Point],
                 cols: Sequence[slice | None], bounds: Sequence[tuple[np.ndarray, np.ndarray]],
                 rates: Sequence[np.ndarray], u_hat: Sequence[np.ndarray], out: Outcome) -> None:
        """One program into `out`: centralised, over every filtered robot's command with every row
        (the torque rows of the robots `involved`); decentralised, `involved` is one robot, with
        its own rows. Infeasible or failed: the robots `involved` brake."""
        n_var = len(target)
        G, b, keep = rows.G, rows.b, np.arange(n_var)
        torques, t_low, t_high = self._torque_rows(points, cols, involved, rates, n_var)
        low, high = self._box(cols, bounds, n_var)
        if self.decentralised:
            col = cols[involved[0]]
            keep = np.arange(n_var)[col]
            mine = [k for k, who in enumerate(rows.robots) if who == (involved[0],)]
            G, b = rows.G[mine][:, keep], rows.b[mine]
            torques, low, high = torques[:, keep], low[keep], high[keep]
        x = qp.solve(target[keep], G, b, low, high, torques, t_low, t_high)
        if x is None:
            out.failed = True
            for i in involved:
                out.commands[i], out.fallback[i] = self._brake(i, points[i], u_hat[i], bounds[i], rates[i]), True
            return
        if self.decentralised:
            out.commands[involved[0]] = x
            return
        for i, col in enumerate(cols):
            if col is not None:
                out.commands[i] = x[col]

    def _turned(self, stacked: np.ndarray, points: Sequence[Point], cols: Sequence[slice | None],
                involved: Sequence[int]) -> np.ndarray:
        """The program's target: the laws' commands, with the right-hand rule where it is on: the
        point velocity that each first-order robot the barriers hold back asks for, turned
        clockwise by `turn` (docs/safety-filter.md §4). Only the target moves, not the barriers."""
        if not self.turn:
            return stacked
        c, s = np.cos(self.turn), np.sin(self.turn)
        clockwise = np.array([[c, s], [-s, c]])
        target = stacked.copy()
        for i in involved:
            pt, col = points[i], cols[i]
            if pt.level == FIRST and col is not None:
                target[col] = np.linalg.pinv(pt.J) @ (clockwise @ (pt.J @ stacked[col]))
        return target

    def _track(self, points: Sequence[Point]) -> None:
        """The first-order robots' tracking error: the point's measured velocity minus the one its
        last command asked for (the drive's lag over the last period, taken to hold for the next)."""
        for i, pt in enumerate(points):
            width = int(self.last_width[i])
            ok = pt.level == FIRST and width == pt.J.shape[1]
            self.errors[i] = pt.v - pt.J @ self.last[i, :width] if ok else 0.0

    def _remember(self, commands: Sequence[np.ndarray], points: Sequence[Point]) -> None:
        for i, (u, pt) in enumerate(zip(commands, points, strict=True)):
            first = pt.level == FIRST
            self.last_width[i] = len(u) if first else 0
            if first:
                self.last[i, :len(u)] = u

    def _box(self, cols: Sequence[slice | None], bounds: Sequence[tuple[np.ndarray, np.ndarray]],
             n_var: int) -> tuple[np.ndarray, np.ndarray]:
        low, high = np.full(n_var, -np.inf), np.full(n_var, np.inf)
        for col, (lo, hi) in zip(cols, bounds, strict=True):
            if col is not None:
                low[col], high[col] = lo, hi
        return low, high

    def _torque_rows(self, points: Sequence[Point], cols: Sequence[slice | None], involved: Sequence[int],
                     rates: Sequence[np.ndarray], n_var: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The motors' limits of the robots the barriers involve, as rows on u: a second-order
        robot's wheel torques within what the motors deliver now, a first-order robot's wheel rates
        within the no-load speed (the fastest the motors turn them)."""
        T, lo, hi = [], [], []
        for i in involved:
            pt, col = points[i], cols[i]
            if pt.T is None or pt.t0 is None or col is None:
                continue
            if pt.level == SECOND:
                low, high = torque_bounds(self.params[i], rates[i][:pt.T.shape[0]])
            else:
                high = np.full(pt.T.shape[0], self.params[i].max_wheel_speed)
                low = -high
            block = np.zeros((pt.T.shape[0], n_var))
            block[:, col] = pt.T
            T.append(block)
            lo.append(low - pt.t0)
            hi.append(high - pt.t0)
        if not T:
            return np.zeros((0, n_var)), np.zeros(0), np.zeros(0)
        return np.vstack(T), np.concatenate(lo), np.concatenate(hi)

    def _brake(self, i: int, pt: Point, u_hat: np.ndarray, bounds: tuple[np.ndarray, np.ndarray],
               rates: np.ndarray) -> np.ndarray:
        """The fallback: a velocity command of zero; or the body acceleration that would stop the
        robot in one control period, scaled down along its direction into the wheel-torque limits.
        Within the input limits either way."""
        lo, hi = bounds
        if pt.level != SECOND or pt.A is None or pt.T is None or pt.t0 is None or pt.body is None:
            return np.minimum(np.maximum(np.zeros_like(u_hat), lo), hi)
        u = np.linalg.pinv(pt.A) @ (-pt.body / self.period)
        t_lo, t_hi = torque_bounds(self.params[i], rates[:pt.T.shape[0]])
        tau = pt.T @ u
        room = np.where(tau > 0, (t_hi - pt.t0) / np.where(tau > 0, tau, 1.0),
                        np.where(tau < 0, (t_lo - pt.t0) / np.where(tau < 0, tau, 1.0), np.inf))
        scale = float(np.clip(np.min(room, initial=1.0), 0.0, 1.0))
        return np.minimum(np.maximum(scale * u, lo), hi)

def _still(params: RobotParams, row: np.ndarray, width: int, d: float) -> Point:
    """A robot the filter does not cover: its point moving at its measured velocity."""
    pt = point(params, "velocity", 2 if not params.holonomic else 3, row, d)
    return Point(pt.p, pt.v, 0, np.zeros((2, width)), np.zeros(2))
