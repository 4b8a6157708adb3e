"""The plants of a batch read and checked as one set (`MujocoWorlds`): each world's rows, stop
reasons and contacts are those of its plant alone, whatever the other worlds hold."""

import mujoco
import numpy as np
import pytest

from formation_mj.runner import prepare
from formation_mj.scenario.schema import parse_scenario
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.mujoco_worlds import MujocoWorlds


def _plant(omni: bool, x0: float = 0.0) -> MujocoPlant:
    """A diff-drive leader and a follower (an omni robot: four wheels, so the set pads the
    diff-drive worlds' wheel columns), and a post."""
    sc = parse_scenario({
        "arena": {"half_size_m": [3.0, 3.0]},
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "a", "type": "diffdrive", "pose": [x0, 0.0, 0.3], "controller": "kanayama",
                    "velocity": [0.1, 0.2]},
                   {"name": "b", "type": "omni" if omni else "diffdrive", "pose": [-1.0, 0.5, -2.0],
                    "controller": "l_psi_fl", "follows": "a", "l_d": 1.0, "psi_d": 3.0}],
        "obstacles": [{"name": "post", "shape": "cylinder", "pos": [1.5, 0.0], "radius": 0.1, "height": 0.3}],
    })
    prep = prepare(sc)
    plant = MujocoPlant(prep.model, prep.params)
    plant.set_velocities([r.velocity for r in sc.robots])
    return plant


def _worlds() -> tuple[list[MujocoPlant], MujocoWorlds]:
    plants = [_plant(False), _plant(True, 0.2), _plant(False, -0.3)]
    for p in plants:
        mujoco.mj_step(p.model, p.data, nstep=30)
    return plants, MujocoWorlds(plants)


def _move(plant: MujocoPlant, robot: int, x: float, y: float) -> None:
    q = plant.index[robot].qpos
    plant.data.qpos[q:q + 2] = (x, y)
    mujoco.mj_forward(plant.model, plant.data)


def test_each_world_reads_as_its_plant_alone():
    plants, worlds = _worlds()
    rows, rates, steer = worlds.state_arrays()
    angles, torques = worlds.wheel_angles(), worlds.delivered_torques()
    assert rows.shape == (6, 6) and rates.shape == (6, 4)
    for j, p in enumerate(plants):
        mine = slice(2 * j, 2 * j + 2)
        alone = p.state_arrays()
        wheels = alone[1].shape[1]
        assert np.array_equal(rows[mine], alone[0]) and np.array_equal(steer[mine], alone[2])
        assert np.array_equal(rates[mine, :wheels], alone[1], equal_nan=True) and np.isnan(rates[mine, wheels:]).all()
        assert np.array_equal(worlds.pos3[mine], p.pos3) and np.array_equal(worlds.quat[mine], p.quat)
        assert np.array_equal(angles[mine, :wheels], p.reads.wheel_angles(), equal_nan=True)
        assert np.array_equal(torques[mine, :wheels], p.all_delivered_torques(), equal_nan=True)
    assert not np.isnan(rates[2:4]).all() and np.isnan(rates[0:2, 2:]).all()  # world 1 has the omni robot


def test_a_read_is_the_plants_as_they_were_when_read():
    plants, worlds = _worlds()
    before = worlds.state_arrays()[0]
    mujoco.mj_step(plants[1].model, plants[1].data, nstep=20)
    assert np.array_equal(worlds.state_arrays()[0], before)  # not read yet: the batch's last read
    worlds.read()
    now = worlds.state_arrays()[0]
    assert np.array_equal(now[2:4], plants[1].state_arrays()[0]) and not np.array_equal(now[2:4], before[2:4])
    assert np.array_equal(now[[0, 1, 4, 5]], before[[0, 1, 4, 5]])


@pytest.mark.parametrize("fault", ["nan", "warning", "tipped", "arena"])
def test_problems_name_the_world_and_the_reason(fault):
    plants, worlds = _worlds()
    arena = np.array([[3.0, 3.0]] * 6)  # per row
    assert worlds.problems(arena) == [None, None, None]
    d = plants[1].data
    if fault == "nan":
        d.qvel[0], expected = np.nan, "NaN or Inf"
    elif fault == "warning":
        d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1
        expected = "MuJoCo warning mjWARN_BADQACC"
    elif fault == "tipped":
        q = plants[1].index[1].qpos
        d.qpos[q + 3:q + 7] = (np.cos(0.5), np.sin(0.5), 0.0, 0.0)  # rolled by 57 deg
        mujoco.mj_forward(plants[1].model, d)
        expected = "robot 'b' tipped over"
    else:
        _move(plants[1], 0, 0.0, 2.9)
        worlds.read()
        assert worlds.problems(arena) == [None, None, None]
        arena[2:4, 1], expected = 2.5, "robot 'a' left the arena"  # only world 1's arena is that small
    worlds.read()
    found = worlds.problems(arena)
    assert found[0] is None and found[2] is None and expected in found[1]
    assert found[1] == plants[1].problem(tuple(arena[2]))


def test_contacts_are_each_worlds_own():
    plants, worlds = _worlds()
    assert [len(c) for c in worlds.chassis_contacts()] == [0, 0, 0]
    _move(plants[2], 1, plants[2].state_arrays()[0][0, 0] + 0.08, plants[2].state_arrays()[0][0, 1])
    _move(plants[1], 1, 1.5, 0.3)  # the omni chassis against the post
    found = worlds.chassis_contacts()
    assert len(found[0]) == 0
    assert found[1][:, :2].tolist() == [[1, 2]] and found[2][:, :2].tolist() == [[0, 1]]
    for j in (1, 2):
        assert np.array_equal(found[j], plants[j].chassis_contacts())
