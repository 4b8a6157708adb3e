"""Drive layer and DC motor in the loop: delivered torque follows the motor line, respects its
limits, and equals the request at steady speed."""

import mujoco
import numpy as np
import pytest

from formation_mj.control.base import Command
from formation_mj.robots.drive import Drive
from formation_mj.runner import prepare
from formation_mj.scenario.schema import parse_scenario
from formation_mj.sim.mujoco_plant import MujocoPlant


def _plant(robot_type="diffdrive", preset="default"):
    sc = parse_scenario({
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "r", "type": robot_type, "preset": preset, "pose": [0, 0, 0], "controller": "kanayama"}],
    })
    prep = prepare(sc)
    return MujocoPlant(prep.model, prep.params), prep.params[0]


def test_delivered_torque_on_the_motor_line_and_within_limits():
    plant, p = _plant()
    drive = Drive(p, control_period=0.01)
    m = p.motor
    rng = np.random.default_rng(0)
    ix = plant.index[0]
    dofs = plant.model.jnt_dofadr[plant.model.actuator_trnid[ix.actuators, 0]]
    for _ in range(300):
        s = plant.states()[0]
        cmd = Command("velocity", np.array([rng.uniform(-3, 3), rng.uniform(-40, 40)]))  # far beyond the limits
        tau = drive.torques(cmd, s)
        volts = drive.voltages(tau, s.wheel_rates)
        plant.apply_voltages(0, volts)
        for _ in range(10):  # held over the control period
            w = plant.data.qvel[dofs].copy()  # the speed this step's motor force is computed at
            mujoco.mj_step(plant.model, plant.data)
            delivered = plant.delivered_torques(0)
            line = m.k_wheel / m.resistance * (volts - m.k_wheel * w)
            expected = np.clip(line, -m.torque_limit, m.torque_limit)
            assert delivered == pytest.approx(expected, rel=1e-6, abs=1e-9)
            assert np.all(delivered <= m.k_wheel / m.resistance * (m.v_max - m.k_wheel * w) + 1e-9)
            assert np.all(np.abs(delivered) <= m.torque_limit + 1e-12)


@pytest.mark.parametrize("robot_type", ["diffdrive", "omni"])
def test_delivered_equals_request_at_constant_speed(robot_type):
    plant, p = _plant(robot_type)
    drive = Drive(p, control_period=0.01)
    cmd = Command("velocity", np.array([0.3, 0.2]))
    for _ in range(400):  # 4 s: reach steady speed
        s = plant.states()[0]
        tau = drive.torques(cmd, s)
        plant.apply_voltages(0, drive.voltages(tau, s.wheel_rates))
        plant.advance(0.01)
    s = plant.states()[0]
    assert s.u == pytest.approx(0.3, rel=1e-3) and s.omega == pytest.approx(0.2, rel=1e-3)
    assert not drive.saturated
    delivered = plant.delivered_torques(0)
    assert delivered == pytest.approx(tau, rel=0.02, abs=1e-3 * np.max(np.abs(tau)))
