"""Seed 002's sliding-mode laws on arrays: a block of robots is, row for row and bit for bit, each robot alone.

The loop runs every robot of one law (across worlds, too) as one `BatchLaw`; a robot's numbers must
not depend on the others in its block, whatever their gains, variants and states.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_diffdrive, run_block

from formation_mj.control.base import (
    BatchObservation,
    Command,
    Controller,
    FormationSlot,
    Observation,
    RobotState,
)
from formation_mj.control.controllers import get_controller

DT = 1e-3
BOX = np.array([0.5 * np.pi, 15.0])  # seed 002's input limits |a|, |beta|: they bind now and then here

# three robots per law, each with other gains (and, where the law has them, another variant or surface)
BLOCKS = {
    "sole_smc": [{}, {"kappa": [3.0, 1.0], "boundary_layer": 0.05}, {"J": 1.0, "K": [2.0, 4.0], "eta": 5.0}],
    "ndob_smc": [
        {},
        {"surface": "corrected", "boundary_layer": 0.1},
        {"J": 1.5, "kappa": [1.0, 3.0], "L": [[0.0, 6.0, 0.0, 0.3], [0.0, 6.0, 0.0, 3.0]]},
    ],
    "defoort_2smc": [{}, {"variant": "literal"}, {"variant": "literal", "lumped": True, "boundary_layer": 0.02}],
}


def observations(n: int, steps: int, seed: int) -> list[BatchObservation]:
    """A wandering sequence of n leader-follower pairs; leaders jump across the +-pi cut, one time repeats."""
    rng = np.random.default_rng(seed)
    lead, own = rng.uniform(-1.0, 1.0, (n, 8)), rng.uniform(-1.0, 1.0, (n, 8))
    out = []
    for k in range(steps):
        lead = lead + 0.01 * rng.standard_normal((n, 8))
        own = own + 0.01 * rng.standard_normal((n, 8))
        if k % 20 == 0:
            lead[:, 2] += 3.0
        slots = np.column_stack([np.full(n, 0.3), 2.0 + 0.001 * k + 0.1 * np.arange(n), np.full(n, 0.01),
                                 np.full(n, -0.02)])
        t = DT * (k - 1 if k == 30 else k)  # a repeated time: the observer falls back on its period
        out.append(BatchObservation(t, own.copy(), lead.copy(), slots))
    return out


def make_laws(name: str) -> list[Controller]:
    cls = get_controller(name)
    return [cls(make_diffdrive(f"f{j}", d=0.05 + 0.01 * j), gains, control_period=DT)
            for j, gains in enumerate(BLOCKS[name])]


@pytest.mark.parametrize("name", list(BLOCKS))
def test_block_of_three_equals_three_alone(name: str) -> None:
    """Three robots with different gains and states in one block give each robot's run alone, bit for bit."""
    laws = make_laws(name)
    cls = type(laws[0])
    seq = observations(len(laws), 50, seed=len(name))
    block = run_block(cls.stack(laws), seq, BOX)
    assert np.isfinite(block[:, :, :2]).all()
    assert np.any(np.abs(block[:, :, :2]) > BOX)  # the limits bind, so `applied` matters
    for j, law in enumerate(laws):
        alone = run_block(cls.stack([law]), [BatchObservation(o.t, o.own[j:j + 1], o.leader[j:j + 1],
                                                              o.slots[j:j + 1]) for o in seq], BOX)
        np.testing.assert_array_equal(block[:, j], alone[:, 0])


@pytest.mark.parametrize("name", list(BLOCKS))
def test_one_robot_step_is_its_block_of_one(name: str) -> None:
    """`Controller.step`, `applied` and `diagnostics` of one robot run its block of one: no second path."""
    law, twin = make_laws(name)[1], make_laws(name)[1]
    seq = observations(1, 20, seed=3)
    alone = run_block(type(twin).stack([twin]), seq, BOX)
    for k, o in enumerate(seq):
        obs = Observation(o.t, RobotState(*o.own[0]), FormationSlot("l", *o.slots[0]), leader=RobotState(*o.leader[0]))
        if k == 0:
            law.reset(obs)
        u = law.step(obs).values
        law.applied(Command("acceleration", np.clip(u, -BOX, BOX)))
        np.testing.assert_array_equal(u, alone[k, 0, :2])
        diag = law.diagnostics()
        np.testing.assert_array_equal([diag[s] for s in sorted(diag)], alone[k, 0, 2:])
