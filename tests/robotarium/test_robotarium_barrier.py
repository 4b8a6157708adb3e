"""The helpers a Robotarium user calls work on what the facade returns: a unicycle barrier certificate
and a position controller written here keep ten robots crossing an ellipse apart on MuJoCo physics
(no too-close step, no contact); without the certificate the same crossing is counted too close."""

from __future__ import annotations

import numpy as np
import pytest
from barrier_script import GOALS, LOOKAHEAD, TOP, N, initial, run
from rps_style import ahead, position_controller, si_to_uni

from formation_mj.robotarium import Robotarium

STEPS = 900


@pytest.mark.slow
def test_a_barrier_certificate_keeps_ten_crossing_robots_apart_on_physics(tmp_path):
    r = Robotarium(number_of_robots=N, initial_conditions=initial(), out=tmp_path)
    points = run(r, STEPS)
    r.close()
    assert r.errors == {}  # no too-close step, no contact, no wheel beyond its limit, inside the boundaries
    start = np.linalg.norm(ahead(initial(), LOOKAHEAD) - GOALS, axis=0)
    assert (np.linalg.norm(points - GOALS, axis=0) < 0.35 * start).all()  # each robot crossed most of the way
    with np.load(tmp_path / "trajectory.npz") as f:
        assert f["robot_contacts"].max() == 0


def test_without_the_certificate_the_crossing_is_too_close(tmp_path):
    r = Robotarium(number_of_robots=N, initial_conditions=initial(), out=tmp_path, plant="nominal")
    for _ in range(400):
        x = r.get_poses()
        dxi = position_controller(ahead(x, LOOKAHEAD), GOALS, gain=1.0, top=TOP)
        r.set_velocities(np.arange(N), si_to_uni(dxi, x, LOOKAHEAD))
        r.step()
    assert r.errors["robots_too_close"] > 0
    assert r.errors["robot_contacts"] > 0
