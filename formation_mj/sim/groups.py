"""The loop's groups of robots: which robots run one `BatchLaw` (`Group`), which share one
`DriveBank` on MuJoCo (`Bank`), and the drive layer's pass that turns their commands into
motor voltages each control step."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from formation_mj.control.base import BatchLaw, Command, Controller, FormationSlot, LawFault, batch_law
from formation_mj.metrics import channel_bounds
from formation_mj.params import RobotParams
from formation_mj.robots.drive import Drive
from formation_mj.robots.drive_bank import DriveBank
from formation_mj.scenario.schema import Limits
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.states import StateList


class DriveFailed(Exception):
    """A robot's drive layer rejected its command; the message names the robot."""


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
class Bank:
    """Robots with one wheel count whose (v, omega) commands go through one `DriveBank` (MuJoCo)."""

    robots: np.ndarray  # (n,) robot indices
    drive: DriveBank
    actuators: np.ndarray  # (n, W) wheel actuator ids
    command: np.ndarray  # (n, 2) this step's commands, filled by the groups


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
    kind: str = ""  # of `command`
    bankable: bool = False  # (v, omega) commands for plain `Drive`s: a `Bank` can take them
    bank: Bank | None = None  # where the commands go on MuJoCo (None: through each robot's Drive)
    bank_rows: slice = field(default_factory=lambda: slice(0))
    _bounds: dict[tuple[str, int], np.ndarray | None] = field(default_factory=dict)

    def bounds(self, kind: str, width: int) -> np.ndarray | None:
        """(n, width) command limits of the robots for this kind; None when none is finite."""
        key = (kind, width)
        if key not in self._bounds:
            inf = np.full(width, np.inf)
            b = np.array([b if (b := channel_bounds(kind, width, lim)) is not None else inf for lim in self.limits])
            self._bounds[key] = b if np.isfinite(b).any() else None
        return self._bounds[key]

    def limit(self, values: np.ndarray, arrays: dict, k: int, robots: Sequence[Robot]) -> np.ndarray:
        """The law's block checked (shape, finite), cut to the robots' input limits and recorded."""
        idx, kind, width = self.robots, self.law.kind, self.law.width
        if values.shape != (len(idx), width):
            raise LawFault(0, returned=f"a {kind} command block of shape {values.shape}")
        if not math.isfinite(float(values.sum())):
            j = int(np.nonzero(~np.isfinite(values).all(axis=1))[0][0])
            raise LawFault(j, returned=f"a non-finite command {values[j].tolist()}")
        if kind != self.kind:  # `StepLaws` learns its kind from the first commands
            self.kind = kind
            for i in idx:
                robots[i].command_kind = kind
        bounds = self.bounds(kind, width)
        if bounds is not None:
            clipped = np.clip(values, -bounds, bounds)
            arrays["input_saturated"][k, idx] = np.any(clipped != values, axis=1)
            values = clipped
        arrays["command"][k, idx, :width] = values
        return values


def build_groups(robots: Sequence[Robot], index: dict[str, int], n_steps: int) -> list[Group]:
    """Robots of one law class, role, wheel count and drive type, each group one `BatchLaw`."""
    keys: dict[tuple, list[int]] = {}
    for i, rb in enumerate(robots):
        keys.setdefault((type(rb.law), rb.follows is not None, rb.params.n_wheels, type(rb.drive) is Drive),
                        []).append(i)
    groups = []
    for (_cls, followers, _wheels, plain_drive), members in keys.items():
        rbs = [robots[i] for i in members]
        law = batch_law([rb.law for rb in rbs])
        group = Group(np.array(members), law, rbs[0].law.name, followers,
                      np.array([index.get(rb.follows, -1) if followers else -1 for rb in rbs]),
                      [rb.limits for rb in rbs], kind=law.kind)
        # a bank of drives takes unicycle velocity commands on plain `Drive`s
        group.bankable = plain_drive and law.kind == "velocity" and law.width == 2
        for s in rbs[0].law.signals:
            group.diag[s] = np.full((n_steps + 1, len(members)), np.nan)
        for rb in rbs:
            rb.command_kind = law.kind
        groups.append(group)
    return groups


def build_banks(groups: Sequence[Group], robots: Sequence[Robot], plant: MujocoPlant) -> list[Bank]:
    """One `Bank` per wheel count over every group that can use one."""
    by_wheels: dict[int, list[Group]] = {}
    for g in groups:
        if g.bankable:
            by_wheels.setdefault(robots[g.robots[0]].params.n_wheels, []).append(g)
    banks = []
    for wheels, members in by_wheels.items():
        idx = np.concatenate([g.robots for g in members])
        bank = Bank(idx, DriveBank([robots[i].drive for i in idx]), plant.wheel_actuators[idx, :wheels],
                    np.zeros((len(idx), 2)))
        start = 0
        for g in members:
            g.bank, g.bank_rows = bank, slice(start, start + len(g.robots))
            start += len(g.robots)
        banks.append(bank)
    return banks


def drive_mujoco(plant: MujocoPlant, robots: Sequence[Robot], banks: Sequence[Bank], arrays: dict, k: int,
                 states: StateList, commands: Sequence[Command | None]) -> None:
    """Wheel torques and voltages of every robot for this step's commands, into the plant's controls.

    Raises:
        DriveFailed: a robot's drive cannot take its command.
    """
    for b in banks:
        idx, w = b.robots, b.actuators.shape[1]
        rates = states.rates[idx, :w]
        tau = b.drive.torques(b.command, states.rows[idx], rates)
        volts = b.drive.voltages(tau, rates)
        plant.data.ctrl[b.actuators] = volts
        arrays["torque_request"][k, idx, :w] = tau
        arrays["voltage"][k, idx, :w] = volts
        arrays["motor_saturated"][k, idx] = b.drive.saturated
    for i, cmd in enumerate(commands):
        if cmd is None:
            continue
        rb, s = robots[i], states[i]
        try:
            tau = rb.drive.torques(cmd, s)
        except ValueError as exc:
            raise DriveFailed(f"robot {rb.name!r}: {exc}") from None
        volts = rb.drive.voltages(tau, s.wheel_rates)
        plant.apply_voltages(i, volts)
        steer = getattr(rb.drive, "steer_angle", None)  # car-like robots: the servo's angle command
        if steer is not None:
            plant.apply_steer(i, steer)
        w = rb.params.n_wheels
        arrays["torque_request"][k, i, :w] = tau
        arrays["voltage"][k, i, :w] = volts
        arrays["motor_saturated"][k, i] = rb.drive.saturated
