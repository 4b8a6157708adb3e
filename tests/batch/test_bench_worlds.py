"""`formation-mj bench`'s worlds rows: the raw floor of W worlds steps the same physics as each
world alone, and the rows carry the documented fields (no timing assertions)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_mj.bench import measure as bench
from formation_mj.bench import worlds as bench_worlds
from formation_mj.runner import prepare


def test_rollout_of_worlds_steps_each_world_as_mj_step_does() -> None:
    scenarios = bench_worlds.world_scenarios("diffdrive", 3, 3, duration=1.0, control_period=0.01)
    models = [prepare(sc).model for sc in scenarios]
    ctrls = [np.full(m.nu, v) for m, v in zip(models, (1.0, 2.0, -1.5), strict=True)]
    starts = [bench.physics_state(m, bench._start(m, None)) for m in models]
    steps = 430
    wall, final = bench.rollout_worlds(models, ctrls, starts, steps, chunk=200)  # the last chunk is partial
    assert wall > 0
    for j, m in enumerate(models):
        _, alone = bench.raw_step(m, ctrls[j], steps, chunk=10, initial=starts[j])
        assert abs(alone[1] - starts[j][1]) > 1e-3  # it moved
        np.testing.assert_allclose(final[j], alone, atol=1e-9)


def test_worlds_rows_have_the_fields_of_cases() -> None:
    row = bench_worlds.measure_worlds("diffdrive", 2, control_hz=100, threads=1, duration=0.1, repeats=1, robots=2)
    assert (row["worlds"], row["control_hz"], row["threads"], row["robots"]) == (2, 100, 1, 2)
    for key in ("raw_s_per_sim_s", "full_s_per_sim_s", "overhead", "python_floor_s_per_sim_s",
                "raw_step_s_per_sim_s", "raw_rollout_s_per_sim_s", "loop_physics_s_per_sim_s"):
        assert math.isfinite(row[key]) and row[key] > 0, key
    assert row["raw_s_per_sim_s"] == min(row["raw_step_s_per_sim_s"], row["raw_rollout_s_per_sim_s"])
    assert row["overhead"] == pytest.approx(row["full_s_per_sim_s"] / row["raw_s_per_sim_s"])
    assert row["full_over_python_floor"] == pytest.approx(row["full_s_per_sim_s"] / row["python_floor_s_per_sim_s"])


def test_thread_target_uses_the_attainable_speed_up() -> None:
    one = {"robot_type": "diffdrive", "worlds": 16, "control_hz": 100, "threads": 1, "full_s_per_sim_s": 1.0,
           "loop_python_s_per_sim_s": 0.5, "overhead": 1.3, "full_over_python_floor": 1.1}
    two = {**one, "threads": 2, "full_s_per_sim_s": 0.8}
    [target] = [t for t in bench_worlds.worlds_targets([one, two], machine_efficiency=1.0) if "thread" in t[0]]
    bound = 1.0 / (0.5 + 0.25)  # Amdahl with p = 0.5: 1.33, below 2 x machine efficiency
    assert two["attainable_speedup"] == pytest.approx(bound)
    assert target[2] == pytest.approx(1.25 / bound) and target[3]  # measured / attainable, "at least"


def test_worlds_targets_can_fail() -> None:
    """A batch as slow as its raw floor x 2 and a thread that gains nothing miss their targets."""
    one = {"robot_type": "diffdrive", "worlds": 16, "control_hz": 100, "threads": 1, "full_s_per_sim_s": 1.0,
           "loop_python_s_per_sim_s": 0.5, "overhead": 2.0, "full_over_python_floor": 1.1}
    two = {**one, "threads": 2}  # the same time on two threads: speed-up 1
    targets = {name: (limit, value, at_least) for name, limit, value, at_least in
               bench_worlds.worlds_targets([one, two], machine_efficiency=1.0)}
    overhead = targets["overhead, 5 diff-drive robots x 16 worlds, 100 Hz"]
    assert overhead[1] > overhead[0]  # 2.0 > 1.10: missed
    [thread] = [v for k, v in targets.items() if "thread" in k]
    assert thread[2] and thread[1] < thread[0]  # 1 / 1.33 = 0.75 < 0.9: missed


def test_a_shipped_scenario_with_seeds_is_a_worlds_row() -> None:
    from formation_mj.resources import scenario_dir

    path = scenario_dir() / "seed002_task1_string_circle.toml"
    scenarios = bench_worlds.scenario_worlds(path, 3, duration=0.02)
    assert [sc.seed for sc in scenarios] == [0, 1, 2] and {sc.duration for sc in scenarios} == {0.02}
    row = bench_worlds.measure_scenario(path, 2, duration=0.02, repeats=1)
    assert (row["scenario"], row["worlds"], row["control_hz"], row["threads"]) == \
        ("seed002_task1_string_circle", 2, 1000, 1)
    assert row["overhead"] == pytest.approx(row["full_s_per_sim_s"] / row["raw_s_per_sim_s"]) and row["overhead"] > 0
    assert bench_worlds.format_worlds([row])[1].startswith("seed002_task1_string_cir")


def test_scenario_targets_can_fail() -> None:
    """The seed-002 batches are held to 1.5 x their raw floor: 2.0 misses, 1.4 meets it."""
    rows = [{"scenario": name, "robot_type": "diffdrive", "worlds": 16, "control_hz": 1000, "threads": 1,
             "overhead": value} for name, value in zip(bench_worlds.SCENARIOS, (2.0, 1.4), strict=True)]
    found = {name: (limit, value) for name, limit, value, _ in bench_worlds.worlds_targets(rows, 1.0)}
    missed, met = (found[f"overhead, {name} x 16 seeds"] for name in bench_worlds.SCENARIOS)
    assert missed[1] > missed[0] == 1.5 and met[1] <= met[0]
    assert found["overhead, 5 diff-drive robots x 16 worlds, 100 Hz"][1] is None  # a scenario row is not a formation row
