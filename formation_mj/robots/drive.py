"""Drive layer: a law's body commands -> wheel torque requests -> motor voltages, for n robots at once.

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
The body wrench (F_u, F_w, M), or (F, M) of a unicycle, is allocated to the wheels with the
minimum-norm inverse of the wheel map (f_n = tau_n / r_w along each drive direction), which is
docs/models.md's allocation for four omni wheels and the exact inverse for two wheels.
Traction control (velocity, acceleration and wrench commands): a wheel whose rim speed leaves the
ground speed of its contact point by more than a dead band gets a torque opposing the excess, so a
wheel that loses grip comes back to rolling instead of spinning up. A voltage-mode driver then
applies V = clip(R/K tau + K w_wheel, +-V_max), held until the next control instant.

`Drive` works on (n, ...) arrays, one row per robot; one robot's drive is the bank with one row.
The loop gives every group of robots (one law, role, wheel count, drive class and holonomy) one `Drive`
(`Drive.stack`), so each quantity is one numpy call per step whatever the number of robots.
`torques` and `voltages` take one robot's `Command` and `RobotState`, for tools and tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.control.base import Command, RobotState
from formation_mj.params import RobotParams, driver_voltage, motor_torque, short_of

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


class CommandRejected(ValueError):
    """A robot's drive cannot take its command; `row` is the robot's row in the `Drive`."""

    def __init__(self, row: int, message: str):
        super().__init__(message)
        self.row = row


def _column(values: Sequence[float], width: int) -> np.ndarray:
    """(n, width): one number per robot, repeated over its wheels or channels (full arrays: numpy
    multiplies equal shapes about twice as fast as it broadcasts a column, and this is per step)."""
    return np.repeat(np.array(values, float)[:, None], width, axis=1)


class Drive:
    """Turns the commands of n robots with one wheel count into wheel torque requests and voltages.

    Attributes:
        saturated: (n,) did the last `motor_voltages` hit a motor limit (anti-windup)?
        slipping: (n,) did the last `wheel_torques` find a wheel outside the slip dead band?
    """

    def __init__(self, params: RobotParams | Sequence[RobotParams],
                 gains: DriveGains | Sequence[DriveGains | None] | None = None, *, control_period: float):
        """`control_period` [s] is the scenario's, always given: the backward differences, the
        integral and the slip damping are per control period."""
        self.params = [params] if isinstance(params, RobotParams) else list(params)
        n = len(self.params)
        per_row = gains if isinstance(gains, Sequence) else [gains] * n
        self.gains = [g or DriveGains() for g in per_row]
        wheels, holonomic = {p.n_wheels for p in self.params}, {p.holonomic for p in self.params}
        if len(wheels) != 1 or len(holonomic) != 1 or len(self.gains) != n:
            raise ValueError(f"a drive takes robots of one wheel count and holonomy with a gain set each, got wheel "
                             f"counts {sorted(wheels)}, holonomic {sorted(holonomic)} and {len(self.gains)} gain sets "
                             f"for {n} robots")
        self.n_wheels = wheels.pop()
        self.holonomic = holonomic.pop()
        self.control_period = control_period
        p, g = self.params, self.gains
        self.k_p = np.array([[x.k_v, x.k_v, x.k_omega] for x in g], float)  # (n, 3) on (u, w, omega)
        self.k_i = _column([x.k_i for x in g], 3)
        self.k_lateral = np.array([x.k_lateral for x in g], float)
        self.track = np.array([x.acceleration == "track" for x in g])
        self.mass_eff = np.array([x.mass_effective for x in p])
        self.inertia_eff = np.array([x.inertia_effective for x in p])
        self.md = np.array([x.mass * x.com_offset for x in p])
        # the (n, W, 3 or 2) allocation of the wrench components the robots exert, (F_u, F_w, M)
        # or a unicycle's (F, M): the minimum-norm inverse of those rows of the wheel map
        exerted = slice(None) if self.holonomic else slice(None, None, 2)
        self.allocation = np.stack([np.linalg.pinv(x.wheel_matrix[exerted]) for x in p])
        self.rolling = np.stack([x.wheel_matrix.T for x in p])  # (n, W, 3): wheel rate of (u, w, omega)
        # traction control: slip damping per wheel [N m s/rad] and dead band [rad/s]
        w = self.n_wheels
        self.slip_gain = _column([x.wheel_spin_inertia * min(y.k_slip, 1.0 / control_period)
                                  for x, y in zip(p, g, strict=True)], w)
        self.slip_band = _column([y.slip_deadband / x.wheel_radius for x, y in zip(p, g, strict=True)], w)
        self._traction = self.slip_gain[:, 0] > 0.0
        motors = [x.motor for x in p]
        self._motor = (_column([m.k_wheel for m in motors], w), _column([m.resistance for m in motors], w),
                       _column([m.v_max for m in motors], w))
        self._torque_limit = _column([m.torque_limit for m in motors], w)
        self.reset()

    @classmethod
    def stack(cls, drives: Sequence[Drive]) -> Drive:
        """One drive for the robots of several (of this class, one control period)."""
        return cls([p for d in drives for p in d.params], [g for d in drives for g in d.gains],
                   control_period=drives[0].control_period)

    def reset(self) -> None:
        n = len(self.params)
        self._last = ("", 0)  # kind and width of the last command: the memories below belong to it
        self._prev: np.ndarray | None = None  # last velocity command, for its backward difference
        self._v_ref: np.ndarray | None = None  # the velocity reference of "track" accelerations
        self._integral = np.zeros((n, 3))  # of the (u, w, omega) velocity errors
        self.saturated: np.ndarray = np.zeros(n, bool)
        self.slipping = np.zeros(n, bool)

    # -- arrays: the loop's interface ------------------------------------------------------------
    def wheel_torques(self, kind: str, values: np.ndarray, rows: np.ndarray, rates: np.ndarray,
                      steer: np.ndarray) -> np.ndarray:
        """(n, W) wheel torque requests for (n, width) commands of `kind` at the measured (n, >= 6)
        state rows (x, y, theta, u, w, omega, ...), (n, W) wheel rates and (n,) steering angles.

        Raises:
            CommandRejected: a robot cannot take a command of this kind or width.
        """
        width = values.shape[1]
        if (kind, width) != self._last:
            self._last, self._prev, self._v_ref = (kind, width), None, None
        if kind == "wheel_torque":
            if width != self.n_wheels:
                raise CommandRejected(0, f"expected {self.n_wheels} wheel torques, got {width}")
            self.slipping[:] = False
            return values
        if width == 3 and not self.holonomic:
            raise CommandRejected(0, f"a {self.params[0].robot_type} robot takes 2 command values, got 3")
        if width not in (2, 3):
            raise CommandRejected(0, f"expected 2 or 3 command values, got {width}")
        vel = rows[:, 3:6]
        excess = self._slip_excess(vel, rates)
        if kind == "velocity":
            prev = values if self._prev is None else self._prev
            self._prev = values.copy()
            wrench = self._acceleration_wrench(self._follow(values, (values - prev) / self.control_period, vel), vel)
        elif kind == "acceleration":
            wrench = self._acceleration_wrench(self._tracked(values, vel), vel)
        elif kind == "wrench":
            wrench = self._wrench(values, vel)
        else:
            raise CommandRejected(0, f"a {self.params[0].robot_type} robot cannot take a {kind!r} command")
        tau = (self.allocation @ wrench[:, :, None])[:, :, 0]
        return tau - self.slip_gain * excess

    def motor_voltages(self, torques: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """(n, W) voltages of the voltage-mode driver (nominal K, R); notes saturation per robot."""
        volts = driver_voltage(torques, rates, *self._motor)
        self.saturated = np.asarray(short_of(torques, motor_torque(volts, rates, *self._motor, self._torque_limit)).any(axis=1))
        return volts

    @property
    def steer_command(self) -> np.ndarray | None:
        """(n,) steering-servo angle commands of this step (NaN: hold); None for unsteered robots."""
        return None

    # -- one robot ----------------------------------------------------------------------------------
    def torques(self, command: Command, state: RobotState) -> np.ndarray:
        """(W,) wheel torque requests of a one-row drive for one robot's `command` at `state`."""
        values = np.asarray(command.values, float)
        rates = state.wheel_rates if len(state.wheel_rates) == self.n_wheels else np.full(self.n_wheels, np.nan)
        row = np.array([[state.x, state.y, state.theta, state.u, state.w, state.omega]])
        return self.wheel_torques(command.kind, values[None], row, np.asarray(rates, float)[None],
                                  np.array([state.steer]))[0]

    def voltages(self, torques: np.ndarray, wheel_rates: np.ndarray) -> np.ndarray:
        """(W,) voltages of a one-row drive."""
        return self.motor_voltages(np.asarray(torques, float)[None], np.asarray(wheel_rates, float)[None])[0]

    # -- the pieces -----------------------------------------------------------------------------------
    def _slip_excess(self, vel: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """(n, W) wheel rate minus the rolling rate of its contact point, beyond the dead band [rad/s]
        (0 inside it, and without traction control or wheel rates)."""
        # rolling rates are the transpose of the wheel map (power duality): (a_n . (v + w x r_n)) / r_w
        slip = rates - (self.rolling @ vel[:, :, None])[:, :, 0]
        beyond = np.abs(slip) - self.slip_band
        outside = beyond > 0.0
        self.slipping = outside.any(axis=1) & self._traction
        return np.where(outside, np.copysign(beyond, slip), 0.0)

    def _follow(self, target: np.ndarray, rate: np.ndarray, vel: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Accelerations that make the velocities follow `target` (body-frame rate `rate`): P + I.
        The integral runs on the `active` rows (all by default)."""
        width = target.shape[1]
        cols = slice(None, None, 2) if width == 2 else slice(None)  # (u, omega) or (u, w, omega)
        err = target - vel[:, cols]
        # anti-windup: hold the integral while a motor is at its limit or a wheel has lost grip
        hold = self.saturated | self.slipping if active is None else ~active | self.saturated | self.slipping
        self._integral[:, cols] += err * (~hold * self.control_period)[:, None]
        acc = rate + self.k_p[:, cols] * err + self.k_i[:, cols] * self._integral[:, cols]
        if width == 2:
            return acc
        # body-frame rates of (u, w) -> inertial acceleration components (rotating frame)
        u, w, om = vel.T
        return np.column_stack([acc[:, 0] - om * w, acc[:, 1] + om * u, acc[:, 2]])

    def _tracked(self, values: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The accelerations the drive realises: the law's ("direct"), or tracked through a velocity
        reference they are integrated into ("track", docs/models.md §7.1, "for 001")."""
        if not self.track.any():
            return values
        width = values.shape[1]
        cols = [0, 2] if width == 2 else [0, 1, 2]
        measured = vel[:, cols]
        if self._v_ref is None:
            self._v_ref = measured.copy()
        # (re)start, and track-back anti-windup in saturation or slip
        restart = self.saturated | self.slipping
        self._v_ref[restart] = measured[restart]
        rate = values.copy()
        if width == 3:  # inertial components -> body-frame rates of (u, w)
            rate[:, 0] += vel[:, 2] * vel[:, 1]
            rate[:, 1] -= vel[:, 2] * vel[:, 0]
        target = self._v_ref
        self._v_ref = target + rate * self.control_period
        return np.where(self.track[:, None], self._follow(target, rate, vel, self.track), values)

    def _acceleration_wrench(self, acc: np.ndarray, vel: np.ndarray) -> np.ndarray:
        if acc.shape[1] == 3:
            return np.column_stack([self.mass_eff * acc[:, 0], self.mass_eff * acc[:, 1], self.inertia_eff * acc[:, 2]])
        u, om = vel[:, 0], vel[:, 2]
        wrench = np.empty((len(acc), 2))
        wrench[:, 0] = self.mass_eff * acc[:, 0] - self.md * (om * om)
        wrench[:, 1] = self.inertia_eff * acc[:, 1] + self.md * u * om
        return self._wrench(wrench, vel)

    def _wrench(self, values: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The wrench components the robots exert: a unicycle's (F, M), a holonomic robot's
        (F_u, F_w, M), where a 2-wide wrench gets the lateral hold."""
        if values.shape[1] == 3 or not self.holonomic:
            return values
        u, w, om = vel.T
        return np.column_stack([values[:, 0], self.mass_eff * (om * u - self.k_lateral * w), values[:, 1]])
