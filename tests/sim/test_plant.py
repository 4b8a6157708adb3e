"""The MuJoCo plant's one-gather state read, contact counts and stop checks."""

import mujoco
import numpy as np
import pytest

from formation_mj.runner import prepare
from formation_mj.scenario.schema import parse_scenario
from formation_mj.sim.mujoco_plant import MujocoPlant


def _plant() -> MujocoPlant:
    """Two diff-drive robots, an omni robot (four wheels: the wheel tables are padded) and a post."""
    sc = parse_scenario({
        "arena": {"half_size_m": [3.0, 3.0]},
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "a", "type": "diffdrive", "pose": [0.0, 0.0, 0.3], "controller": "kanayama",
                    "velocity": [0.1, 0.2]},
                   {"name": "b", "type": "omni", "pose": [-1.0, 0.5, -2.0], "controller": "l_psi_fl", "follows": "a",
                    "l_d": 1.0, "psi_d": 3.0},
                   {"name": "c", "type": "diffdrive", "pose": [-0.5, -0.5, 0.0], "controller": "l_psi_fl", "follows": "a",
                    "l_d": 0.5, "psi_d": 3.0}],
        "obstacles": [{"name": "post", "shape": "cylinder", "pos": [1.5, 0.0], "radius": 0.1, "height": 0.3}],
    })
    prep = prepare(sc)
    plant = MujocoPlant(prep.model, prep.params)
    plant.set_velocities([r.velocity for r in sc.robots])
    return plant


def _move(plant: MujocoPlant, robot: int, x: float, y: float) -> None:
    q = plant.index[robot].qpos
    plant.data.qpos[q:q + 2] = (x, y)
    mujoco.mj_forward(plant.model, plant.data)


def test_state_arrays_are_the_robots_sensors():
    plant = _plant()
    mujoco.mj_step(plant.model, plant.data, nstep=50)
    rows, rates, steer = plant.state_arrays()
    sd = plant.data.sensordata
    for i, ix in enumerate(plant.index):
        w, x, y, z = sd[ix.quat]
        assert rows[i, :2] == pytest.approx(sd[ix.pos][:2])
        assert rows[i, 2] == pytest.approx(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        assert rows[i, 3:] == pytest.approx([sd[ix.vel][0], sd[ix.vel][1], sd[ix.gyro][2]])
        n = len(ix.actuators)
        assert rates[i, :n] == pytest.approx(sd[ix.wheel_vel])
        assert np.isnan(rates[i, n:]).all()
        assert np.allclose(plant.pos3[i], sd[ix.pos]) and np.allclose(plant.quat[i], sd[ix.quat])
    assert 0.3 < rows[0, 2] < 0.3 + 0.2 * 0.05  # the heading it started with, turning (and slowing)
    assert rows[1, 2] == pytest.approx(-2.0, abs=1e-3)
    assert rates.shape == (3, 4) and np.all(steer == 0.0)
    torques = plant.all_delivered_torques()
    assert torques[0, :2] == pytest.approx(plant.delivered_torques(0)) and np.isnan(torques[0, 2:]).all()


def test_chassis_contacts_are_the_touching_pairs_with_their_depth():
    plant = _plant()  # bodies: robots a, b, c (0, 1, 2), then the post (3)
    assert plant.chassis_contacts().shape == (0, 3)
    _move(plant, 2, 0.08, 0.0)  # chassis of r = 0.05 m, 80 mm apart: 20 mm deep
    touching = plant.chassis_contacts()
    assert touching[:, :2].tolist() == [[0, 2]] and touching[0, 2] == pytest.approx(0.02, abs=1e-3)
    _move(plant, 2, -0.5, -0.5)
    _move(plant, 1, 1.5, 0.3)  # the omni chassis (r = 0.25 m) against the post (r = 0.1 m): 50 mm deep
    touching = plant.chassis_contacts()
    assert touching[:, :2].tolist() == [[1, 3]] and touching[0, 2] == pytest.approx(0.05, abs=1e-3)


@pytest.mark.parametrize("fault", ["nan", "warning", "tipped", "arena"])
def test_problem_names_why_the_run_must_stop(fault):
    plant = _plant()
    assert plant.problem((3.0, 3.0)) is None
    d = plant.data
    if fault == "nan":
        d.qvel[0] = np.nan
        expected = "NaN or Inf"
    elif fault == "warning":
        d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1
        expected = "MuJoCo warning mjWARN_BADQACC"
    elif fault == "tipped":
        q = plant.index[1].qpos
        d.qpos[q + 3:q + 7] = (np.cos(0.5), np.sin(0.5), 0.0, 0.0)  # rolled by 57 deg
        mujoco.mj_forward(plant.model, d)
        expected = "robot 'b' tipped over"
    else:
        _move(plant, 0, 0.0, 2.9)
        expected = None
        assert plant.problem((3.0, 3.0)) is None
        assert "robot 'a' left the arena" in plant.problem((3.0, 2.5))
        return
    assert expected in plant.problem((3.0, 3.0))
