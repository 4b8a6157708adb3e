"""The GTernal's onboard sensors: true values (from MuJoCo's sensors, or from the nominal plant's
state), then the original's noise, in the original's getters' shapes and conventions.

MuJoCo's accelerometer reads the specific force a - g in the sensor frame (+9.81 on z at rest);
the original reads a + g (-9.81 on z): the reading adds 2 g expressed in the sensor frame. The
magnetometer reads the model's `opt.magnetic`, set to (MAGNETOMETER_XY_AVG, 0, MAGNETOMETER_Z_AVG)
uT, north along world x, which gives the original's (B cos theta, -B sin theta, B_z).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from formation_mj.robotarium import noise
from formation_mj.robotarium.constants import Constants as C

N_TOF = 7
GRAVITY = 9.81


@dataclass
class Truth:
    """True values at one instant: wheel angles (2, N) [rad], accelerations a + g, angular
    rates and magnetic fields (3, N) in the IMU frame, ranges (7, N) [m] (NaN: nothing within range)."""

    wheel_angle: np.ndarray
    acceleration: np.ndarray
    gyro: np.ndarray
    magnetic: np.ndarray
    ranges: np.ndarray


def field_vector() -> np.ndarray:
    """The world magnetic field [uT] the magnetometer reads."""
    return np.array([C.MAGNETOMETER_XY_AVG, 0.0, C.MAGNETOMETER_Z_AVG])


class MujocoSensors:
    """Reads the GTernal sensors of robots `names` (prefix `<name>/`) from a compiled scene."""

    def __init__(self, model: mujoco.MjModel, names: Sequence[str]):
        model.opt.magnetic[:] = field_vector()

        def adr(robot: str, sensor: str) -> int:
            return int(model.sensor_adr[model.sensor(f"{robot}/{sensor}").id])

        self.angles = np.array([[adr(r, f"wheel_{side}_pos") for r in names] for side in ("left", "right")])
        self.acc = np.array([[adr(r, "imu_acc") + k for r in names] for k in range(3)])
        self.gyro = np.array([[adr(r, "imu_gyro") + k for r in names] for k in range(3)])
        self.mag = np.array([[adr(r, "imu_mag") + k for r in names] for k in range(3)])
        self.tof = np.array([[adr(r, f"tof_{j}") for r in names] for j in range(N_TOF)])
        self.imu_site = np.array([model.site(f"{r}/imu").id for r in names])

    def truth(self, data: mujoco.MjData) -> Truth:
        s = data.sensordata
        frames = data.site_xmat[self.imu_site].reshape(-1, 3, 3)  # sensor -> world, per robot
        up = frames[:, 2, :].T  # world z in each sensor frame: (3, N)
        ranges = s[self.tof].copy()
        ranges[(ranges < 0) | (ranges > C.DISTANCE_SENSOR_RANGE)] = np.nan
        return Truth(s[self.angles].copy(), s[self.acc] - 2.0 * GRAVITY * up, s[self.gyro].copy(), s[self.mag].copy(),
                     ranges)


class Onboard:
    """The readings the getters return, updated once per step from a `Truth`."""

    def __init__(self, n: int, rng: np.random.Generator, noisy: bool, distances_on: bool):
        self.rng, self.noisy, self.distances_on = rng, noisy, distances_on
        self.encoders = np.zeros((2, n))
        self.accelerations = np.zeros((3, n))
        self.gyros = np.zeros((3, n))
        self.magnetic_fields = np.zeros((3, n))
        self.orientations = np.zeros(n)
        self.distances = np.full((N_TOF, n), np.nan)
        self.endpoints = np.full((2, N_TOF, n), np.nan)
        self._angle: np.ndarray | None = None

    def start(self, truth: Truth) -> None:
        """The wheel angles the encoders count from (the original's initial encoders)."""
        self._angle = truth.wheel_angle.copy()

    def update(self, poses: np.ndarray, truth: Truth) -> None:
        rng, noisy = self.rng, self.noisy
        previous = truth.wheel_angle if self._angle is None else self._angle
        self.encoders += noise.encoder_step(truth.wheel_angle - previous, rng, noisy)
        self._angle = truth.wheel_angle.copy()
        if self.distances_on:
            self.distances = noise.distances(truth.ranges, rng, noisy)
            self.endpoints = noise.endpoints(poses, self.distances)
        self.accelerations = noise.vector3(truth.acceleration, C.ACCELEROMETER_NOISE_STDS, rng, noisy)
        self.gyros = noise.vector3(truth.gyro, C.GYRO_NOISE_STDS, rng, noisy)
        self.magnetic_fields = noise.vector3(truth.magnetic, C.MAGNETOMETER_NOISE_STDS, rng, noisy)
        self.orientations = noise.orientation(poses[2], rng, noisy)
