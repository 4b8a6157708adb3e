"""Drive layer: a law's body command -> wheel torque requests -> motor voltages.

Uses only the nominal `RobotParams` (docs/models.md §7.1-7.2):
- velocity (v, w) / (u, w, w): velocity feedback a = v_c' + k_v (v_c - v), beta = w_c' + k_w (w_c - w),
  where v_c' is the backward difference of the command over the control period; then as below;
- acceleration (a, beta), per `DriveGains.acceleration`:
  "direct" (default): the law's accelerations go straight into the nominal dynamics (docs/models.md §7.1 (ii));
  every acceleration-level law of the project closes its own loop on the measured v, w, so a second
  velocity loop is not needed and would fight it whenever the robot cannot follow (docs/physics-results.md);
  "track": integrated into a velocity reference, tracked as above with the accelerations as feed-forward;
  then F = m_e a - m d_c w^2, M = I_e beta + m d_c v w (unicycle form);
  holonomic (a_u, a_w, beta), inertial acceleration in body axes: F = m_e a, M = I_e beta;
- wrench: as given; a unicycle command on an omni robot gets the lateral hold F_w = m_e (w u - k_lat w);
- wheel torques: as given.
The body wrench is allocated to the wheels with the minimum-norm inverse of the wheel map
(f_n = tau_n / r_w along each drive direction), which is docs/models.md's allocation for four omni
wheels and the exact inverse for two wheels. Traction control (velocity, acceleration and wrench
commands): a wheel whose rim speed leaves the ground speed of its contact point by more than a
dead band gets a torque opposing the excess, so a wheel that loses grip comes back to rolling
instead of spinning up. A voltage-mode driver then applies V = clip(R/K tau + K w_wheel, +-V_max),
held until the next control instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formation_mj.control.base import Command, RobotState
from formation_mj.params import RobotParams

ACCELERATION_POLICIES = ("direct", "track")


@dataclass(frozen=True)
class DriveGains:
    """Gains of the drive layer (docs/models.md §7.1, [T]).

    k_v, k_omega, k_lateral [1/s]: proportional; k_i [1/s^2]: integral action on each velocity
    channel, which rejects steady loads the nominal model lacks (tread scrub, bearing damping);
    with k = 20 and k_i = 100 each channel has a double pole at -10 rad/s.
    acceleration: "direct" or "track", how acceleration commands are realised (module docstring).
    k_slip [1/s]: traction-control rate; the torque opposing a slip excess s [rad/s] is
    I_w min(k_slip, 1/T) s, which with the default removes the excess of a freely spinning wheel
    in one control period T (deadbeat) and never over-corrects it. 0 turns traction control off.
    slip_deadband [m/s]: rim-speed slip left alone, above the creep of a gripping tyre
    (docs/physics-results.md: <= 0.013 m/s at 4 m/s^2 lateral on the seed002 robot).
    """

    k_v: float = 20.0
    k_omega: float = 20.0
    k_lateral: float = 20.0
    k_i: float = 100.0
    acceleration: str = "direct"
    k_slip: float = 1000.0
    slip_deadband: float = 0.04

    def __post_init__(self) -> None:
        if self.acceleration not in ACCELERATION_POLICIES:
            raise ValueError(f"drive acceleration policy must be one of {ACCELERATION_POLICIES}, "
                             f"not {self.acceleration!r}")


class Drive:
    """Turns commands of one robot into wheel torque requests and voltages."""

    def __init__(self, params: RobotParams, gains: DriveGains | None = None, *, control_period: float):
        """`control_period` [s] is the scenario's, always given: the backward differences, the
        integral and the slip damping are per control period."""
        self.params = params
        self.gains = gains or DriveGains()
        self.control_period = control_period
        self.holonomic = params.holonomic
        rows = [0, 1, 2] if self.holonomic else [0, 2]
        self._rows = rows
        self._alloc = np.linalg.pinv(params.wheel_matrix[rows])  # (W, len(rows))
        # (W, 3) the same allocation of (F_u, F_w, M); a unicycle's has no F_w column
        self.allocation = np.zeros((params.n_wheels, 3))
        self.allocation[:, rows] = self._alloc
        # traction control: slip damping per wheel [N m s/rad] and dead band [rad/s]
        self.slip_gain = params.wheel_spin_inertia * min(self.gains.k_slip, 1.0 / control_period)
        self.slip_band = self.gains.slip_deadband / params.wheel_radius
        self._prev_velocity: np.ndarray | None = None
        self._v_ref: np.ndarray | None = None
        self._integral = np.zeros(3)
        self.saturated = False  # did the last voltages() call hit a motor limit?
        self.slipping = False  # did the last torques() call find a wheel outside the slip dead band?

    def reset(self) -> None:
        self._prev_velocity = self._v_ref = None
        self._integral[:] = 0.0

    def torques(self, command: Command, state: RobotState) -> np.ndarray:
        """Wheel torque requests (W,) for `command` at the measured `state`."""
        p, kind, values = self.params, command.kind, np.asarray(command.values, float)
        if kind == "wheel_torque":
            if values.shape != (p.n_wheels,):
                raise ValueError(f"expected {p.n_wheels} wheel torques, got shape {values.shape}")
            self.slipping = False
            return values
        excess = self._slip_excess(state)
        self.slipping = bool(np.any(excess))
        if kind in ("velocity", "acceleration") and len(values) == 3:
            self._check_holonomic(values)
        if kind == "velocity":
            prev = self._prev_velocity if self._prev_velocity is not None and len(self._prev_velocity) == len(values) \
                else values
            rate = (values - prev) / self.control_period
            self._prev_velocity = values.copy()
            self._v_ref = None
            values = self._track(values, rate, state)
            kind = "acceleration"
        elif kind == "acceleration" and self.gains.acceleration == "track":
            # The law's accelerations are integrated into a velocity reference that the loop tracks
            # (docs/models.md §7.1, "for 001").
            self._prev_velocity = None
            measured = self._measured(state, len(values))
            if self._v_ref is None or len(self._v_ref) != len(values) or self.saturated or self.slipping:
                self._v_ref = measured  # (re)start, and track-back anti-windup in saturation or slip
            rate = values.copy()
            if len(values) == 3:  # inertial components -> body-frame rates of (u, w)
                rate[0] += state.omega * state.w
                rate[1] -= state.omega * state.u
            target = self._v_ref
            self._v_ref = target + rate * self.control_period
            values = self._track(target, rate, state)
        else:
            self._prev_velocity = self._v_ref = None
        if kind == "acceleration":
            wrench = self._acceleration_to_wrench(values, state)
        elif kind == "wrench":
            wrench = self._full_wrench(values, state)
        else:
            raise ValueError(f"a {p.robot_type} robot cannot take a {kind!r} command")
        return self._alloc @ wrench[self._rows] - self.slip_gain * excess

    def voltages(self, torques: np.ndarray, wheel_rates: np.ndarray) -> np.ndarray:
        """Voltage-mode driver with the nominal motor constants; notes saturation for anti-windup."""
        volts = self.params.motor.voltage_for(torques, wheel_rates)
        self.saturated = bool(self.params.motor.saturated(torques, volts, wheel_rates).any())
        return volts

    def _slip_excess(self, s: RobotState) -> np.ndarray:
        """(W,) wheel rate minus the rolling rate of its contact point, beyond the dead band [rad/s]."""
        if self.slip_gain <= 0.0 or len(s.wheel_rates) != self.params.n_wheels:
            return np.zeros(self.params.n_wheels)
        # rolling rates are the transpose of the wheel map (power duality): (a_n . (v + w x r_n)) / r_w
        slip = s.wheel_rates - self.params.wheel_matrix.T @ np.array([s.u, s.w, s.omega])
        return np.sign(slip) * np.maximum(np.abs(slip) - self.slip_band, 0.0)

    @staticmethod
    def _measured(s: RobotState, n: int) -> np.ndarray:
        return np.array([s.u, s.omega]) if n == 2 else np.array([s.u, s.w, s.omega])

    def _track(self, target: np.ndarray, rate: np.ndarray, s: RobotState) -> np.ndarray:
        """Accelerations that make the velocities follow `target` (body-frame rate `rate`): P + I."""
        g = self.gains
        if len(target) == 2:
            err = np.array([target[0] - s.u, 0.0, target[1] - s.omega])
        else:
            err = np.array([target[0] - s.u, target[1] - s.w, target[2] - s.omega])
        # anti-windup: hold the integral while a motor is at its limit or a wheel has lost grip
        if not (self.saturated or self.slipping):
            self._integral += err * self.control_period
        ki = g.k_i * self._integral
        du = rate[0] + g.k_v * err[0] + ki[0]
        dom = rate[-1] + g.k_omega * err[2] + ki[2]
        if len(target) == 2:
            return np.array([du, dom])
        # body-frame rates of (u, w) -> inertial acceleration components (rotating frame)
        dw = rate[1] + g.k_v * err[1] + ki[1]
        return np.array([du - s.omega * s.w, dw + s.omega * s.u, dom])

    def _acceleration_to_wrench(self, values: np.ndarray, s: RobotState) -> np.ndarray:
        p = self.params
        m_e, i_e, md = p.mass_effective, p.inertia_effective, p.mass * p.com_offset
        if len(values) == 2:
            a, beta = values
            return self._full_wrench(np.array([m_e * a - md * s.omega**2, i_e * beta + md * s.u * s.omega]), s)
        self._check_holonomic(values)
        return np.array([m_e * values[0], m_e * values[1], i_e * values[2]])

    def _full_wrench(self, values: np.ndarray, s: RobotState) -> np.ndarray:
        if len(values) == 3:
            self._check_holonomic(values)
            return values
        if len(values) != 2:
            raise ValueError(f"expected 2 or 3 command values, got {len(values)}")
        f_w = self.params.mass_effective * (s.omega * s.u - self.gains.k_lateral * s.w) if self.holonomic else 0.0
        return np.array([values[0], f_w, values[1]])

    def _check_holonomic(self, values: np.ndarray) -> None:
        if not self.holonomic:
            raise ValueError(f"a {self.params.robot_type} robot takes 2 command values, got {len(values)}")

