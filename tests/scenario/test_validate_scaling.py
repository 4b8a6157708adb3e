"""Validation time is linear in the robot count; the robot-count limit is checked before composing."""

from __future__ import annotations

import time

import pytest

from formation_mj import budget
from formation_mj.prepare import _check_start, build_robots, prepare
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import parse_scenario


def chain(n: int) -> dict:
    """n robots on a grid, each following the previous one (the deepest follower graph)."""
    side = int(n**0.5) + 1
    robots = [{"name": "r0", "type": "diffdrive", "preset": "seed004", "pose": [0.0, 0.0, 0.0], "controller": "kanayama"}]
    for i in range(1, n):
        robots.append({"name": f"r{i}", "type": "diffdrive", "preset": "seed004",
                       "pose": [(i % side) * 0.3, (i // side) * 0.3, 0.0], "follows": f"r{i - 1}", "l_d": 0.3,
                       "psi_d": 3.1, "controller": "l_psi_fl"})
    half = side * 0.3 + 2.0
    return {"duration_s": 1.0, "arena": {"half_size_m": [half, half]},
            "reference": {"type": "line", "start": [0.0, 0.0], "heading": 0.0, "speed": 0.1}, "robots": robots}


def _best_of(fn, repeats: int = 3) -> float:
    """Best CPU time of this process over `repeats` calls: other load on the machine stretches the
    wall clock (the ratio would measure the neighbours), not the work done here."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def test_parsing_and_start_checks_are_linear_in_robots(diffdrive_params):
    """The checks formation-mj owns (names, followers, cycles, gains, start overlaps): t(800) / t(400) < 2.5."""
    from dataclasses import replace

    def work(n: int):
        sc = parse_scenario(chain(n))
        _check_start(sc, [replace(diffdrive_params, body_radius=0.05)] * n)

    t4, t8 = _best_of(lambda: work(400)), _best_of(lambda: work(800))
    assert t8 / t4 < 2.5, (t4, t8)


def test_start_overlap_found_by_the_grid(diffdrive_params):
    data = chain(50)
    data["robots"][37]["pose"] = [data["robots"][12]["pose"][0] + 0.05, data["robots"][12]["pose"][1], 0.0]
    sc = parse_scenario(data)
    with pytest.raises(ScenarioError, match="'r37' starts inside robot 'r12'"):
        _check_start(sc, [diffdrive_params] * 50)


def test_follower_cycle_found_in_a_long_chain():
    data = chain(300)
    data["robots"][0] = {**data["robots"][1], "name": "r0", "follows": "r299"}
    data["robots"].append({**data["robots"][1], "name": "lead", "pose": [-1.5, -1.5, 0.0], "controller": "kanayama"})
    del data["robots"][-1]["follows"], data["robots"][-1]["l_d"], data["robots"][-1]["psi_d"]
    with pytest.raises(ScenarioError, match="cycle"):
        parse_scenario(data)


def test_robot_limit():
    budget.check_robot_count(budget.MAX_ROBOTS)
    with pytest.raises(ScenarioError, match=f"the limit is {budget.MAX_ROBOTS} robots"):
        budget.check_robot_count(budget.MAX_ROBOTS + 1)


def test_budget_passes_and_fails_at_its_limits():
    budget.check_run(20.0, 1e-3, 1e-2, 3, rerun=True)  # a shipped scenario's size
    with pytest.raises(ScenarioError, match="robot-steps; the limit"):
        budget.check_run(1e12, 1e-3, 1e-2, 3)
    with pytest.raises(ScenarioError, match="robot-steps"):
        budget.check_run(1e308, 1e-3, 1e-2, 3)
    with pytest.raises(ScenarioError, match="recorded arrays"):
        budget.check_run(1e6, 1e-2, 1e-2, 100)
    with pytest.raises(ScenarioError, match="rerun recording"):
        budget.check_run(1900.0, 1e-2, 1e-2, 100, rerun=True)
    budget.check_run(1900.0, 1e-2, 1e-2, 100, rerun=False)
    budget.check_batch([(20.0, 1e-3, 3)] * 100)
    with pytest.raises(ScenarioError, match="per batch"):
        budget.check_batch([(1e6, 1e-3, 10)] * 20)


@pytest.mark.slow
def test_validate_time_grows_no_faster_than_n_to_the_1_5():
    """The whole validate (compose and compile included) of 1,000 robots in under 20 s of CPU (about
    6 s on a 2-core VM; composing each robot through PyMJCF took 60 s), and t(800) / t(400) < 3.2:
    robots are attached in groups, N^1.5 gives 2.8, attaching one by one (N^2) would give 4."""

    def validate(n: int):
        sc = parse_scenario(chain(n))
        build_robots(sc, prepare(sc).params)

    t4 = _best_of(lambda: validate(400), 1)
    t8 = _best_of(lambda: validate(800), 1)
    t10 = _best_of(lambda: validate(1000), 1)
    assert t8 / t4 < 3.2, (t4, t8)
    assert t10 < 20.0, t10
