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


def deadlocks(speed: np.ndarray, error: np.ndarray, period: float) -> tuple[float, float | None]:
    """One robot's time deadlocked [s] and when its first spell began (None: never)."""
    stuck = (speed < DEADLOCK_SPEED) & (error > DEADLOCK_ERROR)
    total, first, start = 0.0, None, None
    for k, s in enumerate([*stuck.tolist(), False]):
        if s and start is None:
            start = k
        elif not s and start is not None:
            length = (k - start) * period
            if length > DEADLOCK_TIME:
                total += length
                first = start * period if first is None else first
            start = None
    return total, first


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
                   settings: Mapping[str, Any]) -> dict[str, Any]:
    """The world's totals: the settings, steps on which any command changed, the deviation costs,
    the steps whose program failed (every one braked: `solver_failures`), deadlocked robots."""
    return {"settings": dict(settings),
            "steps_changed": int(traj["filter_changed"].any(axis=1).sum()),
            "deviation_cost": float(sum(r["filter_deviation_cost"] for r in robots.values())),
            "deviation_cost_acc": float(sum(r["filter_deviation_cost_acc"] for r in robots.values())),
            "solver_failures": int(traj["filter_fallback"].any(axis=1).sum()),
            "fallbacks": int(sum(r["filter_fallbacks"] for r in robots.values())),
            "deadlocked": [n for n, r in robots.items() if r["deadlock_s"] > 0],
            "deadlock_rule": f"speed below {DEADLOCK_SPEED * 100:g} cm/s with the goal farther than "
                             f"{DEADLOCK_ERROR * 100:g} cm for over {DEADLOCK_TIME:g} s"}
