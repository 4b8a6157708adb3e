"""Nominal robot parameters, read once from the unperturbed compiled model.

`RobotParams` is the one source of truth for every geometric, inertial and motor number a
controller or the drive layer uses. It is a plain frozen dataclass (no MuJoCo import), so the
control layer can depend on it. `formation_mj.robots.read_params.read_params` fills it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from formation_mj.kinds import KindCapabilities

if TYPE_CHECKING:
    from formation_mj.footprint import Footprint


@dataclass(frozen=True)
class MotorParams:
    """DC motor with gearbox, motor-side constants.

    Attributes:
        k: torque / back-EMF constant at the motor shaft [N m / A = V s / rad].
        resistance: armature resistance [ohm].
        gear: gear ratio N (wheel speed = motor speed / N).
        v_max: supply voltage limit [V].
        i_max: current limit [A].
        rotor_inertia: rotor inertia at the motor shaft [kg m^2].
    """

    k: float
    resistance: float
    gear: float
    v_max: float
    i_max: float
    rotor_inertia: float

    @property
    def k_wheel(self) -> float:
        """Torque constant referred to the wheel, N*K [N m / A]."""
        return self.gear * self.k

    @property
    def torque_limit(self) -> float:
        """Current-limited wheel torque N*K*I_max [N m]."""
        return self.k_wheel * self.i_max

    @property
    def stall_torque(self) -> float:
        """Voltage-limited wheel torque at zero speed, N*K*V_max/R [N m]."""
        return self.k_wheel * self.v_max / self.resistance

    @property
    def no_load_speed(self) -> float:
        """Wheel speed where back-EMF equals V_max [rad/s]."""
        return self.v_max / self.k_wheel

    def available_torque(self, wheel_rate: np.ndarray, voltage: np.ndarray) -> np.ndarray:
        """Wheel torque the motor delivers at `voltage` and `wheel_rate` (the DC-motor line)."""
        return motor_torque(voltage, wheel_rate, self.k_wheel, self.resistance, self.v_max, self.torque_limit)

    def saturated(self, requested: np.ndarray, voltage: np.ndarray, wheel_rate: np.ndarray) -> np.ndarray:
        """Per wheel: the motor cannot deliver the request at this voltage (voltage or current limit)."""
        return short_of(requested, self.available_torque(wheel_rate, voltage))


# The DC-motor equations, written once: the motor constants may be scalars (`MotorParams`) or
# (n, 1) columns of the robots of one `Drive`, broadcast over the wheels.
def driver_voltage(torque: np.ndarray, wheel_rate: np.ndarray, k_wheel, resistance, v_max) -> np.ndarray:
    """Voltage-mode driver: V = clip(R/K tau + K w, +-V_max)."""
    return np.clip(resistance / k_wheel * torque + k_wheel * wheel_rate, -v_max, v_max)


def motor_torque(voltage: np.ndarray, wheel_rate: np.ndarray, k_wheel, resistance, v_max,
                 torque_limit) -> np.ndarray:
    """The DC-motor line: tau = K/R (clip(V, +-V_max) - K w), clipped to the current limit."""
    v = np.clip(voltage, -v_max, v_max)
    return np.clip(k_wheel / resistance * (v - k_wheel * wheel_rate), -torque_limit, torque_limit)


def short_of(requested: np.ndarray, delivered: np.ndarray) -> np.ndarray:
    """Where a delivered torque misses its request by more than rounding."""
    return np.abs(delivered - requested) > 1e-9 + 1e-6 * np.abs(requested)


@dataclass(frozen=True)
class WheelActuators:
    """A file's own wheel actuators (`actuation = "model"`, docs/own-robots.md), one of each per
    driven wheel, in the affine form MuJoCo applies: actuator force g ctrl + b v, with v = N qdot the
    actuator velocity, clipped to +-force_limit, and joint torque N times that.

    Attributes:
        servo: "torque" (b = 0: the control is a force) or "velocity" (b < 0: a rate servo whose
            control is the actuator velocity it holds, -g ctrl / b).
        gain: (W,) g; damping: (W,) b [force per actuator velocity]; gear: (W,) N.
        ctrl_low, ctrl_high: (W,) the control range (+-inf: not limited).
        force_limit: (W,) |actuator force| limit (inf: not limited).
    """

    servo: str
    gain: np.ndarray
    damping: np.ndarray
    gear: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    force_limit: np.ndarray


@dataclass(frozen=True)
class RobotParams(KindCapabilities):
    """Nominal parameters of one robot, in its body frame (x forward, y left, origin at the
    axle midpoint for differential drive and car-like robots, at the centre for omni robots).

    Attributes:
        name: robot name in the scene (`leader`, `f1`, ...).
        robot_type: the robot type's name (`diffdrive`, `omni`, `carlike`, or a user's type).
        kind: the type's Campion (m, s) class (formation_mj/kinds.py): what laws and plants ask.
        mass: total mass [kg].
        inertia_z: yaw inertia about the body origin, wheels included [kg m^2].
        com_offset: CoM position ahead of the origin, d_c [m].
        wheel_radius: driven-wheel radius r_w [m].
        wheel_positions: (n_wheels, 2) driven-wheel contact centres in the body frame [m].
        wheel_axes: (n_wheels, 2) unit drive (rolling) directions of the driven wheels.
        wheel_spin_inertia: spin inertia of one driven wheel plus reflected rotor [kg m^2].
        lookahead: off-axis reference point distance d ahead of the origin [m].
        body_radius: radius of the chassis footprint [m].
        motor: the wheel motor.
        wheelbase: rear axle to steering axis (car-like only) [m].
        steer_limit: steering angle limit (car-like only) [rad].
        steer_rate_limit: steering rate limit (car-like only) [rad/s].
        footprint: the chassis's plan-view outline in the body frame (`formation_mj.footprint`;
            read from the model, None for parameters built by hand).
        actuators: the file's own wheel actuators of a file robot with `actuation = "model"`
            (`motor` is then their equivalent for limits); None: formation-mj's DC motors.
    """

    name: str
    robot_type: str
    kind: str  # Campion (m, s) class of its type, e.g. "(2,0)" (formation_mj/kinds.py)
    mass: float
    inertia_z: float
    com_offset: float
    wheel_radius: float
    wheel_positions: np.ndarray
    wheel_axes: np.ndarray
    wheel_spin_inertia: float
    lookahead: float
    body_radius: float
    motor: MotorParams
    wheelbase: float = 0.0
    steer_limit: float = 0.0
    steer_rate_limit: float = 0.0
    footprint: Footprint | None = None
    actuators: WheelActuators | None = None

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_positions)

    @property
    def half_track(self) -> float:
        """Half the distance between the two driven wheels, b [m] (diffdrive, carlike)."""
        return float(abs(self.wheel_positions[0, 1]))

    @property
    def wheel_distance(self) -> float:
        """Distance D of the omni wheels from the centre [m]."""
        return float(np.hypot(*self.wheel_positions[0]))

    @cached_property
    def mass_effective(self) -> float:
        """m_e = m + sum of wheel inertias seen in translation (2 wheels per direction)."""
        return self.mass + 2.0 * self.wheel_spin_inertia / self.wheel_radius**2

    @cached_property
    def wheel_levers(self) -> np.ndarray:
        """(n_wheels,) yaw lever of each driven wheel, r_n x a_n (2-D cross product) [m]."""
        r, a = self.wheel_positions, self.wheel_axes
        return r[:, 0] * a[:, 1] - r[:, 1] * a[:, 0]

    @cached_property
    def wheel_matrix(self) -> np.ndarray:
        """B, (3, n_wheels): body wrench (F_u, F_w, M) = B tau, f_n = tau_n / r_w along each drive
        axis a_n at r_n; by power duality B^T maps (u, w, omega) to the rolling wheel rates. For a
        differential drive (left, right) at +-b: F_u = (tau_L + tau_R)/r_w, M = b (tau_R - tau_L)/r_w."""
        return np.vstack([self.wheel_axes.T, self.wheel_levers]) / self.wheel_radius

    def wheel_wrench(self, torques: np.ndarray) -> np.ndarray:
        """B tau of the nominal plant, (3,): the forces f = tau / r_w summed along the axes and levers."""
        f = np.asarray(torques, float) / self.wheel_radius
        force = self.wheel_axes.T @ f
        return np.array([force[0], force[1], float(self.wheel_levers @ f)])

    def rolling_rates(self, body_velocity: np.ndarray) -> np.ndarray:
        """B^T (u, w, omega) of the nominal plant: wheel rates (a_n . (v + omega x r_n)) / r_w, (n_wheels,)."""
        u, w, om = body_velocity
        vel = np.array([u, w]) + om * np.stack([-self.wheel_positions[:, 1], self.wheel_positions[:, 0]], axis=1)
        return np.einsum("ij,ij->i", self.wheel_axes, vel) / self.wheel_radius

    @cached_property
    def inertia_effective(self) -> float:
        """I_e = I_z + sum_n I_w (r_n x a_n)^2 / r_w^2 (wheel inertia seen in yaw)."""
        return self.inertia_z + self.wheel_spin_inertia * float(np.sum(self.wheel_levers**2)) / self.wheel_radius**2

    @property
    def max_wheel_speed(self) -> float:
        """No-load wheel speed [rad/s]."""
        return self.motor.no_load_speed

