"""The control loop, the same for both plants.

Each control step: sensors -> robot states -> (leader broadcast) -> laws -> input limits ->
drive layer -> plant; everything recorded into preallocated arrays. States are gathered for all
robots at once as arrays; laws with a vectorised form run once for all their robots. A run that diverges, or a
law that raises or returns a bad command, stops with status `failed` and the reason; the
arrays up to that point are kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from formation_mj.control.base import (
    BatchLaw,
    BatchObservation,
    Command,
    Controller,
    FormationSlot,
    Observation,
    Obstacle,
    ReferenceSample,
    RobotState,
)
from formation_mj.control.geometry import wrap
from formation_mj.control.reference import Reference
from formation_mj.metrics import channel_bounds
from formation_mj.params import RobotParams
from formation_mj.robots.drive import Drive
from formation_mj.robots.drive_bank import DriveBank
from formation_mj.scenario.schema import VIRTUAL_LEADER, Limits, Scenario
from formation_mj.sim.comm import Radio, Sensors
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.perturb import PhysicsEffects, cut_motors
from formation_mj.sim.states import Others, StateList, StateMap, leader_state_from_reference, state_row
from formation_mj.trajectory import DIAG_PREFIX, allocate

# independent random streams, one per option, so enabling one never changes another's draws
STREAM_UNCERTAINTY, STREAM_SENSORS, STREAM_RADIO = 1, 2, 3


class RunFailed(Exception):
    """Stops the loop; the message is the reason recorded in metrics.json."""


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
    input_cut: bool = False  # did the last command hit a limit?

    shapes: dict[str, tuple[tuple[int, ...], ...]] = field(init=False)  # accepted command shapes by kind

    def __post_init__(self) -> None:
        body = ((2,), (3,)) if self.params.robot_type == "omni" else ((2,),)
        self.shapes = {"velocity": body, "acceleration": body, "wrench": body,
                       "wheel_torque": ((self.params.n_wheels,),), "drive_steer": ((2,),)}


@dataclass
class LoopResult:
    status: str
    reason: str
    arrays: dict[str, np.ndarray]
    steps: int  # control steps completed (samples = steps + 1 unless failed at step 0)
    extra: dict = field(default_factory=dict)


def clip_command(cmd: Command, limits: Limits) -> tuple[Command, bool]:
    """Apply the scenario's command limits; report whether anything was cut."""
    v = np.asarray(cmd.values, float)
    b = channel_bounds(cmd.kind, len(v), limits)
    if b is None or np.all(np.isinf(b)):
        return cmd, False
    clipped = np.clip(v, -b, b)
    cut = bool(np.any(clipped != v))
    return (Command(cmd.kind, clipped) if cut else cmd), cut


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
    bounds: np.ndarray | None  # (n, width) command limits; None when none is finite
    diag: dict[str, np.ndarray] = field(default_factory=dict)  # signal -> (n_steps + 1, n)
    command: np.ndarray | None = None  # (n, width) after limits, this step
    bankable: bool = False  # (v, omega) commands for plain `Drive`s: a `Bank` can take them
    bank: Bank | None = None  # where the commands go on MuJoCo (None: through each robot's Drive)
    bank_rows: slice = field(default_factory=lambda: slice(0))


class Loop:
    """Runs robots on a plant for a scenario's duration at its control period.

    Laws that have a `BatchLaw` (`Controller.batch`) run once per step for all their robots, on
    arrays, and on MuJoCo their unicycle velocity commands go through one `DriveBank`; every other
    law gets its own `Observation` and `step` call. Both give the same commands (tests).
    """

    def __init__(
        self,
        scenario: Scenario,
        robots: Sequence[Robot],
        plant: MujocoPlant | NominalPlant,
        reference: Reference | None,
        obstacles: Sequence[Obstacle] = (),
        *,
        duration: float | None = None,
        progress: Callable[[float], None] | None = None,
        batch: bool = True,
    ):
        self.scenario = scenario
        self.robots = list(robots)
        self.plant = plant
        self.mujoco = isinstance(plant, MujocoPlant)
        self.reference = reference
        self.obstacles = tuple(obstacles)
        self.period = scenario.control_period
        self.n_steps = round((duration or scenario.duration) / self.period)
        self.progress = progress
        self._names = [r.name for r in self.robots]
        self._index = {n: i for i, n in enumerate(self._names)}
        self._wheels = [r.params.n_wheels for r in self.robots]
        self._changes = list(scenario.formation_changes)
        self._slots = np.full((len(self.robots), 4), np.nan)  # l_d, psi_d, dl_d, dpsi_d of each follower
        self._slot_map = {rb.name: rb.slot for rb in self.robots if rb.slot is not None}  # the same, by name
        for i, rb in enumerate(self.robots):
            if rb.slot is not None:
                self._slots[i] = (rb.slot.l_d, rb.slot.psi_d, rb.slot.dl_d, rb.slot.dpsi_d)
        self._ref_table = None
        if reference is not None:
            # the reference at every control instant, in one vectorised evaluation
            try:
                self._ref_table = reference.sample_many(np.arange(self.n_steps + 1) * self.period)
            except Exception:  # a plugin's reference: sampled step by step, its error fails the run there
                self._ref_table = None
        opts = scenario.options
        roles = ["leader" if r.follows is None else "follower" for r in self.robots]
        rng = lambda stream: np.random.default_rng([scenario.seed, stream])  # noqa: E731
        self.sensors = Sensors(opts.sensors, self._names, roles, rng(STREAM_SENSORS)) if opts.sensors else None
        self.radio = None
        self._leader = next((i for i, r in enumerate(self.robots) if r.follows is None), None)
        if opts.communication is not None or opts.leader_failure is not None:
            links = {i: self._index[r.follows] for i, r in enumerate(self.robots)
                     if r.follows is not None and r.follows != VIRTUAL_LEADER}
            self.radio = Radio(links, opts.communication, opts.leader_failure, self._leader, self.period,
                               rng(STREAM_RADIO))
        self.failure = opts.leader_failure
        self.effects = None
        if self.mujoco and (opts.uncertainty or opts.disturbances or opts.faults or opts.wheel_loss):
            self.effects = PhysicsEffects(plant, opts, self._names, roles, rng(STREAM_UNCERTAINTY))
        self.groups, self.singles = self._batch_groups() if batch else ([], list(range(len(self.robots))))
        self.banks = self._banks()

    def _batch_groups(self) -> tuple[list[Group], list[int]]:
        """Robots of one law class, role and wheel count whose class defines `batch` itself (a
        subclass that overrides `step` only keeps the per-robot path)."""
        keys: dict[tuple, list[int]] = {}
        singles = []
        for i, rb in enumerate(self.robots):
            cls = type(rb.law)
            if "batch" in cls.__dict__:
                keys.setdefault((cls, rb.follows is not None, rb.params.n_wheels, type(rb.drive) is Drive), []).append(i)
            else:
                singles.append(i)
        groups = []
        for (cls, followers, _wheels, plain_drive), members in keys.items():
            law = cls.batch([self.robots[i].law for i in members])
            if law is None:
                singles += members
                continue
            rbs = [self.robots[i] for i in members]
            inf = np.full(law.width, np.inf)
            bounds = np.array([b if (b := channel_bounds(law.kind, law.width, rb.limits)) is not None else inf
                               for rb in rbs])
            group = Group(np.array(members), law, rbs[0].law.name, followers,
                          np.array([self._index.get(rb.follows, -1) if followers else -1 for rb in rbs]),
                          bounds if np.isfinite(bounds).any() else None)
            # a bank of drives takes unicycle velocity commands on plain `Drive`s
            group.bankable = plain_drive and law.kind == "velocity" and law.width == 2
            for s in rbs[0].law.signals:
                group.diag[s] = np.full((self.n_steps + 1, len(members)), np.nan)
            for rb in rbs:
                rb.command_kind = law.kind
            groups.append(group)
        return groups, sorted(singles)

    def _banks(self) -> list[Bank]:
        """One `Bank` per wheel count over every group that can use one (MuJoCo only)."""
        if not self.mujoco:
            return []
        by_wheels: dict[int, list[Group]] = {}
        for g in self.groups:
            if g.bankable:
                by_wheels.setdefault(self._wheels[g.robots[0]], []).append(g)
        banks = []
        for wheels, groups in by_wheels.items():
            idx = np.concatenate([g.robots for g in groups])
            bank = Bank(idx, DriveBank([self.robots[i].drive for i in idx]), self.plant.wheel_actuators[idx, :wheels],
                        np.zeros((len(idx), 2)))
            start = 0
            for g in groups:
                g.bank, g.bank_rows = bank, slice(start, start + len(g.robots))
                start += len(g.robots)
            banks.append(bank)
        return banks

    # -- recording -----------------------------------------------------------------------------
    def _allocate(self) -> dict[str, np.ndarray]:
        n = self.n_steps + 1
        arrays = allocate(n, len(self.robots), max(self._wheels), self.period)
        for rb in self.robots:
            for s in rb.law.signals:
                arrays[f"{DIAG_PREFIX}{rb.name}/{s}"] = np.full(n, np.nan)
        return arrays

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> LoopResult:
        arrays = self.arrays = self._allocate()
        self._slot_log: list[tuple[int, np.ndarray]] = []
        self._contact_events: list[np.ndarray] = []  # (m, 4) rows: step k, body a, body b, depth
        status, reason, k, recorded = "ok", "", 0, -1
        prev: np.ndarray | None = None
        if self.effects is not None:
            self.effects.start()
        try:
            for k in range(self.n_steps + 1):
                t = k * self.period
                truth, rates, steer = self.plant.state_arrays()
                measured = self.sensors.measure(truth) if self.sensors else truth
                rows = np.empty((len(truth), 8))
                rows[:, :6] = measured
                # accelerations: backward differences of the measured u and omega (0 at the first step)
                rows[:, 6:] = 0.0 if prev is None else (measured[:, 3:6:2] - prev[:, 3:6:2]) / self.period
                prev = measured
                states = StateList(rows, rates, steer, self.plant.time, self._wheels)
                self._apply_changes(k, t)
                try:
                    ref = self._reference_at(k, t)
                except Exception as exc:  # a plugin's reference: fail this run, not the batch
                    raise RunFailed(f"the reference raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}") from None
                received = self.radio.step(t, states) if self.radio is not None else None
                commands = self._control(k, t, states, ref, received)
                self._record(arrays, k, truth, rates, steer, ref, commands)
                if self.radio is not None and self.radio.fallback:
                    arrays["fallback_active"][k, list(self.radio.fallback)] = list(self.radio.fallback.values())
                recorded = k
                if k == self.n_steps:
                    break
                if self.mujoco:
                    self._drive_mujoco(arrays, k, states, commands)
                    if self.failure is not None and self.failure.mode == "stop" and t + 1e-12 >= self.failure.t:
                        cut_motors(self.plant, self._leader)
                    if self.effects is not None:
                        self.effects.before_step(t)
                    self.plant.advance(self.period)
                    arrays["torque_delivered"][k] = self.plant.all_delivered_torques()
                    problem = self.plant.problem(self.scenario.arena_half_size)
                else:
                    self.plant.advance(commands, self.period)
                    problem = None if np.isfinite(self.plant.x).all() else "NaN or Inf in the nominal plant state"
                if problem:
                    raise RunFailed(problem)
                if self.progress is not None:
                    self.progress(t + self.period)
        except RunFailed as exc:
            status, reason = "failed", str(exc)
        for start, slots in self._slot_log:
            arrays["l_d"][start:], arrays["psi_d"][start:] = slots[:, 0], slots[:, 1]
        for g in self.groups:
            for s, block in g.diag.items():
                for j, i in enumerate(g.robots):
                    arrays[f"diag/{self._names[i]}/{s}"] = block[:, j].copy()
        if status != "ok":
            keep = recorded + 1
            arrays = {key: (a[:keep] if a.ndim and a.shape[0] == self.n_steps + 1 else a) for key, a in arrays.items()}
        # after the cut above: the events are a list of their own, not one row per sample
        arrays["contact_events"] = np.concatenate([np.zeros((0, 4)), *self._contact_events])
        self._formation_errors(arrays)
        return LoopResult(status, reason, arrays, recorded)

    def _reference_at(self, k: int, t: float) -> ReferenceSample | None:
        if self._ref_table is None:
            return self.reference(t) if self.reference is not None else None
        r = self._ref_table
        return ReferenceSample(p=r["p"][k], dp=r["dp"][k], ddp=r["ddp"][k], theta=float(r["theta"][k]),
                               v=float(r["v"][k]), omega=float(r["omega"][k]), dv=float(r["dv"][k]),
                               domega=float(r["domega"][k]))

    def _apply_changes(self, k: int, t: float) -> None:
        changed = False
        while self._changes and self._changes[0].t <= t + 1e-12:
            c = self._changes.pop(0)
            i = self._index[c.robot]
            rb = self.robots[i]
            rb.slot = self._slot_map[rb.name] = FormationSlot(rb.slot.leader, c.l_d, c.psi_d)
            self._slots[i] = (c.l_d, c.psi_d, 0.0, 0.0)
            changed = True
        if changed or k == 0:
            # (l_d, psi_d) from step k on: recorded into the arrays after the run
            self._slot_log.append((k, self._slots[:, :2].copy()))

    def _leader_of(self, rb: Robot, states: StateList, ref: ReferenceSample | None, t: float,
                   received: dict[int, RobotState] | None = None) -> RobotState | None:
        if rb.follows is None:
            return None
        if rb.follows == VIRTUAL_LEADER:
            return leader_state_from_reference(ref, t)
        if received is not None:
            return received[self._index[rb.name]]
        return states[self._index[rb.follows]]

    def _control(self, k: int, t: float, states: StateList, ref: ReferenceSample | None,
                 received: dict[int, RobotState] | None) -> list[Command | None]:
        """Every law's command after input limits: a `Command` per robot, None for robots whose
        group drives through a bank (their commands are in `Group.command`)."""
        commands: list[Command | None] = [None] * len(self.robots)
        for g in self.groups:
            self._control_group(g, k, t, states, ref, received)
            if g.bank is None:
                for j, i in enumerate(g.robots):
                    commands[i] = Command(g.law.kind, g.command[j])
        if not self.singles:
            return commands
        neighbours = StateMap(self._index, states)
        slots = self._slot_map
        for i in self.singles:
            rb = self.robots[i]
            goal = rb.slot if rb.follows is not None else ref
            # views without the robot itself, built in O(1) per robot (100-robot scenes)
            obs = Observation(
                t=t, own=states[i], goal=goal, leader=self._leader_of(rb, states, ref, t, received),
                neighbours=Others(neighbours, rb.name), neighbour_slots=Others(slots, rb.name),
                obstacles=self.obstacles, reference=self.reference if rb.follows is None else None,
            )
            try:
                if k == 0:
                    rb.law.reset(obs)
                cmd = rb.law.step(obs)
            except Exception as exc:  # a law's bug must fail this run, not the batch
                raise RunFailed(f"controller {rb.law.name!r} of robot {rb.name!r} raised "
                                f"{type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}") from None
            self._check_command(rb, cmd, k, t)
            cmd, cut = clip_command(cmd, rb.limits)
            rb.input_cut = cut
            rb.command_kind = cmd.kind
            rb.law.applied(cmd)
            commands[i] = cmd
        return commands

    def _control_group(self, g: Group, k: int, t: float, states: StateList, ref: ReferenceSample | None,
                       received: dict[int, RobotState] | None) -> None:
        idx = g.robots
        own = states.rows[idx]
        if g.followers:
            obs = BatchObservation(t, own, self._leader_rows(g, states, ref, t, received), self._slots[idx])
        else:
            obs = BatchObservation(t, own, reference=ref)
        try:
            if k == 0:
                g.law.reset(obs)
            values = np.asarray(g.law.step(obs), float)
            diag = g.law.diagnostics()
        except Exception as exc:  # a law's bug must fail this run, not the batch
            robots = ", ".join(repr(self._names[i]) for i in idx)
            raise RunFailed(f"controller {g.name!r} of robots {robots} raised "
                            f"{type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}") from None
        where = lambda j: f"controller {g.name!r} of robot {self._names[idx[j]]!r} at step {k} (t = {t:.3f} s)"  # noqa: E731
        if values.shape != (len(idx), g.law.width):
            raise RunFailed(f"{where(0)} returned a {g.law.kind} command block of shape {values.shape}")
        if not math.isfinite(float(values.sum())):
            j = int(np.nonzero(~np.isfinite(values).all(axis=1))[0][0])
            raise RunFailed(f"{where(j)} returned a non-finite command {values[j].tolist()}")
        arrays = self.arrays
        if g.bounds is not None:
            clipped = np.clip(values, -g.bounds, g.bounds)
            arrays["input_saturated"][k, idx] = np.any(clipped != values, axis=1)
            values = clipped
        arrays["command"][k, idx, : g.law.width] = values
        for s, block in g.diag.items():
            if s in diag:
                block[k] = diag[s]
        g.command = values
        if g.bank is not None:
            g.bank.command[g.bank_rows] = values

    def _leader_rows(self, g: Group, states: StateList, ref: ReferenceSample | None, t: float,
                     received: dict[int, RobotState] | None) -> np.ndarray:
        """(n, 8) the followed robots' states as each follower of the group has them."""
        rows = states.rows[np.maximum(g.leaders, 0)]
        if received is None and g.leaders.min() >= 0:
            return rows
        for j in np.nonzero(g.leaders < 0)[0]:
            rows[j] = state_row(leader_state_from_reference(ref, t))
        if received is not None:
            for j in np.nonzero(g.leaders >= 0)[0]:
                rows[j] = state_row(received[g.robots[j]])
        return rows

    def _check_command(self, rb: Robot, cmd: object, k: int, t: float) -> None:
        values = cmd.values if isinstance(cmd, Command) else None
        if isinstance(values, np.ndarray) and values.shape in rb.shapes.get(cmd.kind, ()) and \
                math.isfinite(float(values.sum())):
            return  # the common case, checked cheaply every step
        where = f"controller {rb.law.name!r} of robot {rb.name!r} at step {k} (t = {t:.3f} s)"
        if not isinstance(cmd, Command):
            raise RunFailed(f"{where} returned {type(cmd).__name__}, not a Command")
        values = np.asarray(cmd.values)
        if values.shape not in rb.shapes.get(cmd.kind, ()):
            raise RunFailed(f"{where} returned a {cmd.kind} command of shape {values.shape}")
        if not np.all(np.isfinite(values)):
            raise RunFailed(f"{where} returned a non-finite command {values.tolist()}")

    def _drive_mujoco(self, arrays: dict, k: int, states: StateList, commands: list[Command | None]) -> None:
        for b in self.banks:
            idx, w = b.robots, b.actuators.shape[1]
            rates = states.rates[idx, :w]
            tau = b.drive.torques(b.command, states.rows[idx], rates)
            volts = b.drive.voltages(tau, rates)
            self.plant.data.ctrl[b.actuators] = volts
            arrays["torque_request"][k, idx, :w] = tau
            arrays["voltage"][k, idx, :w] = volts
            arrays["motor_saturated"][k, idx] = b.drive.saturated
        for i, cmd in enumerate(commands):
            if cmd is None:
                continue
            rb, s = self.robots[i], states[i]
            try:
                tau = rb.drive.torques(cmd, s)
            except ValueError as exc:
                raise RunFailed(f"robot {rb.name!r}: {exc}") from None
            volts = rb.drive.voltages(tau, s.wheel_rates)
            self.plant.apply_voltages(i, volts)
            steer = getattr(rb.drive, "steer_angle", None)  # car-like robots: the servo's angle command
            if steer is not None:
                self.plant.apply_steer(i, steer)
            w = rb.params.n_wheels
            arrays["torque_request"][k, i, :w] = tau
            arrays["voltage"][k, i, :w] = volts
            arrays["motor_saturated"][k, i] = rb.drive.saturated

    def _record(self, arrays: dict, k: int, truth: np.ndarray, rates: np.ndarray, steer: np.ndarray,
                ref: ReferenceSample | None, commands: list[Command | None]) -> None:
        arrays["pose"][k] = truth[:, :3]
        arrays["vel"][k] = truth[:, 3:6]
        arrays["steer"][k] = steer
        arrays["wheel_rate"][k] = rates
        if self.mujoco:
            arrays["wheel_angle"][k] = self.plant.wheel_angles()
            arrays["pos3"][k], arrays["quat"][k] = self.plant.pos3, self.plant.quat
            touching = self.plant.chassis_contacts()
            if len(touching):
                robot_pair = touching[:, 1] < len(self.robots)
                arrays["robot_contacts"][k] = np.count_nonzero(robot_pair)
                arrays["obstacle_contacts"][k] = len(touching) - arrays["robot_contacts"][k]
                self._contact_events.append(np.column_stack([np.full(len(touching), k), touching]))
        else:
            # the nominal model has no wheel state: the rolling angle, trapezoidal over the rates
            arrays["wheel_angle"][k] = np.where(np.isfinite(rates), 0.0, np.nan) if k == 0 else \
                arrays["wheel_angle"][k - 1] + 0.5 * self.period * (arrays["wheel_rate"][k - 1] + rates)
            arrays["pos3"][k, :, :2] = truth[:, :2]
            arrays["pos3"][k, :, 2] = 0.0
            half = truth[:, 2] / 2
            arrays["quat"][k] = 0.0
            arrays["quat"][k, :, 0], arrays["quat"][k, :, 3] = np.cos(half), np.sin(half)
        if ref is not None:
            arrays["reference"][k] = (ref.p[0], ref.p[1], ref.theta)
        for i in self.singles:
            rb, cmd = self.robots[i], commands[i]
            arrays["command"][k, i, : len(cmd.values)] = cmd.values
            arrays["input_saturated"][k, i] = rb.input_cut
            for name, value in rb.law.diagnostics().items():
                key = f"diag/{rb.name}/{name}"
                if key in arrays:
                    arrays[key][k] = value

    def _formation_errors(self, arrays: dict) -> None:
        """l, psi, slots and errors of every follower, and the leader's tracking error, from the
        recorded poses in one vectorised pass (the definitions of README "Metrics")."""
        pose, ref = arrays["pose"], arrays["reference"]
        if self._leader is not None:
            arrays["tracking_error"][:] = np.hypot(pose[:, self._leader, 0] - ref[:, 0], pose[:, self._leader, 1] - ref[:, 1])
        for i, rb in enumerate(self.robots):
            if rb.follows is None:
                continue
            lead = ref if rb.follows == VIRTUAL_LEADER else pose[:, self._index[rb.follows]]
            d = rb.params.lookahead
            me = pose[:, i]
            p = me[:, :2] + d * np.column_stack([np.cos(me[:, 2]), np.sin(me[:, 2])])
            rel = p - lead[:, :2]
            l = np.hypot(rel[:, 0], rel[:, 1])
            psi = wrap(np.arctan2(rel[:, 1], rel[:, 0]) - lead[:, 2])
            l_d, psi_d = arrays["l_d"][:, i], arrays["psi_d"][:, i]
            slot = lead[:, :2] + l_d[:, None] * np.column_stack([np.cos(lead[:, 2] + psi_d), np.sin(lead[:, 2] + psi_d)])
            arrays["l"][:, i], arrays["psi"][:, i] = l, psi
            arrays["distance_error"][:, i] = l - l_d
            # a slot on the leader itself (l_d = 0, seed 003's virtual leader) has no bearing
            arrays["bearing_error"][:, i] = np.where(l_d > 0, wrap(psi - psi_d), np.nan)
            arrays["slot"][:, i] = slot
            arrays["position_error"][:, i] = np.hypot(*(p - slot).T)
