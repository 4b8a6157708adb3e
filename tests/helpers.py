"""Helpers the tests share: synthetic nominal robots and law-level closed loops on the nominal plant
(for theorem tests that need no scenario file). Fixtures live in conftest.py."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from formation_mj.control.base import (
    BatchLaw,
    BatchObservation,
    Controller,
    FormationSlot,
    Observation,
    ReferenceSample,
    RobotState,
)
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE
from formation_mj.params import MotorParams, RobotParams
from formation_mj.sim.nominal import NominalPlant

MOTOR = MotorParams(k=0.005, resistance=5.0, gear=50.0, v_max=12.0, i_max=0.4, rotor_inertia=1e-7)


def make_diffdrive(name: str = "r", *, d: float = 0.05, r_w: float = 0.02, b: float = 0.045) -> RobotParams:
    """A seed-002-sized differential-drive robot (wheel order: left, right)."""
    return RobotParams(
        name=name, robot_type="diffdrive", kind=UNICYCLE, mass=0.5, inertia_z=6.25e-4, com_offset=0.0,
        wheel_radius=r_w, wheel_positions=np.array([[0.0, b], [0.0, -b]]),
        wheel_axes=np.array([[1.0, 0.0], [1.0, 0.0]]), wheel_spin_inertia=1e-5,
        lookahead=d, body_radius=0.05, motor=MOTOR,
    )


def make_omni(name: str = "o", *, D: float = 0.2, r_w: float = 0.05, d: float = 0.2) -> RobotParams:
    """A seed-000 omni robot: wheels at 0, 90, 180, 270 deg, rolling CCW-tangentially."""
    ang = np.arange(4) * np.pi / 2
    return RobotParams(
        name=name, robot_type="omni", kind=OMNIDIRECTIONAL, mass=20.0, inertia_z=0.6, com_offset=0.0, wheel_radius=r_w,
        wheel_positions=D * np.stack([np.cos(ang), np.sin(ang)], axis=1),
        wheel_axes=np.stack([-np.sin(ang), np.cos(ang)], axis=1), wheel_spin_inertia=2e-3,
        lookahead=d, body_radius=0.25, motor=MOTOR,
    )


def run_nominal(
    laws: Sequence[Controller],
    poses: np.ndarray,
    goals: Callable[[float, list[RobotState]], Sequence[ReferenceSample | FormationSlot]],
    duration: float,
    *,
    leader_index: int = 0,
    leader_states: Callable[[float], RobotState] | None = None,
) -> dict[str, np.ndarray]:
    """Run laws[i] on robot i at the laws' one control period; robot `leader_index` (or
    `leader_states(t)`) is everyone's leader.

    Returns arrays `t` (n,), `pose` (n, R, 3), `vel` (n, R, 3), and per-law `diag` dicts.
    """
    periods = {law.control_period for law in laws}
    if len(periods) != 1:
        raise ValueError(f"laws built with different control periods {sorted(periods)}")
    control_period = periods.pop()
    plant = NominalPlant([law.params for law in laws], poses, timestep=min(1e-3, control_period))
    n = round(duration / control_period)
    t_log, pose_log, vel_log, diag_log = [], [], [], []
    prev = None
    for k in range(n + 1):
        t = k * control_period
        states = plant.states()
        if prev is not None:
            states = [
                RobotState(s.x, s.y, s.theta, s.u, s.w, s.omega, (s.u - p.u) / control_period,
                           (s.omega - p.omega) / control_period, s.wheel_rates, s.steer, s.stamp)
                for s, p in zip(states, prev, strict=True)
            ]
        prev = states
        leader = leader_states(t) if leader_states else states[leader_index]
        goal = goals(t, states)
        obs = [Observation(t, s, g, leader=leader) for s, g in zip(states, goal, strict=True)]
        if k == 0:
            for law, o in zip(laws, obs, strict=True):
                law.reset(o)
        t_log.append(t)
        pose_log.append([[s.x, s.y, s.theta] for s in states])
        vel_log.append([[s.u, s.w, s.omega] for s in states])
        cmds = [law.step(o) for law, o in zip(laws, obs, strict=True)]
        for law, c in zip(laws, cmds, strict=True):
            law.applied(c)
        diag_log.append([law.diagnostics() for law in laws])
        if k < n:
            plant.advance(cmds, control_period)
    return {"t": np.array(t_log), "pose": np.array(pose_log), "vel": np.array(vel_log), "diag": diag_log}


def run_block(law: BatchLaw, seq: Sequence[BatchObservation], box: np.ndarray) -> np.ndarray:
    """(steps, n, width + signals): an array law's commands and diagnostics over `seq`, the
    commands clipped to +-`box` fed back by `applied` (as the loop's input limits do)."""
    out = []
    for k, obs in enumerate(seq):
        if k == 0:
            law.reset_rows(obs)
        u = np.asarray(law.step_rows(obs), float)
        law.applied_rows(np.clip(u, -box, box))
        diag = law.diagnostics_rows()
        out.append(np.column_stack([u, *(diag[s] for s in sorted(diag))]))
    return np.array(out)
