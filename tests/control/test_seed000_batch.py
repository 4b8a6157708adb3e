"""Seed 000's baselines (apf, consensus) and its leader (omni_planner) on arrays: a block of robots
is, row for row and bit for bit, each robot alone (its block of one, which is also what
`Controller.step` runs), whatever the others' gains, obstacles, neighbours and states.

The followers see the other robots of their world (`BatchObservation.neighbours`, the world's order
without the robot itself); one of them follows the virtual leader, which APF repels from as well.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_diffdrive, make_omni, run_block
from test_obstacles import line_reference, sine_reference

from formation_mj.control.base import BatchObservation, FormationSlot, LawFault, Observation, Obstacle, RobotState
from formation_mj.control.controllers import get_controller

DT = 1e-2
BOX = np.array([0.25, 0.2, 0.5])  # input limits on (u, w, omega) or (v, omega): they bind now and then
POST = (Obstacle("post", "disc", np.array([0.4, 0.9]), radius=0.1),)
NAMES = ["L", "f1", "f2", "f3"]  # one world: the leader, then three followers
SLOTS = {"f1": FormationSlot("L", 0.6, 2.3), "f2": FormationSlot("L", 0.6, -2.3), "f3": FormationSlot("virtual", 0.8, 3.1)}
GAINS = {
    "apf": [{}, {"k_rep": 0.3, "rho0_robot": 1.5, "rho0": 1.5}, {"k_att": 2.0, "rho0_robot": 1.2}],
    "consensus": [{"v_max": 0.3}, {"neighbours": ["f3", "f1"], "pinned": 0.5, "radii": "absolute", "r_c": 0.36,
                                   "r_b": 1.2}, {"k_c": 2.0, "avoid": False}],
}
OBSTACLES = [(), POST, ()]  # f2 sees a post near its path


def world_states(steps: int, seed: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(t, (4, 8) robot rows, (8,) virtual-leader row): robots wandering within a metre of each other."""
    rng = np.random.default_rng(seed)
    rows = np.column_stack([rng.uniform(0.0, 1.0, (4, 2)), rng.uniform(-1.0, 1.0, 4), rng.uniform(-0.3, 0.3, (4, 5))])
    virtual = np.array([0.8, 0.2, 0.3, 0.2, 0.0, 0.1, 0.0, 0.0])
    out = []
    for k in range(steps):
        rows = rows + 0.01 * rng.standard_normal((4, 8))
        virtual = virtual + 0.01 * rng.standard_normal(8)
        out.append((DT * k, rows.copy(), virtual.copy()))
    return out


def follower_observation(t: float, rows: np.ndarray, virtual: np.ndarray, i: int, obstacles: tuple) -> Observation:
    name, slot = NAMES[i], SLOTS[NAMES[i]]
    others = [n for n in NAMES if n != name]
    lead = rows[0] if slot.leader == "L" else virtual
    return Observation(t, RobotState(*rows[i]), slot, leader=RobotState(*lead),
                       neighbours={n: RobotState(*rows[NAMES.index(n)]) for n in others},
                       neighbour_slots={n: SLOTS[n] for n in others if n in SLOTS}, obstacles=obstacles)


def follower_block(seq: list, members: list[int], obstacles: list[tuple]) -> list[BatchObservation]:
    """The loop's view of the followers `members` (indices into NAMES): rows, leaders, slots and neighbours."""
    slot_rows = np.array([[np.nan] * 4 if n not in SLOTS else [SLOTS[n].l_d, SLOTS[n].psi_d, 0.0, 0.0] for n in NAMES])
    others = np.array([[r for r in range(len(NAMES)) if r != i] for i in members])
    out = []
    for t, rows, virtual in seq:
        lead = np.array([rows[0] if SLOTS[NAMES[i]].leader == "L" else virtual for i in members])
        per_robot = lambda t=t, rows=rows, virtual=virtual: [  # noqa: E731
            follower_observation(t, rows, virtual, i, obstacles[i - 1]) for i in members]
        out.append(BatchObservation(t, rows[members], lead, slot_rows[members], neighbours=rows[others],
                                    neighbour_slots=slot_rows[others], per_robot=per_robot))
    return out


def make_followers(name: str, holonomic: bool) -> list:
    cls = get_controller(name)
    params = [make_omni(n, d=0.2 + 0.05 * j) if holonomic else make_diffdrive(n, d=0.1 + 0.05 * j)
              for j, n in enumerate(NAMES[1:])]
    return [cls(p, g, control_period=DT) for p, g in zip(params, GAINS[name], strict=True)]


@pytest.mark.parametrize("holonomic", [True, False], ids=["omni", "diffdrive"])
@pytest.mark.parametrize("name", list(GAINS))
def test_follower_block_equals_each_robot_alone(name: str, holonomic: bool) -> None:
    laws = make_followers(name, holonomic)
    box = BOX if holonomic else BOX[[0, 2]]
    seq = world_states(60, seed=7)
    block = run_block(type(laws[0]).stack(laws), follower_block(seq, [1, 2, 3], OBSTACLES), box)
    width = 3 if holonomic else 2
    assert np.isfinite(block).all() and np.any(np.abs(block[:, :, :width]) > box)  # the limits bind
    signals = sorted(laws[0].signals)
    if name == "apf":
        assert (block[:, 1:, width + signals.index("repulsion")] > 0).any(axis=0).all()  # the rows with reach are pushed
    else:
        assert block[:, 1, width + signals.index("in_band")].any()  # the post's term is exercised
    for j, law in enumerate(laws):
        twin = type(law)(law.params, law.gains, control_period=DT)
        alone = run_block(type(law).stack([twin]), follower_block(seq, [j + 1], OBSTACLES), box)
        np.testing.assert_array_equal(block[:, j], alone[:, 0])


@pytest.mark.parametrize("name", list(GAINS))
def test_follower_step_is_its_block_of_one(name: str) -> None:
    """`Controller.step` of one robot, given its `Observation` with neighbours, runs its block of one."""
    law, twin = make_followers(name, True)[1], make_followers(name, True)[1]
    seq = world_states(30, seed=3)
    alone = run_block(type(twin).stack([twin]), follower_block(seq, [2], OBSTACLES), BOX)
    for k, (t, rows, virtual) in enumerate(seq):
        obs = follower_observation(t, rows, virtual, 2, POST)
        if k == 0:
            law.reset(obs)
        np.testing.assert_array_equal(law.step(obs).values, alone[k, 0, :3])
        diag = law.diagnostics()
        np.testing.assert_array_equal([diag[s] for s in sorted(diag)], alone[k, 0, 3:])


def test_consensus_names_a_missing_neighbour_at_reset() -> None:
    law = get_controller("consensus")(make_omni("f1"), {"neighbours": ["f9"]}, control_period=DT)
    t, rows, virtual = world_states(1, seed=1)[0]
    with pytest.raises(LawFault, match="no state or slot for neighbour 'f9'") as fault:
        law.reset(follower_observation(t, rows, virtual, 1, ()))
    assert fault.value.row == 0


LEADER_GAINS = [{}, {"k_p": 2.0, "v_max": 0.3, "radii": "absolute", "r_c": 0.4, "r_b": 1.0}, {"k_t": 0.5, "k_gamma": 1.0}]
LEADER_SETUPS = [(line_reference, ()), (line_reference, (Obstacle("post", "disc", np.array([0.6, 0.1]), radius=0.1),)),
                 (sine_reference, POST)]


def leader_block(seq: list, members: list[int]) -> list[BatchObservation]:
    out = []
    for t, rows, _ in seq:
        obs = [Observation(t, RobotState(*rows[j]), LEADER_SETUPS[j][0](t), obstacles=LEADER_SETUPS[j][1],
                           reference=LEADER_SETUPS[j][0]) for j in members]
        out.append(BatchObservation(t, rows[members], reference=obs[0].goal, per_robot=lambda obs=obs: obs))
    return out


def test_leader_block_equals_each_robot_alone() -> None:
    """Three planners with their own gains, references and obstacles: one freezes its clock by its post."""
    cls = get_controller("omni_planner")
    laws = [cls(make_omni(f"L{j}", d=0.2 + 0.05 * j), g, control_period=DT) for j, g in enumerate(LEADER_GAINS)]
    seq = world_states(60, seed=11)
    block = run_block(cls.stack(laws), leader_block(seq, [0, 1, 2]), BOX)
    signals = sorted(laws[0].signals)
    frozen = block[:, :, 3 + signals.index("frozen")]
    assert frozen[:, 1].any() and not frozen[:, 0].any()  # the post stops row 1's reference clock
    for j, law in enumerate(laws):
        twin = cls(law.params, law.gains, control_period=DT)
        alone = run_block(cls.stack([twin]), leader_block(seq, [j]), BOX)
        np.testing.assert_array_equal(block[:, j], alone[:, 0])
