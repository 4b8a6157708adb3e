"""The sensors read the physics: encoders count the wheel joints' turns, the gyro reads the body's
yaw rate, the rangefinders the distance to walls and robots, the accelerometer and magnetometer the
Robotarium's conventions; each within the original's noise model. A robot that hits a wall shows
the contact in debug()."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj.robotarium import Robotarium
from formation_mj.robotarium.noise import COUNTS_PER_RADIAN

WALL_X = 0.5
WALL = np.array([[[WALL_X, WALL_X], [-0.5, 0.5]]])  # one segment [[x1, x2], [y1, y2]]


def drive(r: Robotarium, steps: int, dxu) -> list[dict]:
    seen = []
    for k in range(steps):
        r.get_poses()
        r.set_velocities(np.arange(r.number_of_robots), dxu(k) if callable(dxu) else dxu)
        r.step()
        seen.append({"encoders": r.get_encoders(), "gyros": r.get_gyros(), "distances": r.get_distances(),
                     "acc": r.get_accelerations(), "mag": r.get_magnetic_fields(), "orient": r.get_orientations()})
    return seen


def test_encoders_count_the_wheel_angle_and_the_gyro_reads_the_yaw_rate(tmp_path):
    r = Robotarium(number_of_robots=1, initial_conditions=np.zeros((3, 1)), out=tmp_path)
    seen = drive(r, 120, lambda k: np.array([[0.15 * np.sin(0.05 * k)], [2.0 * np.cos(0.07 * k)]]))
    r.close()
    with np.load(tmp_path / "trajectory.npz") as f:
        traj = dict(f)
    angle = traj["wheel_angle"][:, 0, :]  # (n, 2) left, right
    enc = np.array([s["encoders"][:, 0] for s in seen])  # after step j: the state of sample j + 1
    assert enc.dtype == np.int32
    true = (angle[1:] - angle[0]) * COUNTS_PER_RADIAN
    # the original's model: per step, noise of std 0.25 sqrt(max(|counts|, 1)) and rounding (std 1/sqrt(12))
    step_counts = np.abs(np.diff(angle, axis=0)) * COUNTS_PER_RADIAN
    sigma = np.sqrt(np.cumsum(0.25 ** 2 * np.maximum(step_counts, 1.0) + 1 / 12, axis=0))
    err = enc[: len(true)] - true
    assert np.all(np.abs(err) <= 5 * sigma + 1)
    assert np.abs(true).max() > 1000  # the wheels turned many counts
    yaw_rate = traj["vel"][1:, 0, 2]
    gyro = np.array([s["gyros"][2, 0] for s in seen])[: len(yaw_rate)]
    assert np.abs(gyro - yaw_rate).max() <= 5 * Robotarium.GYRO_NOISE_STDS[2]
    assert np.abs(yaw_rate).max() > 1.0
    # the commanded rate is not what the robot turns at: the motors lag it
    commanded = np.array([2.0 * np.cos(0.07 * k) for k in range(len(yaw_rate))])
    assert np.abs(gyro - commanded).max() > 10 * Robotarium.GYRO_NOISE_STDS[2]


def test_a_rangefinder_facing_a_wall_reads_its_distance(tmp_path):
    r = Robotarium(number_of_robots=1, initial_conditions=np.zeros((3, 1)), obstacles=WALL,
                   use_distance_sensors=True, out=tmp_path)
    seen = drive(r, 60, np.zeros((2, 1)))
    r.close()
    front = np.array([s["distances"][3, 0] for s in seen])  # sensor 3: 0.05 m ahead, heading 0
    expected = WALL_X - 0.05
    sigma = Robotarium.DISTANCE_SENSOR_ERROR * expected
    read = front[front >= 0]
    near = np.abs(read - expected) <= 3 * sigma + 0.002  # the wall's face is 1 mm before its segment
    assert near.mean() >= 0.9  # the rest: outliers and dropouts (4.9 % of readings)
    assert abs(np.median(read) - expected) < 0.01
    back = np.array([s["distances"][0, 0] for s in seen])  # facing away: nothing within 1.2 m
    assert (back == -1).all()


def test_rangefinders_see_other_robots_without_noise(tmp_path):
    ic = np.array([[0.0, 0.4], [0.0, 0.0], [0.0, 0.0]])
    r = Robotarium(number_of_robots=2, initial_conditions=ic, use_distance_sensors=True, out=tmp_path,
                   onboard_sensors={"noise": False})
    seen = drive(r, 3, np.zeros((2, 2)))
    r.close()
    # robot 1's chassis (radius 0.055, centred 0.01 ahead of its axle) begins at 0.4 - 0.045
    assert seen[-1]["distances"][3, 0] == pytest.approx(0.4 - 0.045 - 0.05, abs=0.002)
    ends = r.get_distance_endpoints()
    assert ends.shape == (2, 7, 2)
    assert ends[:, 3, 0] == pytest.approx([0.355, 0.0], abs=0.003)


def test_imu_conventions_gravity_on_minus_z_field_and_degrees(tmp_path):
    ic = np.array([[0.0], [0.0], [-1.0]])
    r = Robotarium(number_of_robots=1, initial_conditions=ic, out=tmp_path)
    seen = drive(r, 30, np.zeros((2, 1)))
    r.close()
    acc = np.array([s["acc"][:, 0] for s in seen[10:]])
    mean = acc.mean(axis=0)
    assert mean[2] == pytest.approx(-9.81, abs=0.02)  # MuJoCo's accelerometer reads +9.81 here
    assert np.abs(mean[:2]).max() < 0.1  # the robot at rest sits pitched by its soft contacts: 0.35 deg
    mag = np.array([s["mag"][:, 0] for s in seen[10:]]).mean(axis=0)
    b, bz = Robotarium.MAGNETOMETER_XY_AVG, Robotarium.MAGNETOMETER_Z_AVG
    assert mag == pytest.approx([b * np.cos(-1.0), -b * np.sin(-1.0), bz], abs=3.5)
    orient = np.array([s["orient"][0] for s in seen])
    assert np.abs(orient - np.rad2deg(2 * np.pi - 1.0)).max() < 5 * Robotarium.ORIENTATION_NOISE_STD


def test_a_robot_that_hits_a_wall_shows_the_contact_in_debug(tmp_path, capsys):
    r = Robotarium(number_of_robots=1, initial_conditions=np.array([[0.3], [0.0], [0.0]]), obstacles=WALL,
                   out=tmp_path)
    drive(r, 60, np.array([[0.1], [0.0]]))  # 0.2 m in 1.98 s; the chassis front is 0.135 m from the wall
    r.debug()
    out = capsys.readouterr().out
    assert r.errors["obstacle_contacts"] > 10
    assert f"Simulation had {r.errors['obstacle_contacts']} time steps where robots touched a wall or obstacle" in out
    assert "your script will NOT run on the Robotarium" in out
    assert r.get_poses()[0, 0] < WALL_X - 0.06  # the wall held it


def test_a_robot_in_the_open_shows_no_contact(tmp_path, capsys):
    r = Robotarium(number_of_robots=1, initial_conditions=np.array([[0.3], [0.0], [np.pi]]), obstacles=WALL,
                   out=tmp_path)
    drive(r, 60, np.array([[0.1], [0.0]]))
    r.debug()
    assert "touched" not in capsys.readouterr().out
    assert "obstacle_contacts" not in r.errors
