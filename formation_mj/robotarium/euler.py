"""The nominal plant of the facade: the original simulator's forward-Euler unicycle step at
TIME_STEP, and the true sensor values of that kinematic robot (no rangefinders: it has no scene)."""

from __future__ import annotations

import numpy as np

from formation_mj.robotarium.constants import Constants as C
from formation_mj.robotarium.constants import uni_to_diff
from formation_mj.robotarium.sensors import GRAVITY, N_TOF, Truth, field_vector


class EulerPlant:
    """(3, N) poses advanced by x += T v cos(theta), y += T v sin(theta), theta += T omega, theta
    wrapped to (-pi, pi]; the wheels turn by the wheel speeds of the (thresholded) command."""

    def __init__(self, poses: np.ndarray):
        self.poses = poses.astype(float)
        n = poses.shape[1]
        self.wheel_angle = np.zeros((2, n))
        self.velocities = np.zeros((2, n))
        self._accel = np.zeros((2, n))  # (dv/dt, domega/dt) over the last step

    def step(self, velocities: np.ndarray) -> None:
        T = C.TIME_STEP
        p, v, w = self.poses, velocities[0], velocities[1]
        travel = T * v
        p[0] += travel * np.cos(p[2])
        p[1] += travel * np.sin(p[2])
        p[2] = np.arctan2(np.sin(p[2] + T * w), np.cos(p[2] + T * w))
        self.wheel_angle += T * uni_to_diff(velocities)
        self._accel = (velocities - self.velocities) / T
        self.velocities = velocities.copy()

    def truth(self) -> Truth:
        """Rigid-body acceleration plus gravity at the IMU point, body rates, field in the body frame."""
        x, y = C.IMU_ORIENTATION[0], C.IMU_ORIENTATION[1]
        v, w = self.velocities
        dv, dw = self._accel
        n = v.shape[0]
        acc = np.vstack([dv - dw * y - w * w * x, w * v + dw * x - w * w * y, np.full(n, -GRAVITY)])
        field = field_vector()
        c, s = np.cos(self.poses[2]), np.sin(self.poses[2])
        mag = np.vstack([field[0] * c, -field[0] * s, np.full(n, field[2])])
        gyro = np.vstack([np.zeros(n), np.zeros(n), w])
        return Truth(self.wheel_angle.copy(), acc, gyro, mag, np.full((N_TOF, n), np.nan))
