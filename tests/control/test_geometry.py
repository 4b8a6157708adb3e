"""l-psi geometry against hand-computed values (issue: seed 002 task 3 poses)."""

import numpy as np
import pytest

from formation_mj.control.geometry import l_psi, leader_frame_offset, slot_position, wrap

LEADER = np.array([0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("follower", "d", "l", "psi"),
    [
        ((0.0, 0.4, 0.0), 0.05, 0.4031, 1.4464),
        ((0.0, -0.3, 0.0), 0.05, 0.3041, -1.4056),
        ((0.0, 0.4, 0.0), 0.0, 0.4, np.pi / 2),
        ((0.0, -0.3, 0.0), 0.0, 0.3, -np.pi / 2),
    ],
)
def test_seed002_task3_l_psi(follower, d, l, psi):
    lp = l_psi(LEADER, np.array(follower), d)
    assert lp.l == pytest.approx(l, abs=5e-5)
    assert lp.psi == pytest.approx(psi, abs=5e-5)


def test_psi_pi_is_straight_behind():
    lp = l_psi(np.array([1.0, 2.0, 0.7]), np.array([1.0 - np.cos(0.7), 2.0 - np.sin(0.7), 0.7]), 0.0)
    assert abs(wrap(lp.psi - np.pi)) < 1e-12
    assert lp.l == pytest.approx(1.0)


def test_slot_and_offset_agree_with_l_psi():
    leader = np.array([0.3, -0.2, 1.1])
    slot = slot_position(leader, 0.5, 2.0)
    follower = np.array([slot[0] - 0.05 * np.cos(0.4), slot[1] - 0.05 * np.sin(0.4), 0.4])
    lp = l_psi(leader, follower, 0.05)
    assert lp.l == pytest.approx(0.5) and lp.psi == pytest.approx(2.0)
    assert leader_frame_offset(leader, follower, 0.05) == pytest.approx([0.5 * np.cos(2.0), 0.5 * np.sin(2.0)])
