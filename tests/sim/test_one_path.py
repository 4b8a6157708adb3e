"""One control-step path: `StepLaws` adapts a law that writes only `step` to the array interface,
and a law that writes only its array form gets `step` as a block of one."""

import numpy as np
from conftest import make_diffdrive

from formation_mj.control.base import BatchObservation, Command, Controller, FormationSlot, Observation, RobotState, StepLaws
from formation_mj.control.laws.l_psi_fl import LPsiFL


def test_step_of_an_array_form_law_is_its_row_of_the_block():
    rng = np.random.default_rng(3)
    laws = [LPsiFL(make_diffdrive(f"f{j}", d=0.1 + 0.05 * j), {"alpha1": 1.0 + j}, control_period=0.01) for j in range(3)]
    own, lead = rng.normal(size=(3, 8)), rng.normal(size=(3, 8))
    slots = np.column_stack([rng.uniform(0.5, 1.5, 3), rng.uniform(-3, 3, 3), np.zeros(3), np.zeros(3)])
    block = type(laws[0]).stack(laws).step_rows(BatchObservation(0.0, own, lead, slots))
    for j, law in enumerate(laws):
        obs = Observation(0.0, RobotState(*own[j]), FormationSlot("l", *slots[j, :2]), leader=RobotState(*lead[j]))
        cmd = law.step(obs)
        assert cmd.kind == "velocity" and np.array_equal(cmd.values, block[j])  # bit for bit
        assert law.diagnostics()["l"] > 0.0


class _Observer(Controller):
    name = "test_observer"

    def __init__(self, params, gains=None, *, control_period):
        super().__init__(params, gains, control_period=control_period)
        self.told: list[Command] = []
        self.sent: Command | None = None

    def step(self, obs):
        self.sent = Command("velocity", np.array([obs.own.x, 0.0]))
        return self.sent

    def applied(self, command):
        self.told.append(command)


def test_step_laws_stack_commands_in_robot_order_and_pass_back_the_applied_ones():
    laws = [_Observer(make_diffdrive(f"r{j}"), control_period=0.01) for j in range(2)]
    adapter = StepLaws(laws)
    obs = [Observation(0.0, RobotState(float(j + 1), 0.0, 0.0), None) for j in range(2)]
    block = adapter.step_rows(BatchObservation(0.0, np.zeros((2, 8)), per_robot=lambda: obs))
    assert (adapter.command_kind, adapter.command_width) == ("velocity", 2)
    assert np.array_equal(block, [[1.0, 0.0], [2.0, 0.0]])
    adapter.applied_rows(np.array([[1.0, 0.0], [1.5, 0.0]]))  # robot 1's command cut by a limit
    assert laws[0].told[0] is laws[0].sent  # untouched: the law's own command
    assert np.array_equal(laws[1].told[0].values, [1.5, 0.0]) and laws[1].told[0].kind == "velocity"
