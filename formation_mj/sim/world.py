"""One world of a batch: a scenario's robots on their own plant, with the random streams of its
options, its formation changes, its reference and its status. The loop (sim/loop.py) steps W
worlds side by side; a run alone is a batch of one world."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.control.base import FormationSlot, Obstacle, RobotState
from formation_mj.control.reference import Reference
from formation_mj.scenario.options import refuse_on_plant
from formation_mj.scenario.schema import VIRTUAL_LEADER, Scenario
from formation_mj.sim.comm import Radio, Sensors
from formation_mj.sim.groups import Robot
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.perturb import NominalEffects, PhysicsEffects
from formation_mj.sim.states import StateList

# independent random streams, one per option, so enabling one never changes another's draws
STREAM_UNCERTAINTY, STREAM_SENSORS, STREAM_RADIO = 1, 2, 3


class WorldStates(Sequence):
    """The `RobotState`s of one world's robots, out of the batch's `StateList`."""

    def __init__(self, states: StateList, offset: int, n: int):
        self._states, self._offset, self._n = states, offset, n

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: int) -> RobotState:  # type: ignore[override]
        return self._states[self._offset + i]


class World:
    """A scenario's robots, plant, reference and obstacles, and what the loop keeps of it.

    Attributes:
        offset: the row of its first robot in the batch's stacked robot rows.
        rows: slice of its robots' rows.
        status, reason: `ok`, `failed` (with the reason) or `interrupted` (the batch stopped for
            another world's law error before this one finished: the runner runs it again).
        recorded: the last control step recorded.
        alive: still stepped (a world whose physics diverged is frozen: its rows keep their last
            states until the batch ends, and nothing of them is recorded).
    """

    def __init__(self, scenario: Scenario, robots: Sequence[Robot], plant: MujocoPlant | NominalPlant,
                 reference: Reference | None, obstacles: Sequence[Obstacle] = (), *, offset: int = 0):
        self.scenario, self.robots, self.plant = scenario, list(robots), plant
        self.reference, self.obstacles = reference, tuple(obstacles)
        self.mujoco = isinstance(plant, MujocoPlant)
        self.offset, self.rows = offset, slice(offset, offset + len(self.robots))
        self.names = [r.name for r in self.robots]
        self.local = {n: i for i, n in enumerate(self.names)}  # name -> its index in this world
        self.index = {n: offset + i for i, n in enumerate(self.names)}  # name -> its row in the batch
        lead = scenario.leader  # the robot on the reference (robots without `follows` may be external)
        self.leader = self.local[lead.name] if lead is not None else None
        self.changes = list(scenario.formation_changes)
        self.slot_map = {rb.name: rb.slot for rb in self.robots if rb.slot is not None}
        self.slot_log: list[tuple[int, np.ndarray]] = []
        self.contact_events: list[np.ndarray] = []
        self.status, self.reason, self.recorded, self.alive = "ok", "", -1, True
        self._options()

    def leader_rows(self) -> list[int]:
        """Each robot's followed robot as a batch row; -1 for the reference and for leaders."""
        return [self.index[r.follows] if r.follows not in (None, VIRTUAL_LEADER) else -1 for r in self.robots]

    def _options(self) -> None:
        """Sensors, radio, leader failure and physics effects of the scenario's options."""
        scenario, opts = self.scenario, self.scenario.options
        roles = ["leader" if r.follows is None else "follower" for r in self.robots]
        rng = lambda stream: np.random.default_rng([scenario.seed, stream])  # noqa: E731
        self.sensors = Sensors(opts.sensors, self.names, roles, rng(STREAM_SENSORS)) if opts.sensors else None
        self.radio = None
        if opts.communication is not None or opts.leader_failure is not None:
            links = {i: self.local[r.follows] for i, r in enumerate(self.robots)
                     if r.follows is not None and r.follows != VIRTUAL_LEADER}
            self.radio = Radio(links, opts.communication, opts.leader_failure, self.leader, scenario.control_period,
                               rng(STREAM_RADIO))
        self.failure = opts.leader_failure
        self.effects: PhysicsEffects | NominalEffects | None = None
        plant = self.plant
        if isinstance(plant, MujocoPlant):  # self.mujoco
            if opts.uncertainty or opts.disturbances or opts.faults or opts.wheel_loss:
                self.effects = PhysicsEffects(plant, opts, self.names, roles, rng(STREAM_UNCERTAINTY))
        else:
            refuse_on_plant(opts, "nominal", scenario.source)  # never ignored
            if opts.uncertainty or opts.disturbances:
                self.effects = NominalEffects(plant, opts, self.names, roles, rng(STREAM_UNCERTAINTY))

    def apply_changes(self, k: int, t: float, slots: np.ndarray) -> None:
        """Formation changes due at step k into the batch's (rows, 4) `slots`; (l_d, psi_d) logged
        from step k on when they change (and at k = 0)."""
        changed = False
        while self.changes and self.changes[0].t <= t + 1e-12:
            c = self.changes.pop(0)
            i = self.local[c.robot]
            rb = self.robots[i]
            assert rb.slot is not None  # changes are of followers (scenario validation), which have slots
            rb.slot = self.slot_map[rb.name] = FormationSlot(rb.slot.leader, c.l_d, c.psi_d)
            slots[self.offset + i] = (c.l_d, c.psi_d, 0.0, 0.0)
            changed = True
        if changed or k == 0:
            self.slot_log.append((k, slots[self.rows, :2].copy()))

    def slot_rows(self) -> np.ndarray:
        """(n, 4) each robot's slot (l_d, psi_d, dl_d, dpsi_d); NaN for a robot without one."""
        return np.array([(r.slot.l_d, r.slot.psi_d, r.slot.dl_d, r.slot.dpsi_d) if r.slot is not None else (np.nan,) * 4
                         for r in self.robots], float).reshape(-1, 4)

    def fail(self, reason: str, status: str = "failed") -> None:
        self.status, self.reason, self.alive = status, reason, False


def radio_states(worlds: Sequence[World], t: float, states: StateList) -> dict[int, RobotState] | None:
    """The followed robots' states as each follower's radio has them, by batch row; None when no
    world has a radio."""
    received: dict[int, RobotState] | None = None
    for w in worlds:
        if w.radio is not None:
            got = w.radio.step(t, WorldStates(states, w.offset, len(w.robots)))
            received = received if received is not None else {}
            received.update({w.offset + i: s for i, s in got.items()})
    return received
