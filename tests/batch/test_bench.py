"""`formation-mj bench`: the scenarios it builds, the raw floor it times, and the JSON it writes.

No timing assertions: speed is what the benchmark measures, not what a test checks.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from formation_mj.bench import main as bench_main
from formation_mj.bench import measure as bench
from formation_mj.control.geometry import slot_position
from formation_mj.runner import prepare
from formation_mj.scenario.schema import parse_scenario

ROW_KEYS = {"robot_type", "robots", "raw_s_per_sim_s", "full_s_per_sim_s", "overhead", "real_time_factor",
            "raw_us_per_robot_step"}
TIMING_KEYS = ROW_KEYS - {"robot_type", "robots"}


@pytest.mark.parametrize("robots", [2, 3, 5, 20, 100])
def test_grid_followers_chain_back_to_the_leader(robots: int) -> None:
    slots = bench.grid_slots(robots, 0.3)
    assert len(slots) == robots - 1
    for j, (lead, x, y) in enumerate(slots):
        assert 0 <= lead < j + 1  # an earlier robot: chains end at the leader, no cycles
        assert x < 0  # behind the leader, which drives along +x
        if lead > 0:  # a chained follower sits one spacing straight behind its own leader
            lx, ly = slots[lead - 1][1:]
            assert (lx - x, ly - y) == pytest.approx((0.3, 0.0))


@pytest.mark.parametrize("robot_type", ["diffdrive", "omni"])
def test_followers_start_in_their_slots(robot_type: str) -> None:
    sc = parse_scenario(bench.formation_scenario(robot_type, 7, duration=1.0))
    prep = prepare(sc)  # also checks that no two robots overlap and all start in the arena
    poses = {r.name: np.array(r.pose) for r in sc.robots}
    d = prep.params[0].lookahead
    assert d > 0
    for r in sc.robots[1:]:
        p = poses[r.name]
        lookahead_point = p[:2] + d * np.array([math.cos(p[2]), math.sin(p[2])])
        np.testing.assert_allclose(slot_position(poses[r.follows], r.l_d, r.psi_d), lookahead_point, atol=1e-12)


def test_rollout_floor_steps_the_same_physics_as_mj_step() -> None:
    prep = prepare(parse_scenario(bench.formation_scenario("diffdrive", 3, duration=1.0)))
    model = prep.model
    ctrl = np.full(model.nu, 2.0)  # volts: the robots drive, so the states move
    steps = 730  # not a multiple of the rollout chunk: the last chunk is partial
    _, by_step = bench.raw_step(model, ctrl, steps, chunk=10)
    _, by_rollout = bench.raw_rollout(model, ctrl, steps, chunk=200)
    assert by_step[0] == pytest.approx(steps * model.opt.timestep)  # state[0] is the time
    assert np.abs(by_step[1:4] - model.qpos0[:3]).max() > 1e-3  # the leader has moved
    np.testing.assert_allclose(by_rollout, by_step, atol=1e-9)
    # both continue from a given state: stepping 300 then 430 steps is stepping 730
    _, half = bench.raw_step(model, ctrl, 300, chunk=10)
    _, rest = bench.raw_rollout(model, ctrl, steps - 300, chunk=200, initial=half)
    np.testing.assert_allclose(rest, by_step, atol=1e-9)


def test_quick_bench_writes_the_documented_json(tmp_path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert bench_main(["--quick", "--json", str(out)]) == 0
    assert "overhead" in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert {"mujoco", "timestep_s", "control_period_s", "cpu", "cases", "variants", "batch"} <= set(result)
    assert result["timestep_s"] > 0 and result["control_period_s"] >= result["timestep_s"]
    assert result["cpu"]
    assert result["mujoco"] == mujoco.__version__

    cases = result["cases"]
    assert {r["robot_type"] for r in cases} == {"diffdrive", "omni"}
    assert len({(r["robot_type"], r["robots"]) for r in cases}) == len(cases)  # one row per (type, robots)
    assert result["variants"] and all("variant" in r for r in result["variants"])
    steps_per_s = 1.0 / result["timestep_s"]
    for row in [*cases, *result["variants"]]:
        assert set(row) >= ROW_KEYS
        assert row["robots"] >= 1
        for key in TIMING_KEYS:
            assert math.isfinite(row[key]) and row[key] > 0, (key, row)
        # the derived figures are what the docs define them to be
        assert row["overhead"] == pytest.approx(row["full_s_per_sim_s"] / row["raw_s_per_sim_s"])
        assert row["real_time_factor"] == pytest.approx(1.0 / row["full_s_per_sim_s"])
        assert row["raw_us_per_robot_step"] == pytest.approx(row["raw_s_per_sim_s"] / steps_per_s / row["robots"] * 1e6)

    worlds = result["worlds"]  # W worlds in one loop, and the thread scaling of one batch
    assert worlds and all(set(r) >= ROW_KEYS | {"worlds", "control_hz", "threads"} for r in worlds)
    assert {r["threads"] for r in worlds} == {1, 2} and max(r["worlds"] for r in worlds) > 1

    env = result["vector_env"]  # the rl extra is part of the test extra
    assert env["ratio"] == pytest.approx(env["env"] / env["simulation"])
    assert all(math.isfinite(env[k]) and env[k] > 0 for k in ("env", "simulation", "laws"))
    assert any(t["target"].startswith("vector env step") for t in result["targets"])

    batch = result["batch"]
    assert batch["runs"] >= 1
    for key in ("workers_1_runs_per_s", "workers_2_runs_per_s", "efficiency"):
        assert math.isfinite(batch[key]) and batch[key] > 0
    assert batch["efficiency"] == pytest.approx(batch["workers_2_runs_per_s"] / (2 * batch["workers_1_runs_per_s"]))
    assert 0.3 < batch["machine_efficiency"] < 1.5  # two processes side by side: 0.5 = one core, 1 = two
