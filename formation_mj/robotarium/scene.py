"""The formation-mj scenario of a Robotarium script: N external GTernal robots at their initial
poses, the obstacle segments as static walls, no leader, no reference and no arena walls."""

from __future__ import annotations

import math

import numpy as np

from formation_mj.robotarium.constants import Constants as C
from formation_mj.scenario.schema import Scenario, parse_scenario

WALL_THICKNESS = 0.002  # m: the segments of `obstacles` become boxes this thick (their faces 1 mm off the line)
WALL_HEIGHT = 0.1  # m: above the rangefinders and the chassis
ARENA_HALF_SIZE = (4.0, 3.0)  # m: the floor; far beyond BOUNDARIES, whose crossing is counted, not stopped
STEPS_PER_CHUNK = 300  # an open-ended run's records grow by this many steps at a time


def robot_names(n: int) -> list[str]:
    return [f"robot_{i}" for i in range(n)]


def walls(obstacles: np.ndarray | None) -> list[dict]:
    """Each finite segment [[x1, x2], [y1, y2]] of (M, 2, 2) as one thin box obstacle along it."""
    if obstacles is None:
        return []
    out = []
    for m, seg in enumerate(np.asarray(obstacles, float)):
        if not np.isfinite(seg).all():
            continue  # the original's default is one NaN segment: no obstacle
        (x1, x2), (y1, y2) = seg
        length = math.hypot(x2 - x1, y2 - y1)
        out.append({"name": f"wall_{m}", "shape": "box", "pos": [(x1 + x2) / 2, (y1 + y2) / 2],
                    "half_size": [max(length / 2, WALL_THICKNESS / 2), WALL_THICKNESS / 2],
                    "yaw": math.atan2(y2 - y1, x2 - x1), "height": WALL_HEIGHT})
    return out


def scenario(poses: np.ndarray, obstacles: np.ndarray | None, seed: int, timestep: float) -> Scenario:
    """The scenario whose control period is TIME_STEP, a whole number of physics steps `timestep`."""
    robots = [{"name": name, "type": "gternal", "pose": [float(x), float(y), math.atan2(math.sin(th), math.cos(th))],
               "controller": "external"}
              for name, (x, y, th) in zip(robot_names(poses.shape[1]), poses.T, strict=True)]
    data = {"description": "a Robotarium script on MuJoCo physics (formation_mj.robotarium)", "seed": seed,
            "duration_s": STEPS_PER_CHUNK * C.TIME_STEP, "timestep_s": timestep, "control_period_s": C.TIME_STEP,
            "arena": {"half_size_m": list(ARENA_HALF_SIZE)}, "robots": robots, "obstacles": walls(obstacles)}
    return parse_scenario(data, name="robotarium")
