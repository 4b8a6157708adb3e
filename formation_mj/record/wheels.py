"""Driven wheels as parts of their own in a recording, so they turn with the recorded wheel angle.

A driven wheel is the subtree of the body its actuated hinge moves. MuJoCo turns that body by
`q - qpos0` about the joint axis through the joint position (both in the body's own frame), so
the wheel body's pose in the robot's root frame at angle q is

    R(q) = R_rest Rot(axis, q - qpos0),   p(q) = p_rest + R_rest (j - Rot(axis, q - qpos0) j)

with (R_rest, p_rest) its rest pose (`meshes.rest_poses`) and j the joint position.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from formation_mj.record.meshes import rest_poses, robot_geoms, subtree_bodies
from formation_mj.robots.read_params import wheel_actuators


@dataclass(frozen=True)
class WheelPart:
    """One driven wheel: its body, geoms, rest pose in the root frame and hinge."""

    body: int
    geoms: tuple[int, ...]
    rest_rot: np.ndarray
    rest_pos: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    qpos0: float


def wheel_parts(model: mujoco.MjModel, root_body: int, prefix: str,
                groups: tuple[int, ...] = (0, 1, 2)) -> list[WheelPart]:
    """The driven wheels of the robot whose actuators are named `<prefix>...`, in wheel order."""
    poses = rest_poses(model, root_body)
    drawn = set(robot_geoms(model, root_body, groups))
    parts = []
    for act in wheel_actuators(model, prefix):
        joint = int(model.actuator_trnid[act, 0])
        body = int(model.jnt_bodyid[joint])
        if body not in poses or int(model.jnt_type[joint]) != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        bodies = set(subtree_bodies(model, body))
        geoms = tuple(g for g in sorted(drawn) if int(model.geom_bodyid[g]) in bodies)
        rot, pos = poses[body]
        parts.append(WheelPart(body, geoms, rot, pos, np.array(model.jnt_axis[joint], float),
                               np.array(model.jnt_pos[joint], float), float(model.qpos0[model.jnt_qposadr[joint]])))
    return parts


def _axis_quat_xyzw(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    half = 0.5 * np.asarray(angle, float)
    return np.concatenate([np.sin(half)[:, None] * axis[None, :], np.cos(half)[:, None]], axis=1)


def _mul_xyzw(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of (4,) and (n, 4) quaternions in x-y-z-w order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b.T
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], axis=1)


def wheel_transforms(part: WheelPart, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) translations and (n, 4) x-y-z-w rotations of the wheel body in the root frame."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, part.rest_rot.reshape(-1))
    rest = np.array([q[1], q[2], q[3], q[0]])
    turn = _axis_quat_xyzw(part.axis, np.asarray(angle, float) - part.qpos0)
    rot = _mul_xyzw(rest, turn)
    c, s = np.cos(np.asarray(angle, float) - part.qpos0), np.sin(np.asarray(angle, float) - part.qpos0)
    k, j = part.axis / np.linalg.norm(part.axis), part.anchor
    # Rodrigues: Rot(k, a) j = j cos a + (k x j) sin a + k (k . j)(1 - cos a)
    turned = np.outer(c, j) + np.outer(s, np.cross(k, j)) + np.outer(1 - c, k * (k @ j))
    return part.rest_pos + (j - turned) @ part.rest_rot.T, rot
