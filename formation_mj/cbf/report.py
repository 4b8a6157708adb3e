"""What the safety filter did in a run, from its recorded arrays: metrics.json's per-robot
`filter_*` and `deadlock_*` metrics and the run's `safety_filter` summary (docs/safety-filter.md §7).

Deadlock rule: a robot is deadlocked while its speed is below DEADLOCK_SPEED with its goal (a
follower's slot, a leader's reference) farther than DEADLOCK_ERROR, for longer than DEADLOCK_TIME
without a break; the whole spell counts. A robot without a goal (external) is never deadlocked.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

DEADLOCK_SPEED = 0.01  # m/s
DEADLOCK_ERROR = 0.05  # m
DEADLOCK_TIME = 1.0  # s


def goal_errors(traj: Mapping[str, np.ndarray]) -> np.ndarray:
    """(n, R) each robot's distance from its goal: a follower's slot error, a leader's distance
    from the reference it tracks (NaN: no goal)."""
    err = np.array(traj["position_error"], float)
    own = np.hypot(*(traj["pose"][:, :, :2] - traj["robot_reference"][:, :, :2]).transpose(2, 0, 1))
    return np.where(np.isnan(err), own, err)


def spells(speed: np.ndarray, error: np.ndarray) -> list[tuple[int, int]]:
    """One robot's spells of standing still off its goal, as (first, after last) sample indices,
    whatever their length."""
    stuck = (speed < DEADLOCK_SPEED) & (error > DEADLOCK_ERROR)
    out, start = [], None
    for k, s in enumerate([*stuck.tolist(), False]):
        if s and start is None:
            start = k
        elif not s and start is not None:
            out.append((start, k))
            start = None
    return out


def deadlocks(speed: np.ndarray, error: np.ndarray, period: float) -> tuple[float, float | None]:
    """One robot's time deadlocked [s] and when its first spell began (None: never)."""
    total, first = 0.0, None
    for start, stop in spells(speed, error):
        length = (stop - start) * period
        if length > DEADLOCK_TIME:
            total += length
            first = start * period if first is None else first
    return total, first


def world_deadlock(traj: Mapping[str, np.ndarray], period: float) -> float:
    """The time [s] during which at least one of the world's robots was deadlocked."""
    speed = np.hypot(traj["vel"][:, :, 0], traj["vel"][:, :, 1])
    error = goal_errors(traj)
    any_stuck = np.zeros(len(speed), bool)
    for i in range(speed.shape[1]):
        for start, stop in spells(speed[:, i], error[:, i]):
            if (stop - start) * period > DEADLOCK_TIME:
                any_stuck[start:stop] = True
    return float(any_stuck.sum() * period)


def robot_filter_metrics(traj: Mapping[str, np.ndarray], names: Sequence[str], period: float) -> dict[str, dict[str, Any]]:
    """Per robot: steps on which the filter changed its command, the deviation cost sum |u - u_hat|^2
    in its command's units and as the barrier point's acceleration, the fallbacks (braking
    steps), and the time it was deadlocked with the first spell's start."""
    speed = np.hypot(traj["vel"][:, :, 0], traj["vel"][:, :, 1])
    error = goal_errors(traj)
    out = {}
    for i, name in enumerate(names):
        total, first = deadlocks(speed[:, i], error[:, i], period)
        out[name] = {"filter_steps_changed": int(traj["filter_changed"][:, i].sum()),
                     "filter_deviation_cost": float(traj["filter_deviation"][:, i].sum()),
                     "filter_deviation_cost_acc": float(traj["filter_deviation_acc"][:, i].sum()),
                     "filter_fallbacks": int(traj["filter_fallback"][:, i].sum()),
                     "deadlock_s": total, "deadlock_from_s": first}
    return out


def filter_summary(traj: Mapping[str, np.ndarray], robots: Mapping[str, Mapping[str, Any]],
                   settings: Mapping[str, Any], period: float) -> dict[str, Any]:
    """The world's totals: the settings, steps on which any command changed, the deviation costs,
    the steps whose program failed (every one braked: `solver_failures`), deadlocked robots and
    the time during which any robot was (`deadlock_s`)."""
    return {"settings": dict(settings),
            "steps_changed": int(traj["filter_changed"].any(axis=1).sum()),
            "deviation_cost": float(sum(r["filter_deviation_cost"] for r in robots.values())),
            "deviation_cost_acc": float(sum(r["filter_deviation_cost_acc"] for r in robots.values())),
            "solver_failures": int(traj["filter_fallback"].any(axis=1).sum()),
            "fallbacks": int(sum(r["filter_fallbacks"] for r in robots.values())),
            "deadlocked": [n for n, r in robots.items() if r["deadlock_s"] > 0],
            "deadlock_s": world_deadlock(traj, period),
            "deadlock_rule": f"speed below {DEADLOCK_SPEED * 100:g} cm/s with the goal farther than "
                             f"{DEADLOCK_ERROR * 100:g} cm for over {DEADLOCK_TIME:g} s"}
