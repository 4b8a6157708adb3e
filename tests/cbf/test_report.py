"""The filter's report: the deadlock rule (speed below 1 cm/s with the goal farther than 5 cm for
over 1 s; the whole spell counts, shorter ones do not)."""

from __future__ import annotations

import numpy as np

from formation_mj.cbf.report import deadlocks


def test_a_spell_counts_only_beyond_one_second_and_whole() -> None:
    period = 0.01
    speed = np.full(600, 0.2)
    speed[100:150] = 0.0  # 0.5 s stopped: too short
    speed[300:451] = 0.005  # 1.51 s stopped: counts
    error = np.full(600, 0.3)
    total, first = deadlocks(speed, error, period)
    assert np.isclose(total, 1.51) and np.isclose(first, 3.0)


def test_a_robot_at_its_goal_or_moving_is_not_deadlocked() -> None:
    period = 0.01
    stopped = np.zeros(500)
    assert deadlocks(stopped, np.full(500, 0.04), period) == (0.0, None)  # within 5 cm: arrived
    assert deadlocks(np.full(500, 0.02), np.full(500, 1.0), period) == (0.0, None)  # 2 cm/s: moving
    assert deadlocks(stopped, np.full(500, np.nan), period) == (0.0, None)  # no goal
    assert deadlocks(stopped, np.full(500, 1.0), period) == (5.0, 0.0)  # stuck the whole run
