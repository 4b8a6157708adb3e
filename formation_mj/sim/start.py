"""Start poses of a run: the feasibility check, and the Monte Carlo start jitter (`[start_jitter]`).

The jitter is drawn from its own random stream of the run's seed (`STREAM_START`, beside the
streams of the other options in `sim/loop.py`), so switching it on changes no other option's
numbers, and a scenario without the table starts exactly at its printed poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.options import StartJitter, select
from formation_mj.scenario.schema import Scenario

STREAM_START = 4  # after STREAM_UNCERTAINTY, STREAM_SENSORS, STREAM_RADIO = 1, 2, 3

Pose = tuple[float, float, float]


def start_problem(scenario: Scenario, poses: Sequence[Pose], radii: Sequence[float]) -> tuple[int, str] | None:
    """(robot index, what is wrong) for the first robot that starts outside the arena, inside
    another robot or inside an obstacle (footprints as discs of `radii`); None when all is clear.

    Robot pairs are looked up in a grid of cells as wide as the largest robot's diameter, so only
    neighbouring cells are compared: linear in the robot count, not quadratic."""
    hx, hy = scenario.arena_half_size
    cell = 2.0 * max(radii, default=1.0)
    grid: dict[tuple[int, int], list[int]] = {}
    for i, ((x, y, _), ri) in enumerate(zip(poses, radii, strict=True)):
        name = scenario.robots[i].name
        if abs(x) + ri > hx or abs(y) + ri > hy:
            return i, f"robot {name!r} starts outside the arena (half size {hx} x {hy} m)"
        cx, cy = math.floor(x / cell), math.floor(y / cell)
        near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for j in grid.get((cx + dx, cy + dy), ())]
        for j in sorted(near):  # the first robot in file order
            gap = math.hypot(x - poses[j][0], y - poses[j][1]) - ri - radii[j]
            if gap < 0:
                return i, (f"robot {name!r} starts inside robot {scenario.robots[j].name!r} "
                           f"(overlap {-gap * 1000:.1f} mm)")
        grid.setdefault((cx, cy), []).append(i)
        for o in scenario.obstacles:
            if float(o.gap((x, y))) - ri < 0:
                return i, f"robot {name!r} starts inside obstacle {o.name!r}"
    return None


def _draw(jitter: StartJitter, rng: np.random.Generator, n: int) -> np.ndarray:
    scale = np.array([jitter.position, jitter.position, jitter.heading])
    if jitter.distribution == "normal":
        return rng.normal(0.0, 1.0, (n, 3)) * scale
    return rng.uniform(-1.0, 1.0, (n, 3)) * scale


def jittered_poses(scenario: Scenario, radii: Sequence[float]) -> list[Pose]:
    """The start poses of this run: the printed poses plus the `[start_jitter]` draw, redrawn
    while robots would overlap.

    Raises:
        ScenarioError: no clear start within `attempts` draws.
    """
    jitter = scenario.options.start_jitter
    printed = [r.pose for r in scenario.robots]
    if jitter is None:
        return printed
    names, roles = [r.name for r in scenario.robots], [r.role for r in scenario.robots]
    chosen = select(jitter.robots, names, roles)
    rng = np.random.default_rng([scenario.seed, STREAM_START])
    problem = None
    for _ in range(jitter.attempts):
        offsets = np.zeros((len(printed), 3))
        offsets[chosen] = _draw(jitter, rng, len(chosen))
        poses = [(p[0] + float(d[0]), p[1] + float(d[1]), p[2] + float(d[2])) for p, d in zip(printed, offsets, strict=True)]
        problem = start_problem(scenario, poses, radii)
        if problem is None:
            return poses
    last = problem[1] if problem is not None else "no draw"
    raise ScenarioError(f"no start without overlap in {jitter.attempts} draws (last: {last}); "
                        "expected a smaller position_m or robots placed farther apart", "start_jitter.position_m",
                        scenario.source)
