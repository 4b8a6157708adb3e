"""Seed 000's follower rbf_dsmc_omni on arrays: a block of robots is, row for row and bit for bit, each
robot alone (its block of one, which is also what `Controller.step` runs).

The loop runs every robot of one law (across worlds, too) as one `BatchLaw`; a robot's numbers must
not depend on the others in its block, whatever their gains, robot types, obstacles and states.
The other seed-000 laws are tested likewise in test_seed000_batch.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import make_diffdrive, make_omni, run_block

from formation_mj.control.base import (
    BatchObservation,
    Command,
    Controller,
    FormationSlot,
    Observation,
    Obstacle,
    RobotState,
    StepLaws,
    batch_law,
)
from formation_mj.control.controllers import get_controller

DT = 1e-2
BOX = np.array([6.0, 0.8])  # input limits on (F_u, M) or (v, omega): they bind now and then here
POST = (Obstacle("post", "disc", np.array([1.8, 1.6]), radius=0.1),)
ABSOLUTE = {"radii": "absolute", "r_c": 0.4, "r_b": 2.0}

# three robots per variant, each with other gains, robot type or obstacles
BLOCKS = {
    "A": [{}, {"k_e": 1.5, "kappa": 1.2, "boundary_layer": 0.05, "v_max": 0.4, **ABSOLUTE},
          {"width": 0.3, "rate": 3.0, "leakage": 0.2, "initial_weight": 0.5, "u_hold": 0.3}],
    "B": [{}, {"kappa": 3.0, "weight_bound": 0.4, **ABSOLUTE}, {"boundary_layer": 0.02, "centres": [-2, -1, 0, 1, 2]}],
}
OBSTACLES = [(), POST, ()]  # the second robot of each block sees a post near its path


def robots(variant: str) -> list:
    """Omni robots and a diff-drive robot with its centre of mass off the axle (the one near the post
    in Variant A, where its N_bar differs; Variant B, open loop on these states, would diverge there)."""
    omni, diff = make_omni("f0"), dataclasses.replace(make_diffdrive("f1", d=0.1), com_offset=0.01)
    return [omni, diff, make_omni("f2", d=0.25)] if variant == "A" else [omni, make_omni("f1", d=0.25), diff]


def make_laws(variant: str) -> list[Controller]:
    cls = get_controller("rbf_dsmc_omni")
    return [cls(p, {"variant": variant, **gains}, control_period=DT)
            for p, gains in zip(robots(variant), BLOCKS[variant], strict=True)]


def observations(n: int, steps: int, seed: int) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """A wandering sequence of n leader-follower pairs (t, own, leader, slots), the followers near their slots."""
    rng = np.random.default_rng(seed)
    lead = np.column_stack([rng.uniform(1.0, 1.5, (n, 3)), rng.uniform(-0.3, 0.3, (n, 5))])
    own = np.column_stack([lead[:, :2] - 0.8, rng.uniform(-0.5, 0.5, (n, 6))])
    out = []
    for k in range(steps):
        lead = lead + 0.01 * rng.standard_normal((n, 8))
        own = own + 0.01 * rng.standard_normal((n, 8))
        slots = np.column_stack([np.full(n, 1.0), 2.3 + 0.1 * np.arange(n), np.full(n, 0.01), np.full(n, -0.02)])
        out.append((DT * k, own.copy(), lead.copy(), slots))
    return out


def observation(t: float, own: np.ndarray, lead: np.ndarray, slot: np.ndarray, obstacles: tuple) -> Observation:
    return Observation(t, RobotState(*own), FormationSlot("l", *slot), leader=RobotState(*lead), obstacles=obstacles)


def block_observations(seq: list, rows: list[int], obstacles: list[tuple] = OBSTACLES) -> list[BatchObservation]:
    """The sequence for the robots `rows`, each robot's `Observation`s (its `obstacles`) on call."""
    out = []
    for t, own, lead, slots in seq:
        per_robot = lambda t=t, own=own, lead=lead, slots=slots: [  # noqa: E731
            observation(t, own[j], lead[j], slots[j], obstacles[j]) for j in rows]
        out.append(BatchObservation(t, own[rows], lead[rows], slots[rows], per_robot=per_robot))
    return out


@pytest.mark.parametrize("variant", list(BLOCKS))
def test_block_of_three_equals_three_alone(variant: str) -> None:
    """Three robots with different gains, types, obstacles and states in one block give each robot's
    run alone, bit for bit, over 60 steps."""
    laws = make_laws(variant)
    cls = type(laws[0])
    seq = observations(3, 60, seed=ord(variant))
    block = run_block(cls.stack(laws), block_observations(seq, [0, 1, 2]), BOX)
    assert np.isfinite(block).all()
    assert np.any(np.abs(block[:, :, :2]) > BOX)  # the limits bind
    in_band = sorted(laws[0].signals).index("in_band") + 2
    assert block[:, 1, in_band].any() and not block[:, [0, 2], in_band].any()  # the post's term is exercised
    for j, law in enumerate(laws):
        twin = cls(law.params, law.gains, control_period=DT)
        alone = run_block(cls.stack([twin]), block_observations(seq, [j]), BOX)
        np.testing.assert_array_equal(block[:, j], alone[:, 0])


@pytest.mark.parametrize("variant", list(BLOCKS))
def test_one_robot_step_is_its_block_of_one(variant: str) -> None:
    """`Controller.step` and `diagnostics` of one robot run its block of one (obstacles included): no second path."""
    law, twin = make_laws(variant)[1], make_laws(variant)[1]
    seq = observations(1, 30, seed=3)
    alone = run_block(type(twin).stack([twin]), block_observations(seq, [0], [POST]), BOX)
    for k, (t, own, lead, slots) in enumerate(seq):
        obs = observation(t, own[0], lead[0], slots[0], POST)
        if k == 0:
            law.reset(obs)
        cmd = law.step(obs)
        assert cmd.kind == ("wrench" if variant == "A" else "velocity")
        law.applied(Command(cmd.kind, np.clip(cmd.values, -BOX, BOX)))
        np.testing.assert_array_equal(cmd.values, alone[k, 0, :2])
        diag = law.diagnostics()
        np.testing.assert_array_equal([diag[s] for s in sorted(diag)], alone[k, 0, 2:])


def test_mixed_variants_run_each_robot_alone() -> None:
    """A block cannot mix command kinds: robots of both variants run robot by robot, each its block of one."""
    laws = [make_laws("A")[0], make_laws("B")[2]]
    assert not type(laws[0]).stackable(laws)
    assert isinstance(batch_law(laws), StepLaws)
