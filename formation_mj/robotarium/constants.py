"""The Robotarium simulator's constants (robotarium_python_simulator V2.0.0, `rps/robotarium_abc.py`),
as class attributes of `Constants`, and its unicycle <-> wheel-speed maps.

Every value is that release's; the GTernal robot file (assets/mjcf/gternal) puts the geometric ones
on the physical robot. Wheel rows are (left, right), as the original orders them.
"""

from __future__ import annotations

import math

import numpy as np


class Constants:
    """The class constants a Robotarium script reads (`Robotarium.TIME_STEP`, ...)."""

    TIME_STEP = 0.033  # s
    MAX_LINEAR_VELOCITY = 0.2  # m/s
    ROBOT_DIAMETER = 0.11  # m
    WHEEL_RADIUS = 0.016  # m
    BASE_LENGTH = 0.11  # m, between the wheels
    COLLISION_DIAMETER = 0.135  # m
    COLLISION_OFFSET = 0.025  # m, forward along the heading
    BOUNDARIES = np.array([-1.6, 1.6, -1.0, 1.0])  # m: x_min, x_max, y_min, y_max
    CENTER_OFFSET = 0.01  # m, forward: where the robot's collider sits

    DISTANCE_SENSOR_ERROR = 0.03  # fraction of the distance (1 sigma)
    DISTANCE_SENSOR_DROPOUT_PROB = 0.035
    DISTANCE_SENSOR_OUTLIER_PROB = 0.014
    DISTANCE_SENSOR_RANGE = 1.2  # m
    # (x, y, heading) of the seven time-of-flight sensors in the robot frame [m, m, rad]
    DISTANCE_SENSORS_ORIENTATION = np.array([
        [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
        [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
        [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
    ])

    ENCODER_COUNTS_PER_REVOLUTION = 28  # counts per motor revolution
    MOTOR_GEAR_RATIO = 100.37
    IMU_ORIENTATION = np.array([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])  # x, y [m], heading [rad]

    ENCODER_NOISE_STD = 0.25  # counts
    ACCELEROMETER_NOISE_STDS = np.array([0.012929, 0.012127, 0.052979])  # m/s^2
    GYRO_NOISE_STDS = np.array([0.001663, 0.001216, 0.002372])  # rad/s
    MAGNETOMETER_NOISE_STDS = np.array([3.275843, 2.365798, 5.232685])  # uT
    MAGNETOMETER_Z_AVG = -39.8594  # uT
    MAGNETOMETER_XY_AVG = 6.0712  # uT
    ORIENTATION_NOISE_STD = 0.310830  # degrees

    MAX_WHEEL_VELOCITY = MAX_LINEAR_VELOCITY / WHEEL_RADIUS  # rad/s
    MAX_ANGULAR_VELOCITY = 2.0 * (WHEEL_RADIUS / ROBOT_DIAMETER) * (MAX_LINEAR_VELOCITY / WHEEL_RADIUS)  # rad/s


def uni_to_diff(dxu: np.ndarray) -> np.ndarray:
    """(2, N) unicycle commands (v, omega) -> (2, N) wheel speeds (left, right) [rad/s]."""
    r, b = Constants.WHEEL_RADIUS, Constants.BASE_LENGTH
    return np.vstack([(2.0 * dxu[0] - b * dxu[1]) / (2.0 * r), (2.0 * dxu[0] + b * dxu[1]) / (2.0 * r)])


def diff_to_uni(dxdd: np.ndarray) -> np.ndarray:
    """(2, N) wheel speeds (left, right) -> (2, N) unicycle commands (v, omega)."""
    r, b = Constants.WHEEL_RADIUS, Constants.BASE_LENGTH
    return np.vstack([r / 2.0 * (dxdd[0] + dxdd[1]), r / b * (dxdd[1] - dxdd[0])])


def threshold(dxu: np.ndarray) -> np.ndarray:
    """The original's `_threshold`: each wheel speed clipped to +-MAX_WHEEL_VELOCITY, back to (v, omega)."""
    dxdd = uni_to_diff(dxu)
    return diff_to_uni(np.clip(dxdd, -Constants.MAX_WHEEL_VELOCITY, Constants.MAX_WHEEL_VELOCITY))
