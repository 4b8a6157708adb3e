"""A leader and three followers under a distance-based Laplacian formation law, 900 steps on MuJoCo
physics: the followers end within 3 cm of their spacing, and the original's counts equal those the
test makes from the recorded poses and commands."""

from __future__ import annotations

import numpy as np
import pytest
from lf_script import INITIAL, STEPS, N, run, spacing_errors

from formation_mj.robotarium import Robotarium


def counts_from_records(poses: np.ndarray, commands: np.ndarray, robot_contacts: np.ndarray,
                        obstacle_contacts: np.ndarray) -> dict[str, int]:
    """The original's checks, counted here from (K, N, 3) poses and (K, 2, N) commands."""
    x, y, th = poses[..., 0], poses[..., 1], poses[..., 2]
    outside = (x < -1.6) | (x > 1.6) | (y < -1.0) | (y > 1.0)
    cx, cy = x + 0.025 * np.cos(th), y + 0.025 * np.sin(th)
    close = 0
    for i in range(N - 1):
        for j in range(i + 1, N):
            close += int(np.count_nonzero(np.hypot(cx[:, i] - cx[:, j], cy[:, i] - cy[:, j]) <= 0.135))
    v, w = commands[:, 0], commands[:, 1]
    wheels = np.stack([(2 * v - 0.11 * w) / 0.032, (2 * v + 0.11 * w) / 0.032])
    found = {"robots_outside_boundaries": int(outside.any(axis=1).sum()), "robots_too_close": close,
             "exceeded_actuator_limits": int((np.abs(wheels) > 12.5).any(axis=(0, 2)).sum()),
             "robot_contacts": int((robot_contacts > 0).sum()), "obstacle_contacts": int((obstacle_contacts > 0).sum())}
    return {k: n for k, n in found.items() if n}


@pytest.mark.slow
def test_followers_hold_their_spacing_and_the_counts_match_the_records(tmp_path, capsys):
    r = Robotarium(number_of_robots=N, initial_conditions=INITIAL.copy(), out=tmp_path)
    points = run(r)
    r.debug()
    assert spacing_errors(points).max() < 0.03
    with np.load(tmp_path / "trajectory.npz") as f, np.load(tmp_path / "robotarium.npz") as g:
        traj, own = dict(f), dict(g)
    poses = traj["pose"][:STEPS]
    np.testing.assert_array_equal(poses.transpose(0, 2, 1)[:, :2], own["poses"][:, :2])  # what get_poses returned
    counted = counts_from_records(poses, own["commands"], traj["robot_contacts"][:STEPS],
                                  traj["obstacle_contacts"][:STEPS])
    assert r.errors == counted
    # the script provokes each of the original's counts; none of them is zero
    assert {"robots_outside_boundaries", "robots_too_close", "exceeded_actuator_limits"} <= set(counted)
    out = capsys.readouterr().out
    assert f"Simulation had {counted['robots_too_close']} time steps where robots were too close" in out


def test_the_counts_of_the_test_fail_on_other_records():
    poses = np.zeros((2, N, 3))
    poses[:, :, 0] = [0.0, 0.5, 1.0, 1.7]
    commands = np.zeros((2, 2, N))
    commands[1, 0, 0] = 0.25
    found = counts_from_records(poses, commands, np.zeros(2), np.array([0, 1]))
    assert found == {"robots_outside_boundaries": 2, "exceeded_actuator_limits": 1, "obstacle_contacts": 1}
