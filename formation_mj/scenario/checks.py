"""Plausibility checks of a scenario that relate several of its values: a formation slot, the
formation changes, the leader's reference against the arena and the robots' speed limits
(docs/limits.md, "Plausibility bounds"). Each refuses with a `ScenarioError` naming the key."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from formation_mj.control.reference import Reference
from formation_mj.scenario.errors import ScenarioError

_CHUNK = 200_000  # reference samples evaluated at once
# the key a message names, the first present: what sets the reference's speed, or where it goes
_SPEED_KEYS = ("speed", "v", "period", "duration", "times")
_PLACE_KEYS = ("speed", "v", "radius", "center", "amplitude", "a", "points", "start")


def check_slot(l_d: float, real_leader: bool, key: str) -> None:
    """A follower of a robot needs l_d > 0: its slot is the point at distance l_d and bearing psi_d
    from the leader, and at l_d = 0 that point is the leader's own centre, where the bearing psi of
    the l-psi coordinates (atan2 of a zero vector) is undefined and the slot lies inside the
    leader's body. The virtual leader is a point without a body: a slot on it (l_d = 0) is allowed.
    """
    if real_leader and not l_d > 0.0:
        raise ScenarioError(f"l_d = {l_d:g} m puts the slot at the leader's centre (inside its body, bearing psi "
                            f"undefined): expected a distance > 0", key)


def check_changes_distinct(changes: Sequence[tuple[str, float]], key: str) -> None:
    """At most one formation change per robot and instant: two would leave the slot to their order."""
    seen: dict[tuple[str, float], int] = {}
    for i, (robot, t) in enumerate(changes):
        j = seen.setdefault((robot, t), i)
        if j != i:
            raise ScenarioError(f"{key}[{j}] and {key}[{i}] both change robot {robot!r} at t = {t:g} s: expected one "
                                f"change per robot and time", f"{key}[{i}]")


def _table_key(table: Mapping[str, Any] | None, *names: str) -> str:
    """`reference.<name>` for the first of `names` the table has, else `reference`."""
    return next((f"reference.{n}" for n in names if table and n in table), "reference")


def check_reference_in_arena(ref: Reference, table: Mapping[str, Any] | None, duration: float, period: float,
                             half: tuple[float, float]) -> None:
    """The reference path stays on the arena over the run, sampled every control period (the
    instants the leader is commanded): a path that leaves it is a unit or sign mistake in its keys."""
    hx, hy = half
    n = max(2, math.floor(duration / period + 1e-9) + 1)
    for start in range(0, n, _CHUNK):
        t = np.arange(start, min(start + _CHUNK, n)) * period
        with np.errstate(over="ignore", invalid="ignore"):  # a speed of 1e308: inf and nan are off the arena
            p = ref.sample_many(np.minimum(t, duration))["p"]
            inside = (np.abs(p[:, 0]) <= hx * (1 + 1e-9)) & (np.abs(p[:, 1]) <= hy * (1 + 1e-9))
        out = np.flatnonzero(~inside)
        if out.size:
            k = out[0]
            raise ScenarioError(f"the reference leaves the arena at t = {t[k]:g} s, at ({p[k, 0]:.4g}, {p[k, 1]:.4g}) "
                                f"m: expected |x| <= {hx:g} and |y| <= {hy:g} (arena.half_size_m) over the "
                                f"{duration:g} s run", _table_key(table, *_PLACE_KEYS))


def check_reference_speed(ref: Reference, table: Mapping[str, Any] | None, duration: float, rim_speed: float,
                          robot: str) -> None:
    """The reference's peak speed is at most `rim_speed`, the no-load speed at the wheel rim of the
    slowest robot `robot` (V_max / (N K) x r_w): in formation every robot moves at the reference's
    speed on a straight stretch, so a faster reference is one no robot of the scene can follow."""
    with np.errstate(over="ignore", invalid="ignore"):
        v, _ = ref.peak_speed(duration)
    if not v <= rim_speed:
        raise ScenarioError(f"the reference's peak speed {v:.4g} m/s is above the no-load speed of robot {robot!r}: "
                            f"expected at most {rim_speed:.3g} m/s", _table_key(table, *_SPEED_KEYS))
