"""An environment's `render()`: the world's last recorded instant as a frame of the video module's
renderer (formation_mj/record/video.py, the top camera, its colours and lighting)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from formation_mj.record.video import INSTALL_HINT, VideoSpec, VideoUnavailable, robot_views
from formation_mj.simulation import Simulation


def render_world(sim: Simulation, world: int, size: Sequence[int]) -> np.ndarray:
    """(height, width, 3) uint8: world `world` of `sim` at its last recorded instant.

    Raises:
        VideoUnavailable: no OpenGL context can be made here (what to install, and that MUJOCO_GL
            must be set before formation_mj is first imported).
    """
    height, width = (int(v) for v in size)
    [res] = sim.result(worlds=[world])
    traj = res.trajectory
    if len(traj["t"]) == 0:  # just reset, nothing recorded yet
        traj = _start(traj, sim, world)
    k = len(traj["t"]) - 1
    try:
        frame, _, _ = robot_views(sim.prepared[world].model, traj, k, VideoSpec("top", width, height, 30))
    except VideoUnavailable:
        raise
    except Exception as exc:  # MuJoCo raises several types when no GL context can be made
        raise VideoUnavailable(f"render(): {INSTALL_HINT}; set MUJOCO_GL (egl, osmesa) before importing formation_mj "
                               f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: {type(exc).__name__}: {exc})") from None
    return np.ascontiguousarray(frame, dtype=np.uint8)


def _start(traj: dict[str, np.ndarray], sim: Simulation, world: int) -> dict[str, np.ndarray]:
    """A trajectory of one sample, the world as it starts (the chassis on the floor at its pose)."""
    sample = sim.observe()
    names = traj["robot_names"]
    pose, slot = sample.pose[world, :len(names)], sample.slot[world, :len(names)]
    half = 0.5 * pose[:, 2]
    quat = np.column_stack([np.cos(half), np.zeros((len(half), 2)), np.sin(half)])
    return {**traj, "t": np.zeros(1), "pos3": np.column_stack([pose[:, :2], np.zeros(len(pose))])[None],
            "quat": quat[None], "reference": sample.reference[world][None], "slot": slot[None],
            "wheel_angle": np.full((1, len(names), traj["wheel_angle"].shape[-1]), np.nan)}
