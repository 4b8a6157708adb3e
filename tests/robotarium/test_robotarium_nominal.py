"""The nominal plant integrates the original simulator's forward-Euler unicycle step at TIME_STEP,
after the original's wheel-speed threshold; the class constants are those of its V2.0.0 release."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from formation_mj.robotarium import Robotarium

T = 0.033


def euler(poses: np.ndarray, dxu: np.ndarray) -> np.ndarray:
    """The test's own Euler step: wheel speeds (v -+ b omega / 2) / r clipped to 0.2 / 0.016 rad/s, back to
    (v, omega), then x += T v cos(theta), y += T v sin(theta), theta += T omega, wrapped."""
    r, b, top = 0.016, 0.11, 0.2 / 0.016
    left = np.clip((2 * dxu[0] - b * dxu[1]) / (2 * r), -top, top)
    right = np.clip((2 * dxu[0] + b * dxu[1]) / (2 * r), -top, top)
    v, w = r / 2 * (left + right), r / b * (right - left)
    out = poses.copy()
    out[0] += T * v * np.cos(poses[2])
    out[1] += T * v * np.sin(poses[2])
    out[2] = np.arctan2(np.sin(poses[2] + T * w), np.cos(poses[2] + T * w))
    return out


def commands(k: int, n: int) -> np.ndarray:
    """Varied commands, some beyond the wheel-speed limit (so the threshold acts)."""
    phase = 0.05 * k + np.arange(n)
    return np.vstack([0.25 * np.sin(phase), 3.0 * np.cos(1.3 * phase)])


def test_poses_equal_a_test_written_euler_integration_over_900_steps(tmp_path):
    n = 5
    ic = np.vstack([np.linspace(-1, 1, n), np.linspace(-0.5, 0.5, n), np.linspace(-3, 3, n)])
    r = Robotarium(number_of_robots=n, initial_conditions=ic, plant="nominal", out=tmp_path,
                   onboard_sensors={"noise": False})
    mine = ic.copy()
    worst = 0.0
    for k in range(900):
        x = r.get_poses()
        worst = max(worst, float(np.abs(x - mine).max()))
        dxu = commands(k, n)
        r.set_velocities(np.arange(n), dxu)
        r.step()
        mine = euler(mine, dxu)
    worst = max(worst, float(np.abs(r.get_poses() - mine).max()))
    assert worst <= 1e-12
    # the threshold acted: without it the poses part
    assert r.errors["exceeded_actuator_limits"] > 100


def test_the_threshold_is_the_originals_not_a_plain_saturation(tmp_path):
    r = Robotarium(number_of_robots=1, initial_conditions=np.zeros((3, 1)), plant="nominal", out=tmp_path)
    r.get_poses()
    r.set_velocities(np.array([0]), np.array([[0.2], [1.0]]))  # right wheel 14.2 rad/s: clipped to 12.5
    r.step()
    x = r.get_poses()
    left, right = (0.4 - 0.11) / 0.032, 12.5
    assert x[2, 0] == pytest.approx(T * 0.016 / 0.11 * (right - left), rel=1e-14)
    assert x[0, 0] == pytest.approx(T * 0.008 * (left + right), rel=1e-14)


def test_the_class_constants_are_those_of_v2_0_0():
    assert (Robotarium.TIME_STEP, Robotarium.MAX_LINEAR_VELOCITY, Robotarium.ROBOT_DIAMETER) == (0.033, 0.2, 0.11)
    assert (Robotarium.WHEEL_RADIUS, Robotarium.BASE_LENGTH) == (0.016, 0.11)
    assert (Robotarium.COLLISION_DIAMETER, Robotarium.COLLISION_OFFSET, Robotarium.CENTER_OFFSET) == (0.135, 0.025, 0.01)
    assert Robotarium.BOUNDARIES.tolist() == [-1.6, 1.6, -1.0, 1.0]
    assert Robotarium.MAX_WHEEL_VELOCITY == 12.5
    assert math.isclose(Robotarium.MAX_ANGULAR_VELOCITY, 2 * 0.2 / 0.11)
    assert (Robotarium.ENCODER_COUNTS_PER_REVOLUTION, Robotarium.MOTOR_GEAR_RATIO) == (28, 100.37)
    assert Robotarium.DISTANCE_SENSOR_RANGE == 1.2 and Robotarium.DISTANCE_SENSORS_ORIENTATION.shape == (3, 7)
    assert (Robotarium.MAGNETOMETER_XY_AVG, Robotarium.MAGNETOMETER_Z_AVG) == (6.0712, -39.8594)


def test_outputs_are_written_when_the_object_is_closed_without_debug(tmp_path):
    r = Robotarium(number_of_robots=2, initial_conditions=np.array([[0.0, 0.1], [0.0, 0.0], [0.0, 0.0]]),
                   plant="nominal", out=tmp_path / "o")
    for _ in range(3):
        r.get_poses()
        r.set_velocities(np.arange(2), np.zeros((2, 2)))
        r.step()
    assert not (tmp_path / "o").exists()
    with r:
        pass
    summary = json.loads((tmp_path / "o" / "robotarium.json").read_text())
    assert summary["iterations"] == 3
    assert summary["counts"]["robots_too_close"] == 3  # 0.1 m apart: one pair at each step
    assert summary["counts"]["robot_contacts"] == 3  # chassis of 0.11 m overlap on the nominal plant
    with np.load(tmp_path / "o" / "robotarium.npz") as f:
        assert f["poses"].shape == (3, 3, 2)


def test_outputs_are_written_when_the_interpreter_exits(tmp_path):
    import subprocess
    import sys
    script = ("import numpy as np\nfrom formation_mj.robotarium import Robotarium\n"
              f"r = Robotarium(number_of_robots=1, initial_conditions=np.zeros((3, 1)), plant='nominal', out={str(tmp_path)!r})\n"
              "r.get_poses(); r.step()\n")
    subprocess.run([sys.executable, "-c", script], check=True)
    assert json.loads((tmp_path / "robotarium.json").read_text())["iterations"] == 1


def readings(tmp_path, seed: int) -> np.ndarray:
    r = Robotarium(number_of_robots=2, initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 1.0]]),
                   plant="nominal", out=tmp_path / str(seed), onboard_sensors={"seed": seed})
    rows = []
    for _ in range(20):
        r.get_poses()
        r.set_velocities(np.arange(2), np.array([[0.1, 0.05], [0.5, -1.0]]))
        r.step()
        rows.append(np.concatenate([r.get_encoders().ravel(), r.get_accelerations().ravel(), r.get_gyros().ravel(),
                                    r.get_magnetic_fields().ravel(), r.get_orientations()]))
    r.close()
    return np.array(rows)


def test_the_noise_stream_is_seeded(tmp_path):
    first, again, other = readings(tmp_path / "a", 3), readings(tmp_path / "b", 3), readings(tmp_path / "c", 4)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 0.01
