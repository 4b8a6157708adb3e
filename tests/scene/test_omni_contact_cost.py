"""What the fast omni robot costs the solver: contacts per robot, the scene's impratio, Newton iterations.

Deterministic counts, not timings (docs/performance.md, "The physics itself ..."; the timings come
from tools/measure_cost.py). Each fast omni robot touches the floor through its four
wheel-capsule pairs only: 2 contacts per capsule, 3 constraint rows each, nothing from the chassis.
Its file states arena_impratio = 1, which the arena uses when no other robot needs more; at the
old impratio 10 the same closed-loop formation takes 3-6 Newton iterations per step instead of ~1.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from formation_mj.bench.measure import formation_scenario, physics_state, recorded_controls
from formation_mj.runner import run
from formation_mj.scenario.schema import RobotSpec, parse_scenario
from formation_mj.scene.builder import compile_scene, compose


def _robot(name: str, robot_type: str, x: float, fidelity: str = "fast") -> RobotSpec:
    return RobotSpec(name=name, robot_type=robot_type, preset="default", pose=(x, 0.0, 0.0), controller="none",
                     fidelity=fidelity)


@pytest.mark.parametrize(("robots", "impratio"), [
    ([("omni", "fast"), ("omni", "fast")], 1.0),
    ([("omni", "fast"), ("diffdrive", "fast")], 10.0),
    ([("omni", "fast"), ("omni", "rollers")], 10.0),
    ([("diffdrive", "fast")], 10.0),
])
def test_scene_impratio_is_the_largest_need_of_its_robots(robots, impratio):
    model = compile_scene(compose([_robot(f"r{i}", t, 1.0 * i, f) for i, (t, f) in enumerate(robots)]))
    assert model.opt.impratio == impratio


def test_omni_robots_touch_the_floor_through_their_wheel_pairs_only():
    n = 3
    model = compile_scene(compose([_robot(f"r{i}", "omni", 1.0 * i) for i in range(n)]))
    data = mujoco.MjData(model)
    data.ctrl[:] = np.tile([0.3, -2.2, -0.3, 2.2], n)  # forward plus a little sideways
    pairs = {(int(a), int(b)) for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)}
    assert len(pairs) == 4 * n
    mujoco.mj_step(model, data, nstep=20)  # from exactly touching (dist 0: inactive) to settled
    for _ in range(300):
        mujoco.mj_step(model, data)
        assert data.ncon == 8 * n  # capsule-plane: 2 contacts per wheel
        assert {(int(c.geom1), int(c.geom2)) for c in data.contact[: data.ncon]} == pairs
        assert data.nefc == 3 * data.ncon  # condim 3, elliptic
        assert data.nisland == n


def _closed_loop_iterations(robots: int, duration: float, impratio: float | None) -> float:
    """Newton iterations per robot-step of the bench formation, replaying its recorded voltages."""
    scenario = formation_scenario("omni", robots, duration=duration)
    start = []

    def on_start(plant):
        if impratio is not None:
            plant.model.opt.impratio = impratio
        start.append(physics_state(plant.model, plant.data))

    res = run(parse_scenario(scenario, name=scenario["name"]), on_start=on_start)
    assert res.ok, res.reason
    model, data = res.model, mujoco.MjData(res.model)
    mujoco.mj_setState(model, data, start[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    chunk = round(scenario["control_period_s"] / model.opt.timestep)
    total = 0
    rows = recorded_controls(res)
    for row in rows:
        data.ctrl[:] = row
        for _ in range(chunk):
            mujoco.mj_step(model, data)
            total += int(data.solver_niter[: data.nisland].sum())
    return total / (len(rows) * chunk * robots)


def test_omni_formation_needs_about_one_newton_iteration_per_step():
    built = _closed_loop_iterations(3, 2.0, None)
    assert built <= 1.5
    # the same run at the old impratio: the test can tell the difference
    assert _closed_loop_iterations(3, 2.0, 10.0) >= 2.5
