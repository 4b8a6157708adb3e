"""Steering of the car-like (bicycle-model) robot: the angle for a yaw rate and the servo's slew.

The drive (robots/carlike.py) commands its servo with these rules and the nominal plant
(sim/nominal.py) steers by them, so both realise a yaw-rate command the same way.
"""

from __future__ import annotations

import math

# Below this speed a yaw-rate command is referred to V_MIN: the wheel pre-steers toward the turn
# (bounded by the lock) instead of swinging to the lock and back as v passes through zero [m/s].
V_MIN = 0.05


def steer_for_yaw_rate(v: float, omega: float, wheelbase: float, v_min: float = V_MIN) -> float:
    """Steering angle of the bicycle model for (v, omega): atan(omega L / v).

    Low-speed rule: |v| is raised to `v_min` (keeping its sign; v = 0 counts as forward), so
    the angle stays bounded and continuous in omega as the robot stops or starts.
    """
    speed = math.copysign(max(abs(v), v_min), v if v != 0.0 else 1.0)
    return math.atan(omega * wheelbase / speed)


def slew_steer(current: float, target: float, limit: float, rate_limit: float, dt: float) -> float:
    """The next servo angle command: move toward `target` by at most rate_limit dt, within +-limit."""
    step = rate_limit * dt
    nxt = current + min(max(target - current, -step), step)
    return min(max(nxt, -limit), limit)
