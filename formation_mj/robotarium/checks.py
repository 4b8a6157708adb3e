"""The original's checks, counted its way once per script step (before the wheel-speed threshold),
and formation-mj's physical contacts.

- robots_outside_boundaries: steps where any robot's centre is outside `BOUNDARIES`;
- robots_too_close: robot pairs, summed over steps, whose centres moved `COLLISION_OFFSET` forward
  are at most `COLLISION_DIAMETER` apart;
- exceeded_actuator_limits: steps where any commanded wheel speed exceeds `MAX_WHEEL_VELOCITY`;
- robot_contacts / obstacle_contacts: steps where robot chassis touch each other / a wall or
  obstacle (MuJoCo's contact list; on the nominal plant, overlapping collision circles).
"""

from __future__ import annotations

import numpy as np

from formation_mj.robotarium.constants import Constants, uni_to_diff

COUNTS = ("robots_outside_boundaries", "robots_too_close", "exceeded_actuator_limits", "robot_contacts",
          "obstacle_contacts")


def outside_boundaries(poses: np.ndarray) -> bool:
    """Whether any robot of (3, N) poses is outside `BOUNDARIES`."""
    b = Constants.BOUNDARIES
    x, y = poses[0], poses[1]
    return bool(np.any((x < b[0]) | (x > b[1]) | (y < b[2]) | (y > b[3])))


def too_close_pairs(poses: np.ndarray) -> int:
    """Pairs of robots whose offset collision circles overlap or touch."""
    centres = poses[:2] + Constants.COLLISION_OFFSET * np.vstack([np.cos(poses[2]), np.sin(poses[2])])
    gaps = np.linalg.norm(centres[:, :, None] - centres[:, None, :], axis=0)
    i, j = np.triu_indices(poses.shape[1], 1)
    return int(np.count_nonzero(gaps[i, j] <= Constants.COLLISION_DIAMETER))


def exceeds_actuators(velocities: np.ndarray) -> bool:
    """Whether any commanded wheel speed of (2, N) unicycle commands exceeds `MAX_WHEEL_VELOCITY`."""
    return bool(np.any(np.abs(uni_to_diff(velocities)) > Constants.MAX_WHEEL_VELOCITY))


def count_step(errors: dict[str, int], poses: np.ndarray, velocities: np.ndarray, contacts: tuple[int, int]) -> None:
    """Add one script step's findings to `errors` (keys of `COUNTS`, only those found)."""
    found = {"robots_outside_boundaries": int(outside_boundaries(poses)), "robots_too_close": too_close_pairs(poses),
             "exceeded_actuator_limits": int(exceeds_actuators(velocities)),
             "robot_contacts": int(contacts[0] > 0), "obstacle_contacts": int(contacts[1] > 0)}
    for key, n in found.items():
        if n:
            errors[key] = errors.get(key, 0) + n


def nominal_contacts(poses: np.ndarray, segments: np.ndarray) -> tuple[int, int]:
    """(robot pairs, robot-segment pairs) whose GTernal chassis circles (ROBOT_DIAMETER, centred
    CENTER_OFFSET ahead of the axle) overlap: the nominal plant's contacts, as it has no scene."""
    r = Constants.ROBOT_DIAMETER / 2
    centres = poses[:2] + Constants.CENTER_OFFSET * np.vstack([np.cos(poses[2]), np.sin(poses[2])])
    gaps = np.linalg.norm(centres[:, :, None] - centres[:, None, :], axis=0)
    i, j = np.triu_indices(poses.shape[1], 1)
    robots = int(np.count_nonzero(gaps[i, j] < 2 * r))
    walls = 0
    for (x1, x2), (y1, y2) in segments:
        a, d = np.array([[x1], [y1]]), np.array([[x2 - x1], [y2 - y1]])
        t = np.clip(((centres - a) * d).sum(0) / max(float((d * d).sum()), 1e-300), 0.0, 1.0)
        walls += int(np.count_nonzero(np.linalg.norm(centres - (a + t * d), axis=0) < r))
    return robots, walls
