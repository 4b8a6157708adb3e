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
uses too, so it steers exactly as the drive commands.
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import Command, RobotState
from formation_mj.params import RobotParams
from formation_mj.robots.drive import Drive, DriveGains
from formation_mj.robots.steering import slew_steer, steer_for_yaw_rate


class CarlikeDrive(Drive):
    """Turns a law's command into equal rear-wheel torques and a steering-servo angle command.

    Attributes:
        steer_angle: the servo's angle command for this control step [rad], or None (hold).
    """

    def __init__(self, params: RobotParams, gains: DriveGains | None = None, *, control_period: float):
        if not params.steered or params.wheelbase <= 0.0:
            raise ValueError(f"CarlikeDrive drives car-like robots with a wheelbase, not {params.name!r}")
        super().__init__(params, gains, control_period=control_period)
        self.steer_angle: float | None = None
        # open differential: equal torques, F = (tau_RL + tau_RR) / r_w and no yaw moment
        self._split = np.full(params.n_wheels, params.wheel_radius / params.n_wheels)

    def reset(self) -> None:
        super().reset()
        self.steer_angle = None

    def torques(self, command: Command, state: RobotState) -> np.ndarray:
        """Rear-wheel torque requests (2,) for `command`; sets `steer_angle` for this step."""
        p, kind, values = self.params, command.kind, np.asarray(command.values, float)
        if kind == "wheel_torque":
            if values.shape != (p.n_wheels,):
                raise ValueError(f"expected {p.n_wheels} wheel torques, got shape {values.shape}")
            self._prev_velocity = self._v_ref = None
            self.steer_angle = None
            return values
        if values.shape != (2,):
            raise ValueError(f"a carlike robot takes 2 command values, got shape {values.shape}")
        if kind == "drive_steer":
            self._prev_velocity = self._v_ref = None
            axle_torque, rate = values
            held = self._held(state)
            self._steer(held + rate * self.control_period, held)
            return np.full(p.n_wheels, axle_torque / p.n_wheels)
        if kind == "velocity":
            prev = self._prev_velocity if self._prev_velocity is not None else values
            rate = (values - prev) / self.control_period
            self._prev_velocity = values.copy()
            self._v_ref = None
            target = values
        elif kind == "acceleration" and self.gains.acceleration == "direct":
            self._prev_velocity = self._v_ref = None
            a, beta = values
            self._steer(steer_for_yaw_rate(state.u + a * self.control_period, state.omega + beta * self.control_period,
                                           p.wheelbase), self._held(state))
            return self._split * (p.mass_effective * a)
        elif kind == "acceleration":
            # (a, beta) integrated into (v_ref, omega_ref), as the base drive's "track" (docs/models.md §7.1)
            self._prev_velocity = None
            if self._v_ref is None or len(self._v_ref) != 2 or self.saturated:
                self._v_ref = np.array([state.u, state.omega])  # (re)start; track-back anti-windup
            rate = values.copy()
            target = self._v_ref
            self._v_ref = target + rate * self.control_period
        else:
            raise ValueError(f"a carlike robot cannot take a {kind!r} command")
        self._steer(steer_for_yaw_rate(target[0], target[1], p.wheelbase), self._held(state))
        accel = self._track(target, rate, state)[0]  # the forward channel of the base P + I loop
        return self._split * (p.mass_effective * accel)

    def _held(self, state: RobotState) -> float:
        """The servo command in force: the last one sent, else the measured angle (first step, after a hold)."""
        if self.steer_angle is not None:
            return self.steer_angle
        return min(max(state.steer, -self.params.steer_limit), self.params.steer_limit)

    def _steer(self, target: float, current: float) -> None:
        p = self.params
        self.steer_angle = slew_steer(current, target, p.steer_limit, p.steer_rate_limit, self.control_period)
