"""The loop's groups of robots: which robots run one `BatchLaw` (`Group`), which share one `Drive`
(`Bank`: groups of one drive class, wheel count and holonomy whose commands have one kind), and
the drive layer's pass that turns their commands into motor voltages each control step."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from formation_mj.control.base import BatchLaw, Controller, FormationSlot, LawFault, batch_law
from formation_mj.metrics import channel_bounds
from formation_mj.params import RobotParams
from formation_mj.robots.drive import CommandRejected, Drive
from formation_mj.scenario.schema import Limits
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.states import StateList


def rows_of(idx: np.ndarray) -> slice | np.ndarray:
    """`idx` as a slice where its rows are consecutive: a view instead of a gathered copy, and a
    plain-slice write, in the per-step reads and records (about 4 us less each)."""
    if len(idx) and (np.diff(idx) == 1).all():
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class DriveFailed(Exception):
    """A robot's drive layer rejected its command; the message names the robot, `row` is its row."""

    def __init__(self, row: int, message: str):
        super().__init__(message)
        self.row = row


@dataclass
class Robot:
    """One robot's pieces in the loop."""

    name: str
    params: RobotParams
    law: Controller
    drive: Drive
    limits: Limits
    follows: str | None
    slot: FormationSlot | None = None
    command_kind: str = ""  # of the law's last command


@dataclass
class Group:
    """Robots whose laws run as one `BatchLaw`."""

    robots: np.ndarray  # (n,) robot indices, ascending
    law: BatchLaw
    name: str  # the law's registry name
    followers: bool
    leaders: np.ndarray  # (n,) index of the robot each follows; -1 for the virtual leader
    limits: list[Limits]
    diag: dict[str, np.ndarray] = field(default_factory=dict)  # signal -> (n_steps + 1, n)
    command: np.ndarray | None = None  # (n, width) after limits, this step
    others: np.ndarray | None = None  # (n, m) rows of the other robots of each row's world (`uses_neighbours`)
    kind: str = ""  # of `command`
    _bounds: dict[tuple[str, int], tuple[np.ndarray, np.ndarray] | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rows = rows_of(self.robots)

    def bounds(self, kind: str, width: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(low, high), each (n, width), command limits of the robots for this kind; None when
        none is finite."""
        key = (kind, width)
        if key not in self._bounds:
            inf = np.full(width, np.inf)
            b = np.array([b if (b := channel_bounds(kind, width, lim)) is not None else inf for lim in self.limits])
            self._bounds[key] = (-b, b) if np.isfinite(b).any() else None
        return self._bounds[key]

    def limit(self, values: np.ndarray, arrays: dict, k: int, robots: Sequence[Robot],
              stopped: np.ndarray | None = None) -> np.ndarray:
        """The law's block checked (shape, finite), cut to the robots' input limits and recorded.
        `stopped`: (rows,) robots of worlds that have stopped, whose commands are never applied:
        not checked (a frozen world's law must not fail the others), and zero."""
        idx, kind, width = self.robots, self.law.command_kind, self.law.command_width
        if values.shape != (len(idx), width):
            raise LawFault(0, returned=f"a {kind} command block of shape {values.shape}")
        if not math.isfinite(float(values.sum())):
            bad = ~np.isfinite(values).all(axis=1)
            live = bad if stopped is None else bad & ~stopped
            if live.any():
                j = int(np.nonzero(live)[0][0])
                raise LawFault(j, returned=f"a non-finite command {values[j].tolist()}")
            values = np.where(bad[:, None], 0.0, values)
        if kind != self.kind:  # `StepLaws` learns its kind from the first commands
            self.kind = kind
            for i in idx:
                robots[i].command_kind = kind
        bounds = self.bounds(kind, width)
        if bounds is not None:
            clipped = np.minimum(np.maximum(values, bounds[0]), bounds[1])  # np.clip, without its overhead
            arrays["input_saturated"][k, self.rows] = (clipped != values).any(axis=1)
            values = clipped
        arrays["command"][k, self.rows, :width] = values
        return values


def build_groups(robots: Sequence[Robot], leaders: Sequence[int], sees: Sequence[int], teams: Sequence[range],
                 n_steps: int) -> list[Group]:
    """Robots of one law class, role, wheel count, drive class, holonomy and team size, each group
    one `BatchLaw` (and, on MuJoCo, one `Drive`). `leaders`: the row each robot follows (-1: the
    reference, or none); `sees`: the reference a robot's law gets (-1: none), one group per
    reference; `teams`: the rows of each robot's world (a law's neighbours are the others there)."""
    keys: dict[tuple, list[int]] = {}
    for i, rb in enumerate(robots):
        key = (type(rb.law), rb.follows is not None, rb.params.n_wheels, type(rb.drive), rb.params.holonomic, sees[i],
               len(teams[i]))
        keys.setdefault(key, []).append(i)
    groups = []
    for (_cls, followers, *_drive), members in keys.items():
        rbs = [robots[i] for i in members]
        law = batch_law([rb.law for rb in rbs])
        group = Group(np.array(members), law, rbs[0].law.name, followers,
                      np.array([leaders[i] if followers else -1 for i in members]), [rb.limits for rb in rbs],
                      kind=law.command_kind)
        if law.uses_neighbours:
            group.others = np.array([[r for r in teams[i] if r != i] for i in members], int).reshape(len(members), -1)
        for s in rbs[0].law.signals:
            group.diag[s] = np.full((n_steps + 1, len(members)), np.nan)
        for rb in rbs:
            rb.command_kind = law.command_kind
        groups.append(group)
    return groups


@dataclass
class Bank:
    """Groups whose drives are one `Drive` (MuJoCo): one drive class, wheel count and holonomy,
    and laws of one fixed command kind and width (a `StepLaws` group, which learns its kind as it
    runs, is a bank of its own)."""

    groups: list[Group]
    robots: np.ndarray  # the groups' rows, group after group
    drive: Drive
    # (plant, the bank's rows on it, their (m, W) wheel actuator ids, steering servo ids or None):
    # where the voltages and angles go, one entry per run of rows of one world
    outputs: list[tuple[MujocoPlant, slice, np.ndarray, np.ndarray | None]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rows = rows_of(self.robots)

    def command(self) -> np.ndarray:
        # every group has stepped (set its `command`) before the drive pass reads it
        return cast(np.ndarray, self.groups[0].command) if len(self.groups) == 1 else \
            np.concatenate(cast(list[np.ndarray], [g.command for g in self.groups]))


def build_banks(groups: Sequence[Group], robots: Sequence[Robot], plant_of: Sequence[MujocoPlant],
                local: Sequence[int]) -> list[Bank]:
    """The groups' drives banked as one `Drive` per drive class, wheel count, holonomy and command;
    `plant_of` and `local` give each row's plant and its index there."""
    keys: dict[tuple, list[Group]] = {}
    for g in groups:
        first = robots[g.robots[0]]
        fixed = (g.law.command_kind, g.law.command_width) if g.kind else (id(g),)  # `StepLaws` has no kind before it runs
        keys.setdefault((type(first.drive), first.params.n_wheels, first.params.holonomic, *fixed), []).append(g)
    banks = []
    for members in keys.values():
        rows = np.concatenate([g.robots for g in members])
        drives = [robots[i].drive for i in rows]
        bank = Bank(members, rows, type(drives[0]).stack(drives))
        plants = [plant_of[i] for i in rows]
        start = 0
        for end in [*np.flatnonzero([a is not b for a, b in itertools.pairwise(plants)]) + 1, len(plants)]:
            plant, mine = plants[start], [local[i] for i in rows[start:end]]
            steer = np.array([plant.index[i].steer_actuator for i in mine]) if bank.drive.steer_command is not None \
                else None
            bank.outputs.append((plant, slice(start, end), plant.wheel_actuators[mine, :bank.drive.n_wheels], steer))
            start = end
        banks.append(bank)
    return banks


def drive_mujoco(banks: Sequence[Bank], robots: Sequence[Robot], arrays: dict, k: int, states: StateList) -> None:
    """Wheel torques and voltages of every robot for this step's commands, into the plants' controls.

    Raises:
        DriveFailed: a robot's drive cannot take its command.
    """
    for b in banks:
        idx, sel, drive = b.robots, b.rows, b.drive
        w = drive.n_wheels
        rates = states.rates[sel, :w]
        try:
            tau = drive.wheel_torques(b.groups[0].kind, b.command(), states.rows[sel], rates, states.steer[sel])
        except CommandRejected as exc:
            raise DriveFailed(int(idx[exc.row]), f"robot {robots[idx[exc.row]].name!r}: {exc}") from None
        volts = drive.motor_voltages(tau, rates)
        steer = drive.steer_command
        for plant, rows, actuators, servos in b.outputs:
            plant.ctrl[actuators] = volts[rows]
            if servos is not None:  # car-like robots: the servos' angle commands (NaN: hold the last)
                assert steer is not None  # a car-like drive sets its steering command
                send = ~np.isnan(steer[rows])
                plant.ctrl[servos[send]] = steer[rows][send]
        arrays["torque_request"][k, sel, :w] = tau
        arrays["voltage"][k, sel, :w] = volts
        arrays["motor_saturated"][k, sel] = drive.saturated
