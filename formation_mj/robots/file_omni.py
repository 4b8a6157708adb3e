"""The `omni` drive class of file robots (robots/file_robot.py): wheels that each drive along one
direction in the body plane, any number from three, as the shipped omni robot's (robots/omni.py).

A wheel drives perpendicular to its axle: the drive direction a_n = axle x z (the joint's axis at
qpos0, read by robots/read_params.py as for the shipped robots), so a positive wheel rate moves its
contact point backwards along a_n and the robot along +a_n. The mapping may give the directions
(`wheels.directions_deg`, in the chassis frame): each must be a_n or -a_n within
`DIRECTION_TOLERANCE_DEG`; a reversed one reverses the joint's axis in the spec (a change listed),
so that the motor's positive voltage drives the given way. The drive layer is the base `Drive`,
whose minimum-norm allocation is the shipped omni's for four wheels and the exact inverse for three.
The rollers (passive hinges, or none) are the file's: formation-mj reads the rolling radius from the
colliding geoms below each wheel's hub (robots/read_params.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from formation_mj.robots.file_carlike import reverse_joint
from formation_mj.robots.file_errors import RobotFileError

MIN_WHEELS = 3  # fewer cannot span (u, w, omega)
DIRECTION_TOLERANCE_DEG = 1.0
HORIZONTAL_TOLERANCE = 1e-3  # |axle . z| at most this: the wheel rolls on the floor
CENTRE_RULE = "the centroid of the wheel centres"


def drive_directions(model: mujoco.MjModel, data: mujoco.MjData, joints: Sequence[str], rot: np.ndarray,
                     file: Path | str) -> np.ndarray:
    """(n, 2) unit drive directions a_n = axle x z of the wheel joints, in the chassis frame (rows of
    `rot` are the chassis axes in the world)."""
    out = []
    for name in joints:
        axle = rot.T @ data.xaxis[model.joint(name).id]
        if abs(axle[2]) > HORIZONTAL_TOLERANCE:
            raise RobotFileError(file, "wheels.joints", f"joint {name!r} turns about an axle that is not horizontal "
                                 f"in the chassis frame ({_fmt(axle)}): the wheel does not roll on the floor")
        drive = np.cross(axle, [0.0, 0.0, 1.0])[:2]
        out.append(drive / np.linalg.norm(drive))
    return np.array(out)


def orient_wheels(spec: mujoco.MjSpec, joints: Sequence[str], given: Sequence[float] | None, read: np.ndarray,
                  file: Path | str) -> list[str]:
    """Check the given drive directions [rad] against the read ones; reverse the axis of each wheel
    given the other way round. Returns the changes made."""
    if given is None:
        return []
    key = "wheels.directions_deg"
    if len(given) != len(joints):
        raise RobotFileError(file, key, f"expected one direction per wheel joint ({len(joints)}), got {len(given)}")
    changes = []
    for name, angle, a in zip(joints, given, read, strict=True):
        wanted = np.array([math.cos(angle), math.sin(angle)])
        off = math.degrees(math.acos(float(np.clip(wanted @ a, -1.0, 1.0))))
        if off <= DIRECTION_TOLERANCE_DEG:
            continue
        if 180.0 - off > DIRECTION_TOLERANCE_DEG:
            raise RobotFileError(file, key, f"wheel joint {name!r} drives along {_deg(a):.4g} deg (perpendicular to "
                                 f"its axle) or its reverse, not {math.degrees(angle):.4g} deg")
        reverse_joint(spec.joint(name))  # a limited wheel keeps its range, mirrored
        changes.append(f"wheel joint {name!r}: axis reversed, so that a positive rate drives along the given "
                       f"{math.degrees(angle):.4g} deg")
    return changes


def check_mapping(joints: Sequence[str], sides: Mapping[str, Sequence[str]], file: Path | str) -> None:
    """An omni robot names its wheels as one list, at least `MIN_WHEELS` of them, and no sides."""
    given = [side for side, names in sides.items() if names]
    if given:
        raise RobotFileError(file, f"wheels.{given[0]}", "an omni robot names its wheels as one list "
                             "(wheels.joints), not by side")
    if len(joints) < MIN_WHEELS:
        raise RobotFileError(file, "wheels.joints", f"expected at least {MIN_WHEELS} omni wheel joints, got {len(joints)}")


def check_span(positions: np.ndarray, directions: np.ndarray, joints: Sequence[str], file: Path | str) -> None:
    """The wheel map (a_n, r_n x a_n) must have rank 3: the wheels can push the body every way and turn it."""
    levers = positions[:, 0] * directions[:, 1] - positions[:, 1] * directions[:, 0]
    matrix = np.column_stack([directions, levers])
    if np.linalg.matrix_rank(matrix, tol=1e-6) < 3:
        raise RobotFileError(file, "wheels.joints", f"the drive directions of {', '.join(joints)} do not span the "
                             "plane's motions (u, w, omega): not an omni base")


def centre(centres: np.ndarray) -> np.ndarray:
    """The default origin: `CENTRE_RULE`, (x, y, z) in the chassis frame."""
    return np.mean(centres, axis=0)


def _deg(a: np.ndarray) -> float:
    return math.degrees(math.atan2(a[1], a[0]))


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{c:.3g}" for c in v)
