"""Seed 003's laws on arrays: a block of robots is, row for row and bit for bit, each robot alone (its
block of one, which is also what `Controller.step` runs).

The loop runs every robot of one law (across worlds, too) as one `BatchLaw`; a robot's numbers must
not depend on the others in its block, whatever their gains (network sizes, observer sub-steps and
flags included), robot parameters and states. The commands come back through `applied` cut by input
limits, as the loop's limits cut them, so the observer runs on the applied input.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import make_diffdrive, run_block

from formation_mj.control.base import BatchObservation, Command, Controller, FormationSlot, Observation, RobotState
from formation_mj.control.laws.hgo_nn_backstepping import HGONNBackstepping
from formation_mj.control.laws.shojaei_nn_of import ShojaeiNNOF
from formation_mj.kinds import CAR_LIKE
from formation_mj.params import MotorParams, RobotParams

DT = 0.02
MOTOR = MotorParams(k=0.05, resistance=1.0, gear=20.0, v_max=48.0, i_max=10.0, rotor_inertia=0.0)  # 10 N m


def diffdrive(name: str, *, mass: float, inertia: float, d: float, motor: MotorParams = MOTOR) -> RobotParams:
    """A differential-drive robot of its own mass, inertia and look-ahead, its centre of mass ahead of the axle."""
    return dataclasses.replace(make_diffdrive(name, d=d, r_w=0.15, b=0.75), mass=mass, inertia_z=inertia,
                               com_offset=0.1 * d, wheel_spin_inertia=0.005, motor=motor)


def carlike(name: str, *, d: float, wheelbase: float, steer_limit: float) -> RobotParams:
    return dataclasses.replace(make_diffdrive(name, d=d), robot_type="carlike", kind=CAR_LIKE, wheelbase=wheelbase,
                               steer_limit=steer_limit, steer_rate_limit=2.0)


# three robots per block, each with other parameters and gains: network size, flags, sub-steps
BLOCKS = {
    "shojaei_diffdrive": (ShojaeiNNOF, np.array([2.0, 2.0]), [
        (diffdrive("f0", mass=32.0, inertia=18.6, d=0.5), {}),
        (diffdrive("f1", mass=8.0, inertia=1.5, d=0.3),
         {"Lambda": 2.0, "K": 3.0, "nn_grid": 3, "observer_nn": False, "tau_max": 3.0}),
        (diffdrive("f2", mass=0.5, inertia=6e-4, d=0.05, motor=make_diffdrive().motor),  # current-limited: saturates
         {"eps": 0.1, "freeze_on_saturation": False, "W_max": 0.5, "nn_sigma": 0.5, "k_o2": 5.0, "gamma_W": 50.0}),
    ]),
    "shojaei_carlike": (ShojaeiNNOF, np.array([0.05, 1.0]), [
        (carlike("c0", d=0.3, wheelbase=0.25, steer_limit=0.6), {}),
        (carlike("c1", d=0.4, wheelbase=0.3, steer_limit=0.5), {"steer_arm": 0.2, "nn_grid": 4, "steer_accel_max": 5.0}),
        (carlike("c2", d=0.25, wheelbase=0.2, steer_limit=0.4),
         {"steer_arm": 0.25, "observer_nn": False, "K": 2.0, "freeze_on_saturation": False}),
    ]),
    "hgo": (HGONNBackstepping, np.array([2.0, 2.0]), [
        (diffdrive("f0", mass=32.0, inertia=18.6, d=0.5), {}),
        (diffdrive("f1", mass=8.0, inertia=1.5, d=0.3),
         {"K1": 3.0, "hgo_substep": 3e-3, "nn_grid": 4, "init_from_output": False, "tau_max": 3.0}),
        (diffdrive("f2", mass=12.0, inertia=4.0, d=0.4),
         {"sigma_W": 0.0, "gamma_W": 3.0, "hgo_eps": 0.02, "hgo_substep": 5e-4, "tau_max": 1.0}),
    ]),
}


def make_laws(block: str) -> list[Controller]:
    cls, _, robots = BLOCKS[block]
    return [cls(p, gains, control_period=DT) for p, gains in robots]


def observations(d: np.ndarray, steps: int, seed: int) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """A wandering sequence (t, own, leader, slots, steer) of leader-follower pairs, the followers'
    look-ahead points (at d (n,)) started up to 0.3 m off their slots, the steering angles inside
    every robot's lock."""
    rng = np.random.default_rng(seed)
    n = len(d)
    lead = np.column_stack([rng.uniform(-1.0, 1.0, (n, 3)), rng.uniform(0.2, 0.5, n), np.zeros(n),
                            rng.uniform(-0.2, 0.2, (n, 3))])
    slots = np.column_stack([np.full(n, 0.5), 2.5 + 0.2 * np.arange(n), np.full(n, 0.01), np.full(n, -0.02)])
    theta = lead[:, 2] + rng.uniform(-0.3, 0.3, n)
    bearing = lead[:, 2] + slots[:, 1]
    p = (lead[:, :2] + slots[:, :1] * np.column_stack([np.cos(bearing), np.sin(bearing)])
         - d[:, None] * np.column_stack([np.cos(theta), np.sin(theta)]) + rng.uniform(-0.2, 0.2, (n, 2)))
    own = np.column_stack([p, theta, rng.uniform(-0.3, 0.3, (n, 5))])
    steer = rng.uniform(-0.2, 0.2, n)
    out = []
    for k in range(steps):
        lead = lead + 0.01 * rng.standard_normal((n, 8))
        own = own + 0.01 * rng.standard_normal((n, 8))
        steer = np.clip(steer + 0.02 * rng.standard_normal(n), -0.35, 0.35)
        out.append((DT * k, own.copy(), lead.copy(), slots, steer.copy()))
    return out


def block_observations(seq: list, rows: list[int]) -> list[BatchObservation]:
    return [BatchObservation(t, own[rows], lead[rows], slots[rows], steer=steer[rows]) for t, own, lead, slots, steer in seq]


@pytest.mark.parametrize("block", list(BLOCKS))
def test_block_of_three_equals_three_alone(block: str) -> None:
    """Three robots with different gains, parameters and states in one block give each robot's run
    alone, bit for bit, over 100 steps, commands and diagnostics."""
    laws = make_laws(block)
    cls, box, _ = BLOCKS[block]
    seq = observations(np.array([law.params.lookahead for law in laws]), 100, seed=len(block))
    batch = cls.stack(laws)
    assert batch.command_kind == ("drive_steer" if block == "shojaei_carlike" else "wheel_torque")
    out = run_block(batch, block_observations(seq, [0, 1, 2]), box)
    assert np.isfinite(out).all()
    assert np.any(np.abs(out[:, :, :2]) > box)  # the limits bind, so `applied` matters
    w_norm = sorted(laws[0].signals).index("W_norm") + 2
    assert np.all(out[-1, :, w_norm] > 0.0)  # every row's network adapts
    for j, law in enumerate(laws):
        twin = cls(law.params, law.gains, control_period=DT)
        alone = run_block(cls.stack([twin]), block_observations(seq, [j]), box)
        np.testing.assert_array_equal(out[:, j], alone[:, 0])


def test_the_saturation_freeze_acts_row_by_row() -> None:
    """Row 0 stops adapting (Ŵ, â) on the steps its torques saturate and adapts on the others; row 2
    (freeze off, its motor's 0.1 N m) adapts while saturated."""
    laws = make_laws("shojaei_diffdrive")
    cls, box, _ = BLOCKS["shojaei_diffdrive"]
    seq = observations(np.array([law.params.lookahead for law in laws]), 100, seed=7)
    out = run_block(cls.stack(laws), block_observations(seq, [0, 1, 2]), box)
    limits = np.array([law.tau_max for law in laws])
    cut = np.any(np.abs(out[1:, :, :2]) >= limits[None, :, None] - 1e-12, axis=2)
    adaptive = [sorted(laws[0].signals).index(s) + 2 for s in ("W_norm", "a1", "a2")]
    moved = np.any(out[1:, :, adaptive] != out[:-1, :, adaptive], axis=2)
    assert cut[:, 0].any() and not moved[cut[:, 0], 0].any()
    assert moved[~cut[:, 0], 0].any()
    assert cut[:, 2].any() and moved[cut[:, 2], 2].any()


@pytest.mark.parametrize("block", list(BLOCKS))
def test_one_robot_step_is_its_block_of_one(block: str) -> None:
    """`Controller.reset`, `step`, `applied` and `diagnostics` of one robot run its block of one: no second path."""
    cls, box, _ = BLOCKS[block]
    law, twin = make_laws(block)[1], make_laws(block)[1]
    seq = observations(np.array([law.params.lookahead]), 40, seed=3)
    alone = run_block(cls.stack([twin]), block_observations(seq, [0]), box)
    for k, (t, own, lead, slots, steer) in enumerate(seq):
        obs = Observation(t, RobotState(*own[0], steer=float(steer[0])), FormationSlot("l", *slots[0]),
                          leader=RobotState(*lead[0]))
        if k == 0:
            law.reset(obs)
        cmd = law.step(obs)
        assert cmd.kind == cls.stack([law]).command_kind
        law.applied(Command(cmd.kind, np.clip(cmd.values, -box, box)))
        np.testing.assert_array_equal(cmd.values, alone[k, 0, :2])
        diag = law.diagnostics()
        np.testing.assert_array_equal([diag[s] for s in sorted(diag)], alone[k, 0, 2:])


@pytest.mark.parametrize("cls", [ShojaeiNNOF, HGONNBackstepping])
def test_the_laws_have_one_implementation(cls: type[Controller]) -> None:
    """The array form only: `Controller` runs it as a block of one."""
    assert not {"step", "reset", "applied", "diagnostics"} & set(vars(cls))


def test_a_block_cannot_mix_car_like_and_diff_drive_robots() -> None:
    laws = [make_laws("shojaei_diffdrive")[0], make_laws("shojaei_carlike")[0]]
    with pytest.raises(ValueError, match="cannot mix car-like and diff-drive"):
        ShojaeiNNOF.stack(laws)
