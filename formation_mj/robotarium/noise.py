"""The original's measurement models, applied to true values from one seeded stream.

Each function takes the true quantity (from the physics, or from the nominal plant's state) and the
`numpy.random.Generator` of the run, and returns the reading in the original's conventions. With
`noisy=False` the readings are the true values in those conventions (encoders still whole counts).
"""

from __future__ import annotations

import numpy as np

from formation_mj.robotarium.constants import Constants as C

COUNTS_PER_RADIAN = C.ENCODER_COUNTS_PER_REVOLUTION * C.MOTOR_GEAR_RATIO / (2.0 * np.pi)


def encoder_step(delta_angle: np.ndarray, rng: np.random.Generator, noisy: bool) -> np.ndarray:
    """(2, N) whole counts to add for wheel turns `delta_angle` [rad] in one step: the original adds
    Gaussian noise of std ENCODER_NOISE_STD * sqrt(max(|counts|, 1)), then rounds each step's counts."""
    counts = delta_angle * COUNTS_PER_RADIAN
    if noisy:
        counts = counts + C.ENCODER_NOISE_STD * np.sqrt(np.maximum(np.abs(counts), 1.0)) * rng.standard_normal(counts.shape)
    return np.round(counts)


def vector3(true: np.ndarray, stds: np.ndarray, rng: np.random.Generator, noisy: bool) -> np.ndarray:
    """(3, N) readings with independent Gaussian noise of std `stds` per axis (accelerometer, gyro,
    magnetometer)."""
    return true + stds[:, None] * rng.standard_normal(true.shape) if noisy else true.copy()


def orientation(yaw: np.ndarray, rng: np.random.Generator, noisy: bool) -> np.ndarray:
    """(N,) headings in degrees modulo 360 with Gaussian noise of ORIENTATION_NOISE_STD degrees."""
    degrees = np.rad2deg(yaw)
    if noisy:
        degrees = degrees + C.ORIENTATION_NOISE_STD * rng.standard_normal(degrees.shape)
    return np.mod(degrees, 360.0)


def distances(true: np.ndarray, rng: np.random.Generator, noisy: bool) -> np.ndarray:
    """(7, N) time-of-flight readings [m] from true ranges (NaN where the ray sees nothing in
    DISTANCE_SENSOR_RANGE): one uniform draw per reading picks a dropout (no reading), an outlier
    (uniform in the range) or a nominal reading with Gaussian noise of DISTANCE_SENSOR_ERROR of the
    range, clipped to 3 sigma; readings are clamped to [0, range]; no reading is -1."""
    out = true.copy()
    if noisy:
        pick = rng.random(true.shape)
        dropout = pick < C.DISTANCE_SENSOR_DROPOUT_PROB
        outlier = ~dropout & (pick < C.DISTANCE_SENSOR_DROPOUT_PROB + C.DISTANCE_SENSOR_OUTLIER_PROB)
        sigma = C.DISTANCE_SENSOR_ERROR * np.nan_to_num(true)
        gauss = np.clip(sigma * rng.standard_normal(true.shape), -3.0 * sigma, 3.0 * sigma)
        uniform = C.DISTANCE_SENSOR_RANGE * rng.random(true.shape)
        seen = np.isfinite(true)
        out = np.where(seen & outlier, uniform, np.where(seen, true + gauss, np.nan))
        out[dropout] = np.nan
    out = np.clip(out, 0.0, C.DISTANCE_SENSOR_RANGE)
    return np.where(np.isnan(out), -1.0, out)


def endpoints(poses: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """(2, 7, N) world points each reading ends at (NaN without a reading), as the original draws them."""
    s = C.DISTANCE_SENSORS_ORIENTATION
    c, sn = np.cos(poses[2]), np.sin(poses[2])
    start_x = poses[0][None] + c[None] * s[0][:, None] - sn[None] * s[1][:, None]
    start_y = poses[1][None] + sn[None] * s[0][:, None] + c[None] * s[1][:, None]
    heading = poses[2][None] + s[2][:, None]
    valid = readings >= 0
    out = np.stack([start_x + readings * np.cos(heading), start_y + readings * np.sin(heading)])
    out[:, ~valid] = np.nan
    return out
