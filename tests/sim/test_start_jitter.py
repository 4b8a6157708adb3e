"""`[start_jitter]`: off is bit-identical, on is reproducible per seed, overlapping draws are redrawn."""

from pathlib import Path

import numpy as np
import pytest

from formation_mj.runner import run
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import load_scenario, parse_scenario
from formation_mj.sim.start import jittered_poses

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TRIANGLE = (SCENARIOS / "triangle_line.toml").read_text()


def _triangle(extra: str = "", seed: int = 0):
    import tomllib

    data = tomllib.loads(TRIANGLE + extra)
    data["seed"] = seed
    return parse_scenario(data, name="triangle_line", source="triangle_line.toml")


def test_no_table_and_zero_jitter_are_bit_identical_to_the_printed_start():
    base = run(load_scenario(SCENARIOS / "triangle_line.toml"), duration=0.5).trajectory
    zero = run(_triangle("\n[start_jitter]\nposition_m = 0.0\nheading_deg = 0.0\n"), duration=0.5).trajectory
    for key in ("pose", "command", "torque_delivered"):
        assert np.array_equal(base[key], zero[key], equal_nan=True), key


def test_jitter_is_reproducible_per_seed_and_differs_between_seeds():
    extra = '\n[start_jitter]\nposition_m = 0.01\nheading_deg = 3.0\nrobots = "followers"\n'
    a = run(_triangle(extra, seed=3), duration=0.2, plant="nominal").trajectory["pose"]
    b = run(_triangle(extra, seed=3), duration=0.2, plant="nominal").trajectory["pose"]
    c = run(_triangle(extra, seed=4), duration=0.2, plant="nominal").trajectory["pose"]
    assert np.array_equal(a, b)
    assert not np.array_equal(a[0], c[0])
    printed = np.array([r.pose for r in _triangle().robots])
    offset = a[0] - printed
    assert np.all(offset[0] == 0.0)  # the leader is not selected
    assert np.all(np.abs(offset[1:, :2]) <= 0.01) and np.all(np.abs(offset[1:, 2]) <= np.radians(3.0) + 1e-12)
    assert np.all(np.abs(offset[1:]) > 0)


def test_the_jitter_stream_leaves_the_other_options_alone():
    """Sensor noise draws the same numbers with and without start jitter: same leader commands
    while the leader starts at its printed pose (the noise acts from the first step)."""
    noise = "\n[sensors]\nposition_noise_m = 0.002\n"
    jit = '\n[start_jitter]\nposition_m = 0.01\nrobots = "f2"\n'
    a = run(_triangle(noise), duration=0.05, plant="nominal").trajectory
    b = run(_triangle(noise + jit), duration=0.05, plant="nominal").trajectory
    assert np.array_equal(a["command"][:, 0], b["command"][:, 0], equal_nan=True)
    assert not np.array_equal(a["pose"][0, 2], b["pose"][0, 2])


def test_overlapping_draws_are_redrawn_and_give_up_with_a_clear_error():
    sc = _triangle('\n[start_jitter]\nposition_m = 0.06\nattempts = 1000\n', seed=1)
    radii = [0.045] * 3
    poses = jittered_poses(sc, radii)
    centres = np.array(poses)[:, :2]
    for i in range(3):
        for j in range(i):
            assert np.hypot(*(centres[i] - centres[j])) >= 0.09
    crowded = _triangle('\n[start_jitter]\nposition_m = 0.01\nattempts = 3\n', seed=1)
    with pytest.raises(ScenarioError, match="no start without overlap in 3 draws") as exc:
        jittered_poses(crowded, [0.5] * 3)  # discs of 0.5 m cannot sit a few cm apart
    assert exc.value.key == "start_jitter.position_m"


@pytest.mark.parametrize(("table", "key"), [
    ("position_m = -0.1", "start_jitter.position_m"),
    ('distribution = "cauchy"', "start_jitter.distribution"),
    ("heading_rad = 0.1\nheading_deg = 2", "start_jitter.heading_deg"),
    ('robots = "nobody"', "start_jitter.robots"),
    ("spread = 1", "start_jitter"),
])
def test_bad_jitter_tables_name_their_key(table, key):
    with pytest.raises(ScenarioError) as exc:
        _triangle(f"\n[start_jitter]\n{table}\n")
    assert exc.value.key.startswith(key)


def test_the_mujoco_scene_is_composed_at_the_jittered_start():
    extra = '\n[start_jitter]\nposition_m = 0.01\nheading_deg = 3.0\ndistribution = "normal"\n'
    nominal = run(_triangle(extra, seed=5), duration=0.02, plant="nominal").trajectory["pose"][0]
    physics = run(_triangle(extra, seed=5), duration=0.02, plant="mujoco").trajectory["pose"][0]
    assert np.allclose(nominal, physics, atol=2e-3)
    assert not np.allclose(nominal, [r.pose for r in _triangle().robots], atol=1e-4)


def test_the_start_check_measures_from_a_box_obstacles_own_sides():
    """A robot 10 cm beside the middle of a 3 m wall starts; the circle around the wall (1.5 m)
    would refuse it. A robot across the wall is refused, naming it."""
    from formation_mj.sim.start import start_problem

    wall = '\n[[obstacles]]\nname = "wall"\nshape = "box"\npos = [0.0, -0.4]\nhalf_size = [1.5, 0.01]\n'
    scenario = _triangle(wall)
    poses = [r.pose for r in scenario.robots]
    assert start_problem(scenario, poses, [0.05] * len(poses)) is None
    across = [(0.0, -0.4, 0.0), *poses[1:]]
    assert start_problem(scenario, across, [0.05] * len(poses)) == (0, "robot 'leader' starts inside obstacle 'wall'")
