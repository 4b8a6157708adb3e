"""`Drive`'s velocity-command path for many robots at once, on (n, ...) arrays.

The loop uses a bank for the robots whose laws run as one `BatchLaw` with unicycle velocity
commands (v, omega): the same velocity loop (P + I with anti-windup), nominal wrench, lateral hold
(omni), allocation, traction control, voltage driver and saturation test as `Drive`, with one numpy
call per quantity instead of a dozen per robot. `tests/robots/test_drive.py` holds the two equal.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.params import driver_voltage, motor_torque, short_of
from formation_mj.robots.drive import Drive


class DriveBank:
    """The drives of n robots with the same number of wheels, for (n, 2) velocity commands."""

    def __init__(self, drives: Sequence[Drive]):
        params = [d.params for d in drives]
        wheels = {p.n_wheels for p in params}
        if len(wheels) != 1:
            raise ValueError(f"a drive bank needs robots with one wheel count, got {sorted(wheels)}")
        self.control_period = drives[0].control_period
        col = lambda values: np.array(values, float)[:, None]  # noqa: E731 (n, 1) columns broadcast over wheels
        g = [d.gains for d in drives]
        self.k_p = np.column_stack([[x.k_v for x in g], [x.k_omega for x in g]]).astype(float)  # (n, 2)
        self.k_i = col([x.k_i for x in g])
        self.inertia = np.column_stack([[p.mass_effective for p in params], [p.inertia_effective for p in params]])
        self.md = np.array([p.mass * p.com_offset for p in params])
        # the lateral hold of holonomic robots, F_w = m_e (omega u - k_lateral w); 0 for the others
        self.lateral = np.array([p.mass_effective if d.holonomic else 0.0 for p, d in zip(params, drives, strict=True)])
        self.k_lateral = np.array([x.k_lateral for x in g], float)
        self.rolling = np.stack([p.wheel_matrix.T for p in params])  # (n, W, 3): wheel rate of (u, w, omega)
        self.alloc = np.stack([d.allocation for d in drives])  # (n, W, 3) of (F_u, F_w, M)
        self.slip_gain, self.slip_band = col([d.slip_gain for d in drives]), col([d.slip_band for d in drives])
        self._traction = self.slip_gain[:, 0] > 0.0
        motors = [p.motor for p in params]
        self.k_wheel = col([m.k_wheel for m in motors])
        self.resistance = col([m.resistance for m in motors])
        self.v_max = col([m.v_max for m in motors])
        self.torque_limit = col([m.torque_limit for m in motors])
        n = len(drives)
        self._prev: np.ndarray | None = None
        self._integral = np.zeros((n, 2))  # of the (u, omega) errors
        self._wrench = np.zeros((n, 3))
        self.saturated = np.zeros(n, bool)
        self.slipping = np.zeros(n, bool)

    def torques(self, command: np.ndarray, state: np.ndarray, wheel_rates: np.ndarray) -> np.ndarray:
        """(n, W) wheel torque requests for (n, 2) velocity commands at the (n, >= 6) measured states
        (x, y, theta, u, w, omega, ...) and (n, W) wheel rates."""
        vel = state[:, 3:6]
        u, w, om = vel.T
        slip = wheel_rates - (self.rolling @ vel[:, :, None])[:, :, 0]
        beyond = np.abs(slip) - self.slip_band
        outside = beyond > 0.0
        self.slipping = outside.any(axis=1) & self._traction
        prev = command if self._prev is None else self._prev
        self._prev = command.copy()
        err = command - vel[:, ::2]
        # anti-windup: hold the integral while a motor is at its limit or a wheel has lost grip
        self._integral += err * (~(self.saturated | self.slipping) * self.control_period)[:, None]
        acc = (command - prev) / self.control_period + self.k_p * err + self.k_i * self._integral
        wrench = self._wrench
        wrench[:, ::2] = self.inertia * acc
        wrench[:, 0] -= self.md * (om * om)
        wrench[:, 1] = self.lateral * (om * u - self.k_lateral * w)
        wrench[:, 2] += self.md * u * om
        tau = (self.alloc @ wrench[:, :, None])[:, :, 0]
        return tau - self.slip_gain * np.where(outside, np.copysign(beyond, slip), 0.0)

    def voltages(self, torques: np.ndarray, wheel_rates: np.ndarray) -> np.ndarray:
        """(n, W) voltages of the voltage-mode driver (nominal K, R); notes saturation per robot."""
        motor = self.k_wheel, self.resistance, self.v_max
        volts = driver_voltage(torques, wheel_rates, *motor)
        self.saturated = short_of(torques, motor_torque(volts, wheel_rates, *motor, self.torque_limit)).any(axis=1)
        return volts
