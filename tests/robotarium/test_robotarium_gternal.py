"""The GTernal robot file carries the Robotarium's published constants and the estimated motor of its
README; its sensors sit where the constants say; `show_figure` without a display records."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest

from formation_mj.robotarium import Robotarium
from formation_mj.robotarium.physics import PhysicsPlant


@pytest.fixture(scope="module")
def plant() -> PhysicsPlant:
    return PhysicsPlant(np.zeros((3, 1)), None, 0, viewer=False, real_time=False)


def test_the_compiled_robot_has_the_published_constants(plant):
    [p] = plant.sim.prepared[0].params
    assert p.robot_type == "gternal" and p.kind == "(2,0)"
    assert p.wheel_radius == pytest.approx(Robotarium.WHEEL_RADIUS)
    assert np.ptp(p.wheel_positions[:, 1]) == pytest.approx(Robotarium.BASE_LENGTH)
    assert p.body_radius == pytest.approx(Robotarium.ROBOT_DIAMETER / 2)
    assert p.motor.gear == pytest.approx(Robotarium.MOTOR_GEAR_RATIO)
    # the estimates of the README: 0.25 kg, K = 2e-3 V s/rad, R = 10 ohm, 6 V, 0.3 A
    assert p.mass == pytest.approx(0.25)
    assert (p.motor.k, p.motor.resistance, p.motor.v_max, p.motor.i_max) == pytest.approx((2e-3, 10.0, 6.0, 0.3))
    # the motor's no-load speed leaves the threshold's wheel speed headroom
    assert p.motor.v_max / (p.motor.gear * p.motor.k) > 2 * Robotarium.MAX_WHEEL_VELOCITY


def test_the_sensors_sit_where_the_constants_say(plant):
    m, d = plant.plant.model, plant.plant.data
    axle = d.site_xpos[m.site("robot_0/origin").id]
    imu = d.site_xpos[m.site("robot_0/imu").id] - axle
    assert imu[:2] == pytest.approx(Robotarium.IMU_ORIENTATION[:2], abs=1e-6)
    for j, (x, y, heading) in enumerate(Robotarium.DISTANCE_SENSORS_ORIENTATION.T):
        site = m.site(f"robot_0/tof_{j}").id
        assert (d.site_xpos[site] - axle)[:2] == pytest.approx([x, y], abs=1e-6)
        ray = d.site_xmat[site].reshape(3, 3)[:, 2]
        assert ray == pytest.approx([np.cos(heading), np.sin(heading), 0.0], abs=1e-6)
    assert m.opt.magnetic == pytest.approx([Robotarium.MAGNETOMETER_XY_AVG, 0.0, Robotarium.MAGNETOMETER_Z_AVG])


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="these platforms always have a display")
def test_show_figure_without_a_display_writes_a_recording(tmp_path, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    r = Robotarium(number_of_robots=1, initial_conditions=np.zeros((3, 1)), show_figure=True, out=tmp_path)
    r.get_poses()
    r.step()
    r.close()
    assert os.path.getsize(tmp_path / "robotarium.rrd") > 0
    assert (tmp_path / "trajectory.npz").is_file()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["robotarium"]["iterations"] == 1 and metrics["robotarium"]["counts"]["robot_contacts"] == 0
