"""Steering of the car-like (bicycle-model) robot: the angle for a yaw rate and the servo's slew.

The drive (robots/carlike_drive.py) commands its servo with these rules and the nominal plant
(sim/nominal.py) steers by them, so both realise a yaw-rate command the same way. Both take
numbers or arrays (one element per robot).
"""

from __future__ import annotations

import numpy as np

# Below this speed a yaw-rate command is referred to V_MIN: the wheel pre-steers toward the turn
# (bounded by the lock) instead of swinging to the lock and back as v passes through zero [m/s].
V_MIN = 0.05


def steer_for_yaw_rate(v, omega, wheelbase, v_min: float = V_MIN):
    """Steering angle of the bicycle model for (v, omega): atan(omega L / v).

    Low-speed rule: |v| is raised to `v_min` (keeping its sign; v = 0 counts as forward), so
    the angle stays bounded and continuous in omega as the robot stops or starts.
    """
    speed = np.copysign(np.maximum(np.abs(v), v_min), np.where(v != 0.0, v, 1.0))
    return np.arctan(omega * wheelbase / speed)


def slew_steer(current, target, limit, rate_limit, dt: float):
    """The next servo angle command: move toward `target` by at most rate_limit dt, within +-limit."""
    step = rate_limit * dt
    nxt = current + np.minimum(np.maximum(target - current, -step), step)
    return np.minimum(np.maximum(nxt, -limit), limit)
