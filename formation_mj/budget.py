"""The one budget check: how much a request would simulate and store, against stated limits,
before anything is allocated, composed or stepped (docs/limits.md, "Budget").

A run steps `duration / timestep` physics steps for every robot and records one sample every
control period; its recorded arrays are allocated up front, so an impossible request must be
refused here, with its size and the limit, not discovered as a failed allocation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from formation_mj.scenario.errors import ScenarioError

MAX_ROBOTS = 2000  # robots in one scene (checked before the robot tables are parsed)
MAX_ROBOT_STEPS = 1e10  # physics steps x robots in one run: about 40 h at 15 us per robot-step
MAX_BATCH_ROBOT_STEPS = 1e11  # worlds (runs) x steps x robots in one compare / sweep / audit
MAX_RECORD_BYTES = 8 * 2**30  # a run's recorded arrays, held in memory until written
MAX_RERUN_BYTES = 4 * 2**30  # a rerun recording, estimated as the arrays it is made from

MAX_WHEELS = 4  # per-wheel columns are allocated for the widest robot
_FLOATS_PER_ROBOT = 29 + 4 * MAX_WHEELS  # pose, pos3, quat, vel, command, formation errors, slot, robot reference + per wheel
_BOOLS_PER_ROBOT = 3  # motor / input saturation, fallback
_FLOATS_PER_SAMPLE = 6  # t, reference (3), tracking error, and the contact counts


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def check_robot_count(n: int, key: str = "robots") -> None:
    """Refuse more than MAX_ROBOTS robots (before any robot is parsed or composed)."""
    if n > MAX_ROBOTS:
        raise ScenarioError(f"{n} robots requested; the limit is {MAX_ROBOTS} robots in one scene", key)


def record_bytes(samples: float, robots: int, diag_signals: int = 0) -> float:
    """Bytes of a run's recorded arrays: `samples` control instants of `robots` robots."""
    per_sample = 8 * (_FLOATS_PER_SAMPLE + diag_signals) + robots * (8 * _FLOATS_PER_ROBOT + _BOOLS_PER_ROBOT)
    return samples * per_sample


def check_run(duration: float, timestep: float, control_period: float, robots: int, *, diag_signals: int = 0,
              rerun: bool = False, key: str = "duration_s") -> None:
    """One run's control steps (at least one, a whole number), physics steps x robots, recorded
    arrays and (with `rerun`) recording size.

    Raises:
        ScenarioError: a limit is exceeded; the message gives the request's size and the limit.
    """
    check_whole_periods(duration, control_period, key)
    steps = duration / timestep  # float: 1e308 s is inf steps, never an OverflowError
    robot_steps = steps * robots
    if not robot_steps <= MAX_ROBOT_STEPS:
        raise ScenarioError(f"{duration:g} s at a {timestep:g} s timestep with {robots} robots is {robot_steps:.3g} "
                            f"robot-steps; the limit is {MAX_ROBOT_STEPS:.3g} per run", key)
    samples = math.floor(duration / control_period) + 1
    size = record_bytes(samples, robots, diag_signals)
    if size > MAX_RECORD_BYTES:
        raise ScenarioError(f"{samples} samples of {robots} robots need {_size(size)} of recorded arrays; the limit "
                            f"is {_size(MAX_RECORD_BYTES)} per run (shorten the run)", key)
    if rerun and size > MAX_RERUN_BYTES:
        raise ScenarioError(f"the rerun recording would be about {_size(size)}; the limit is {_size(MAX_RERUN_BYTES)} "
                            f"(shorten the run, or record without --rerun)", key)


def check_whole_periods(duration: float, control_period: float, key: str = "duration_s") -> None:
    """A run is a whole number of control periods, at least one: the loop steps
    round(duration / period) times, so any other duration would run a different length than asked
    (and be saved with the asked one), and one under half a period would run no step at all.

    Raises:
        ScenarioError: fewer than one period, or not a whole multiple of it (to 1e-9 relative).
    """
    ratio = duration / control_period
    if not math.isfinite(ratio):
        return  # an infinite request: the step budget below says how large it is
    n = round(ratio)
    if n < 1:
        raise ScenarioError(f"{duration:g} s is shorter than one control period ({control_period:g} s): expected at "
                            f"least {control_period:g} s", key)
    if abs(ratio - n) > 1e-9 * ratio:
        lo, hi = math.floor(ratio) * control_period, math.ceil(ratio) * control_period
        raise ScenarioError(f"{duration:g} s is not a whole number of control periods ({control_period:g} s): expected "
                            f"a multiple such as {lo:.10g} or {hi:.10g} s", key)


def check_batch(runs: Sequence[tuple[float, float, int]], key: str = "batch") -> None:
    """A batch's worlds x steps x robots: `runs` holds (duration, timestep, robots) of every run."""
    total = sum(d / dt * n for d, dt, n in runs)
    if not total <= MAX_BATCH_ROBOT_STEPS:
        raise ScenarioError(f"{len(runs)} runs are {total:.3g} robot-steps in all; the limit is "
                            f"{MAX_BATCH_ROBOT_STEPS:.3g} per batch", key)
