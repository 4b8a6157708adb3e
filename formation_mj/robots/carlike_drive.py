"""Drive layer of the car-like type (1,1) robot: rear-axle torque and a steering-servo angle.

The robot (assets/mjcf/carlike/README.md) has two driven rear wheels, commanded with equal
torques (an open differential), and a front wheel on a position servo. Bicycle model about the
rear-axle midpoint, wheelbase L: theta_dot = v tan(delta) / L, so a yaw rate is realised by the
steering angle, never by the rear wheels.

- velocity (v, omega): delta* = atan(omega L / v) (with v referred to at least `V_MIN`, see
  `steer_for_yaw_rate`); forward channel as the base drive's velocity loop (P + I, command
  difference as feed-forward), F = m_e a, split equally over the rear wheels;
- acceleration (a, beta), per `DriveGains.acceleration` as the base drive: "track" integrates them
  into (v_ref, omega_ref), then as velocity with a as the forward feed-forward (track-back
  anti-windup); "direct" applies F = m_e a and steers for the yaw rate omega + beta T one period on;
- drive_steer (T, omega_s): rear-axle torque T (T/2 per wheel) and a steering rate integrated
  into the servo's angle command;
- wheel_torque: passed through; the servo holds its last command.
The base drive's traction control is not applied: it would make the two rear torques unequal.
Every steering command is slewed at most `steer_rate_limit` per second and clipped to
+-`steer_limit` (`slew_steer`). Both rules live in robots/steering.py, which the nominal plant
uses too, so it steers exactly as the drive commands. Like `Drive`, one row per robot.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.params import RobotParams
from formation_mj.robots.drive import CommandRejected, Drive, DriveGains
from formation_mj.robots.steering import slew_steer, steer_for_yaw_rate


class CarlikeDrive(Drive):
    """Turns the commands of n car-like robots into equal rear-wheel torques and servo angle commands."""

    def __init__(self, params: RobotParams | Sequence[RobotParams],
                 gains: DriveGains | Sequence[DriveGains | None] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        for p in self.params:
            if not p.carlike or p.wheelbase <= 0.0:
                raise ValueError(f"CarlikeDrive drives car-like robots with a wheelbase, not {p.name!r}")
        ps = self.params
        self.wheelbase = np.array([x.wheelbase for x in ps])
        self.steer_limit = np.array([x.steer_limit for x in ps])
        self.steer_rate_limit = np.array([x.steer_rate_limit for x in ps])
        # open differential: equal torques, F = (tau_RL + tau_RR) / r_w and no yaw moment
        self._split = np.array([[x.wheel_radius / x.n_wheels] * x.n_wheels for x in ps])  # (n, W)

    def reset(self) -> None:
        super().reset()
        self._steer = np.full(len(self.params), np.nan)

    @property
    def steer_command(self) -> np.ndarray:
        """(n,) the servo angle commands of this step [rad]; NaN: hold the last one."""
        return self._steer

    @property
    def steer_angle(self) -> float | None:
        """A one-row drive's servo angle command of this step [rad], or None (hold)."""
        angle = float(self._steer[0])
        return None if np.isnan(angle) else angle

    def wheel_torques(self, kind: str, values: np.ndarray, rows: np.ndarray, rates: np.ndarray,
                      steer: np.ndarray) -> np.ndarray:
        """(n, W) rear-wheel torque requests; sets `steer_command` for this step."""
        width, period = values.shape[1], self.control_period
        if (kind, width) != self._last:
            self._last, self._prev, self._v_ref = (kind, width), None, None
        if kind == "wheel_torque":
            if width != self.n_wheels:
                raise CommandRejected(0, f"expected {self.n_wheels} wheel torques, got {width}")
            self._steer = np.full(len(self.params), np.nan)
            return values
        if width != 2:
            raise CommandRejected(0, f"a carlike robot takes 2 command values, got {width}")
        vel = rows[:, 3:6]
        held = np.where(np.isnan(self._steer), np.clip(steer, -self.steer_limit, self.steer_limit), self._steer)
        if kind == "drive_steer":
            axle_torque, rate = values.T
            self._slew(held + rate * period, held)
            return np.repeat((axle_torque / self.n_wheels)[:, None], self.n_wheels, axis=1)
        if kind == "velocity":
            prev = values if self._prev is None else self._prev
            self._prev = values.copy()
            rate, target = (values - prev) / period, values
        elif kind == "acceleration" and not self.track.any():
            self._slew(self._direct_angle(values, vel), held)
            return self._split * (self.mass_eff * values[:, 0])[:, None]
        elif kind == "acceleration":
            # (a, beta) integrated into (v_ref, omega_ref), as the base drive's "track" (docs/models.md §7.1)
            measured = vel[:, ::2]
            if self._v_ref is None:
                self._v_ref = measured.copy()
            self._v_ref[self.saturated] = measured[self.saturated]  # track-back anti-windup
            rate, target = values.copy(), self._v_ref
            self._v_ref = target + rate * period
        else:
            raise CommandRejected(0, f"a carlike robot cannot take a {kind!r} command")
        angle = steer_for_yaw_rate(target[:, 0], target[:, 1], self.wheelbase)
        active = self.track if kind == "acceleration" else None
        # the forward channel of the base P + I loop
        tau = self._split * (self.mass_eff * self._follow(target, rate, vel, active)[:, 0])[:, None]
        if active is not None and not active.all():  # robots of the "direct" policy among them
            angle = np.where(active, angle, self._direct_angle(values, vel))
            tau = np.where(active[:, None], tau, self._split * (self.mass_eff * values[:, 0])[:, None])
        self._slew(angle, held)
        return tau

    def _direct_angle(self, values: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """"direct" accelerations: steer for the yaw rate one control period on."""
        period = self.control_period
        return steer_for_yaw_rate(vel[:, 0] + values[:, 0] * period, vel[:, 2] + values[:, 1] * period, self.wheelbase)

    def _slew(self, target: np.ndarray, current: np.ndarray) -> None:
        self._steer = slew_steer(current, target, self.steer_limit, self.steer_rate_limit, self.control_period)
