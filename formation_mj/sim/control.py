"""One group's control step in the loop (sim/loop.py): its `BatchObservation`, its law, the input
limits and the diagnostics; and each robot's `Observation` for laws that run robot by robot."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from formation_mj.control.base import BatchObservation, LawFault, Observation, ReferenceSample, RobotState
from formation_mj.scenario.schema import VIRTUAL_LEADER
from formation_mj.sim.groups import Group
from formation_mj.sim.safety_filter import LoopFilter
from formation_mj.sim.states import Others, StateList, StateMap, leader_state_from_reference, state_row

if TYPE_CHECKING:
    from formation_mj.sim.groups import Robot
    from formation_mj.sim.references import References
    from formation_mj.sim.world import World


@dataclass
class Rows:
    """The batch's robot rows as the laws' step reads them: each row's robot and world, the
    references (the one each row tracks), the followers' slots (rows, 4) and the recorded arrays."""

    robots: Sequence[Robot]
    worlds: Sequence[World]
    world_of: np.ndarray
    refs: References
    slots: np.ndarray
    arrays: dict[str, np.ndarray]
    stopped: np.ndarray | None = None  # (rows,) rows of the worlds that have stopped; None while all run
    safety: LoopFilter | None = field(default=None, init=False)  # built at the first step


def control_group(loop: Rows, g: Group, k: int, t: float, states: StateList, refs: list[ReferenceSample | None],
                  received: dict[int, RobotState] | None, neighbours: dict[int, StateMap],
                  external: Mapping[int, np.ndarray] | None = None) -> None:
    """The group's commands of step k, after its robots' input limits, into `g.command`. `external`:
    commands by robot row that replace the law's for those rows (the law still runs, so its state
    and diagnostics go on; it is told the applied command).

    Raises:
        LawFault: the law of one robot failed (its row); any other exception is the law's bug.
    """
    idx, law = g.robots, g.law
    per_robot = lambda: observations(loop, g, t, states, refs, received, neighbours)  # noqa: E731
    others = {} if g.others is None else {"neighbours": states.rows[g.others], "neighbour_slots": loop.slots[g.others]}
    if g.followers:
        obs = BatchObservation(t, states.rows[idx], leader_rows(loop, g, states, refs, t, received),
                               loop.slots[idx], steer=states.steer[g.rows], per_robot=per_robot, **others)
    else:
        obs = BatchObservation(t, states.rows[idx], reference=reference_of(loop, idx[0], refs),
                               steer=states.steer[g.rows], per_robot=per_robot, **others)
    if k == 0:
        law.reset_rows(obs)
    values = np.asarray(law.step_rows(obs), float)
    if external:
        values = _with_external(values, idx, external)
    values = g.limit(values, loop.arrays, k, loop.robots, None if loop.stopped is None else loop.stopped[idx])
    law.applied_rows(values)
    diag = law.diagnostics_rows()
    for s, block in g.diag.items():
        if s in diag:
            block[k] = diag[s]
    g.command = values


def filter_commands(loop: Rows, groups: Sequence[Group], k: int, states: StateList) -> None:
    """The safety filter: after every group's input limits and before the drive, the commands of
    each world whose scenario asks for it pass its filter (sim/safety_filter.py); others untouched."""
    if loop.safety is None:
        loop.safety = LoopFilter(loop.worlds, groups, loop.worlds[0].scenario.control_period)
    if loop.safety.filters:
        loop.safety.apply(k, states, loop.arrays, loop.robots)


def fault_message(robots: Sequence[Robot], g: Group, fault: LawFault, k: int, t: float) -> str:
    """What went wrong with the law of one robot of group g at step k, naming law and robot."""
    where = f"controller {g.name!r} of robot {robots[g.robots[fault.row]].name!r}"
    if fault.error is not None:
        exc = fault.error
        return f"{where} raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}"
    return f"{where} at step {k} (t = {t:.3f} s) returned {fault.returned}"


def _with_external(values: np.ndarray, idx: np.ndarray, external: Mapping[int, np.ndarray]) -> np.ndarray:
    """The law's block with the rows that have an external command replaced by it."""
    mine = [(j, external[int(i)]) for j, i in enumerate(idx) if int(i) in external]
    if not mine:
        return values
    values = values.copy()
    for j, cmd in mine:
        values[j] = cmd
    return values


def observations(loop: Rows, g: Group, t: float, states: StateList, refs: list[ReferenceSample | None],
                 received: dict[int, RobotState] | None, neighbours: dict[int, StateMap]) -> list[Observation]:
    """Each robot's `Observation`, for laws that run robot by robot (`StepLaws`)."""
    out = []
    for i in g.robots:
        j = int(loop.world_of[i])
        w = loop.worlds[j]
        if j not in neighbours:
            neighbours[j] = StateMap(w.index, states)
        rb = loop.robots[i]
        ref = reference_of(loop, i, refs)
        # views without the robot itself, built in O(1) per robot (100-robot scenes); a leader's
        # goal is None in a world without a reference, which Observation.goal (control/base.py) omits
        out.append(Observation(
            t=t, own=states[i], goal=rb.slot if rb.follows is not None else ref,  # type: ignore[arg-type]
            leader=leader_state(loop, i, states, refs, t, received),
            neighbours=Others(neighbours[j], rb.name), neighbour_slots=Others(w.slot_map, rb.name),
            obstacles=w.obstacles, reference=loop.refs.refs[loop.refs.of_row[i]] if rb.follows is None else None,
        ))
    return out


def leader_rows(loop: Rows, g: Group, states: StateList, refs: list[ReferenceSample | None], t: float,
                received: dict[int, RobotState] | None) -> np.ndarray:
    """(n, 8) the followed robots' states as each follower of the group has them."""
    rows = states.rows[np.maximum(g.leaders, 0)]
    if received is None and g.leaders.min() >= 0:
        return rows
    for j in np.nonzero(g.leaders < 0)[0]:
        ref = reference_of(loop, g.robots[j], refs)
        assert ref is not None  # the followers of the virtual leader have its reference
        rows[j] = state_row(leader_state_from_reference(ref, t))
    if received is not None:
        for j in np.nonzero(g.leaders >= 0)[0]:
            got = received.get(int(g.robots[j]))
            if got is not None:
                rows[j] = state_row(got)
    return rows


def leader_state(loop: Rows, i: int, states: StateList, refs: list[ReferenceSample | None], t: float,
                 received: dict[int, RobotState] | None) -> RobotState | None:
    """The state robot row i follows, as it has it (its radio's copy where it has a radio)."""
    rb = loop.robots[i]
    if rb.follows is None:
        return None
    if rb.follows == VIRTUAL_LEADER:
        ref = reference_of(loop, i, refs)
        assert ref is not None  # the followers of the virtual leader have its reference
        return leader_state_from_reference(ref, t)
    if received is not None and i in received:
        return received[i]
    return states[loop.worlds[loop.world_of[i]].index[rb.follows]]


def reference_of(loop: Rows, i: int, refs: list[ReferenceSample | None]) -> ReferenceSample | None:
    """The reference sample robot row i tracks (its own, else its world's)."""
    return refs[loop.refs.of_row[i]]
