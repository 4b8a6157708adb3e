"""The nominal plant's skid-steer robots: the unicycle with a skid factor.

A differential robot whose driven wheels stand at more than one place along each side (four
wheels and no caster, six wheels, a tracked-like base) cannot turn without its tyres scrubbing
sideways, and turns more slowly than its wheels' speed difference says. The nominal plant models
it as the unicycle with a skid factor chi in (0, 1]:

    omega = chi (v_R - v_L) / T,   v_R, v_L the sides' rim speeds r w, T the track,

that is, as an ideal differential drive whose track is T / chi (the expanded-track model of
skid steering). Its wheels sit at the effective half-track b / chi in the nominal plant's
`RobotParams` (`skid_steer`): the wheel rates it reports, the yaw moment of wheel torques
(b / chi) (tau_R - tau_L) / r and the wheels' spin inertia seen in yaw all follow from that one
change; the body's motion under velocity, acceleration and wrench commands is the unicycle's.
The laws keep the robot's own parameters.

chi is the scenario's `skid_factor` of the file robot, else `skid_rule`: turning in place under
Coulomb friction with equal wheel loads and point contacts, each wheel's friction opposes its
slip velocity, and the moment balance about the wheels' centroid gives
chi = b^2 / (b^2 + a^2) for wheels at x = +-a, b = T / 2 (exact for four wheels; for other layouts
a^2 is the wheels' mean square distance along x from their centroid, an approximation). Wheels on
one axle (a caster robot) give chi = 1: the plain unicycle, and every shipped robot is unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from formation_mj.params import RobotParams

if TYPE_CHECKING:
    from formation_mj.scenario.schema import RobotSpec

SKID_DRIVE_CLASSES = ("differential",)  # file robots whose nominal model is the unicycle with a skid factor


def skid_rule(params: RobotParams) -> float:
    """chi = b^2 / (b^2 + a^2) from the driven wheels' positions (module docstring)."""
    pos = params.wheel_positions
    left, right = pos[pos[:, 1] > 0], pos[pos[:, 1] < 0]
    if not len(left) or not len(right):
        return 1.0
    b = 0.5 * float(left[:, 1].mean() - right[:, 1].mean())
    a2 = float(np.mean((pos[:, 0] - pos[:, 0].mean()) ** 2))
    return b * b / (b * b + a2)


def skid_factors(robots: Sequence[RobotSpec], params: Sequence[RobotParams]) -> list[float]:
    """Each robot's skid factor: the file robot's `skid_factor`, else `skid_rule` for a differential
    file robot, else 1 (the registered types keep their nominal models)."""
    out = []
    for spec, p in zip(robots, params, strict=True):
        robot = spec.robot_file
        if robot is None or robot.drive_class not in SKID_DRIVE_CLASSES:
            out.append(1.0)
        else:
            out.append(robot.skid_factor if robot.skid_factor is not None else skid_rule(p))
    return out


def skid_steer(params: RobotParams, factor: float) -> RobotParams:
    """The robot as the nominal plant models it: its driven wheels at the effective half-track b / chi
    from the sides' mid-line (the parameters themselves when chi = 1)."""
    if factor == 1.0:
        return params
    pos = np.array(params.wheel_positions, float)
    left, right = pos[:, 1] > 0, pos[:, 1] < 0
    middle = 0.5 * (pos[left, 1].mean() + pos[right, 1].mean())  # the sides' mid-line (the origin's, unless given off it)
    pos[:, 1] = middle + (pos[:, 1] - middle) / factor
    return replace(params, wheel_positions=pos)
