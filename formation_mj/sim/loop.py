"""The control loop, the same for both plants.

Each control step: sensors -> robot states -> (leader broadcast) -> laws -> input limits ->
drive layer -> plant; everything recorded into preallocated arrays (sim/recording.py). States are
gathered for all robots at once as arrays, and every law runs through one array interface
(`BatchLaw`): once per step for all the robots of one law, role and wheel count. A run that diverges, or a
law that raises or returns a bad command, stops with status `failed` and the reason; the
arrays up to that point are kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from formation_mj.control.base import (
    BatchObservation,
    Command,
    FormationSlot,
    LawFault,
    Observation,
    Obstacle,
    ReferenceSample,
    RobotState,
)
from formation_mj.control.reference import Reference
from formation_mj.scenario.schema import VIRTUAL_LEADER, Scenario
from formation_mj.sim.comm import Radio, Sensors
from formation_mj.sim.groups import DriveFailed, Group, Robot, attach_drives, build_groups, drive_mujoco
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.perturb import PhysicsEffects, cut_motors
from formation_mj.sim.recording import allocate, formation_errors, record_nominal_body, record_state
from formation_mj.sim.states import Others, StateList, StateMap, leader_state_from_reference, state_row

# independent random streams, one per option, so enabling one never changes another's draws
STREAM_UNCERTAINTY, STREAM_SENSORS, STREAM_RADIO = 1, 2, 3


class RunFailed(Exception):
    """Stops the loop; the message is the reason recorded in metrics.json."""


@dataclass
class LoopResult:
    status: str
    reason: str
    arrays: dict[str, np.ndarray]
    steps: int  # control steps completed (samples = steps + 1 unless failed at step 0)
    extra: dict = field(default_factory=dict)


class Loop:
    """Runs robots on a plant for a scenario's duration at its control period.

    Every law runs through its `BatchLaw` (`batch_law`: the law's own array form, or `StepLaws`
    calling each robot's `step`), once per step for each group of robots of one law class, role,
    wheel count and drive class; on MuJoCo the group's drives are one `Drive` too.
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
    ):
        self.scenario = scenario
        self.robots = list(robots)
        self.plant = plant
        self.mujoco = isinstance(plant, MujocoPlant)
        self.reference = reference
        self.obstacles = tuple(obstacles)
        self.control_period = scenario.control_period
        self.n_steps = round((duration or scenario.duration) / self.control_period)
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
        self._ref_table = self._reference_table()
        self._leader = next((i for i, r in enumerate(self.robots) if r.follows is None), None)
        self._options()
        self.groups = build_groups(self.robots, self._index, self.n_steps)
        if self.mujoco:
            attach_drives(self.groups, self.robots, plant)

    def _reference_table(self) -> dict | None:
        """The reference at every control instant, in one vectorised evaluation, where it has one."""
        if self.reference is None:
            return None
        try:
            return self.reference.sample_many(np.arange(self.n_steps + 1) * self.control_period)
        except Exception:  # a plugin's reference: sampled step by step, its error fails the run there
            return None

    def _options(self) -> None:
        """Sensors, radio, leader failure and physics effects of the scenario's options."""
        scenario, opts = self.scenario, self.scenario.options
        roles = ["leader" if r.follows is None else "follower" for r in self.robots]
        rng = lambda stream: np.random.default_rng([scenario.seed, stream])  # noqa: E731
        self.sensors = Sensors(opts.sensors, self._names, roles, rng(STREAM_SENSORS)) if opts.sensors else None
        self.radio = None
        if opts.communication is not None or opts.leader_failure is not None:
            links = {i: self._index[r.follows] for i, r in enumerate(self.robots)
                     if r.follows is not None and r.follows != VIRTUAL_LEADER}
            self.radio = Radio(links, opts.communication, opts.leader_failure, self._leader, self.control_period,
                               rng(STREAM_RADIO))
        self.failure = opts.leader_failure
        self.effects = None
        if self.mujoco and (opts.uncertainty or opts.disturbances or opts.faults or opts.wheel_loss):
            self.effects = PhysicsEffects(self.plant, opts, self._names, roles, rng(STREAM_UNCERTAINTY))

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> LoopResult:
        arrays = self.arrays = allocate(self.robots, self.n_steps, self.control_period)
        self._slot_log: list[tuple[int, np.ndarray]] = []
        self._contact_events: list[np.ndarray] = []  # (m, 4) rows: step k, body a, body b, depth
        status, reason = "ok", ""
        self._recorded = -1
        if self.effects is not None:
            self.effects.start()
        try:
            self._steps(arrays)
        except RunFailed as exc:
            status, reason = "failed", str(exc)
        recorded = self._recorded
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
        formation_errors(arrays, self.robots, self._index, self._leader)
        return LoopResult(status, reason, arrays, recorded)

    def _steps(self, arrays: dict) -> None:
        """Every control step: sense, control, record, drive, advance the plant."""
        period, prev = self.control_period, None
        for k in range(self.n_steps + 1):
            t = k * period
            truth, rates, steer = self.plant.state_arrays()
            measured = self.sensors.measure(truth) if self.sensors else truth
            rows = np.empty((len(truth), 8))
            rows[:, :6] = measured
            # accelerations: backward differences of the measured u and omega (0 at the first step)
            rows[:, 6:] = 0.0 if prev is None else (measured[:, 3:6:2] - prev[:, 3:6:2]) / period
            prev = measured
            states = StateList(rows, rates, steer, self.plant.time, self._wheels)
            self._apply_changes(k, t)
            try:
                ref = self._reference_at(k, t)
            except Exception as exc:  # a plugin's reference: fail this run, not the batch
                raise RunFailed(f"the reference raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}") from None
            received = self.radio.step(t, states) if self.radio is not None else None
            commands = self._control(k, t, states, ref, received)
            self._record(arrays, k, truth, rates, steer, ref)
            if self.radio is not None and self.radio.fallback:
                arrays["fallback_active"][k, list(self.radio.fallback)] = list(self.radio.fallback.values())
            self._recorded = k
            if k == self.n_steps:
                break
            self._advance(arrays, k, t, states, commands)
            if self.progress is not None:
                self.progress(t + period)

    def _advance(self, arrays: dict, k: int, t: float, states: StateList, commands: list[Command]) -> None:
        """Drive the plant through one control period; a diverged plant fails the run."""
        if self.mujoco:
            try:
                drive_mujoco(self.plant, self.groups, self.robots, arrays, k, states)
            except DriveFailed as exc:
                raise RunFailed(str(exc)) from None
            if self.failure is not None and self.failure.mode == "stop" and t + 1e-12 >= self.failure.t:
                cut_motors(self.plant, self._leader)
            if self.effects is not None:
                self.effects.before_step(t)
            self.plant.advance(self.control_period)
            arrays["torque_delivered"][k] = self.plant.all_delivered_torques()
            problem = self.plant.problem(self.scenario.arena_half_size)
        else:
            self.plant.advance(commands, self.control_period)
            problem = None if np.isfinite(self.plant.x).all() else "NaN or Inf in the nominal plant state"
        if problem:
            raise RunFailed(problem)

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

    # -- control -------------------------------------------------------------------------------
    def _control(self, k: int, t: float, states: StateList, ref: ReferenceSample | None,
                 received: dict[int, RobotState] | None) -> list[Command]:
        """Every law's command after input limits, into each group's `command`; for the nominal
        plant also as a `Command` per robot."""
        neighbours: list[StateMap] = []  # built once per step, by the first group that asks
        for g in self.groups:
            self._control_group(g, k, t, states, ref, received, neighbours)
        if self.mujoco:
            return []
        commands: list[Command] = [None] * len(self.robots)  # type: ignore[list-item]
        for g in self.groups:
            for j, i in enumerate(g.robots):
                commands[i] = Command(g.kind, g.command[j])
        return commands

    def _control_group(self, g: Group, k: int, t: float, states: StateList, ref: ReferenceSample | None,
                       received: dict[int, RobotState] | None, neighbours: list[StateMap]) -> None:
        idx, law = g.robots, g.law
        per_robot = lambda: self._observations(g, t, states, ref, received, neighbours)  # noqa: E731
        if g.followers:
            obs = BatchObservation(t, states.rows[idx], self._leader_rows(g, states, ref, t, received),
                                   self._slots[idx], per_robot=per_robot)
        else:
            obs = BatchObservation(t, states.rows[idx], reference=ref, per_robot=per_robot)
        try:
            if k == 0:
                law.reset(obs)
            values = np.asarray(law.step(obs), float)
            values = g.limit(values, self.arrays, k, self.robots)
            law.applied(values)
            diag = law.diagnostics()
        except LawFault as fault:
            raise RunFailed(self._fault_message(g, fault, k, t)) from None
        except Exception as exc:  # a law's bug must fail this run, not the batch
            robots = ", ".join(repr(self._names[i]) for i in idx)
            raise RunFailed(f"controller {g.name!r} of robots {robots} raised "
                            f"{type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}") from None
        for s, block in g.diag.items():
            if s in diag:
                block[k] = diag[s]
        g.command = values

    def _fault_message(self, g: Group, fault: LawFault, k: int, t: float) -> str:
        where = f"controller {g.name!r} of robot {self._names[g.robots[fault.row]]!r}"
        if fault.error is not None:
            exc = fault.error
            return f"{where} raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}"
        return f"{where} at step {k} (t = {t:.3f} s) returned {fault.returned}"

    def _observations(self, g: Group, t: float, states: StateList, ref: ReferenceSample | None,
                      received: dict[int, RobotState] | None, neighbours: list[StateMap]) -> list[Observation]:
        """Each robot's `Observation`, for laws that run robot by robot (`StepLaws`)."""
        if not neighbours:
            neighbours.append(StateMap(self._index, states))
        others, slots, out = neighbours[0], self._slot_map, []
        for i in g.robots:
            rb = self.robots[i]
            # views without the robot itself, built in O(1) per robot (100-robot scenes)
            out.append(Observation(
                t=t, own=states[i], goal=rb.slot if rb.follows is not None else ref,
                leader=self._leader_of(rb, states, ref, t, received),
                neighbours=Others(others, rb.name), neighbour_slots=Others(slots, rb.name),
                obstacles=self.obstacles, reference=self.reference if rb.follows is None else None,
            ))
        return out

    def _leader_of(self, rb: Robot, states: StateList, ref: ReferenceSample | None, t: float,
                   received: dict[int, RobotState] | None = None) -> RobotState | None:
        if rb.follows is None:
            return None
        if rb.follows == VIRTUAL_LEADER:
            return leader_state_from_reference(ref, t)
        if received is not None:
            return received[self._index[rb.name]]
        return states[self._index[rb.follows]]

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

    # -- drive and record ----------------------------------------------------------------------
    def _record(self, arrays: dict, k: int, truth: np.ndarray, rates: np.ndarray, steer: np.ndarray,
                ref: ReferenceSample | None) -> None:
        record_state(arrays, k, truth, rates, steer, ref)
        if not self.mujoco:
            record_nominal_body(arrays, k, truth, rates, self.control_period)
            return
        arrays["wheel_angle"][k] = self.plant.wheel_angles()
        arrays["pos3"][k], arrays["quat"][k] = self.plant.pos3, self.plant.quat
        touching = self.plant.chassis_contacts()
        if len(touching):
            robot_pair = touching[:, 1] < len(self.robots)
            arrays["robot_contacts"][k] = np.count_nonzero(robot_pair)
            arrays["obstacle_contacts"][k] = len(touching) - arrays["robot_contacts"][k]
            self._contact_events.append(np.column_stack([np.full(len(touching), k), touching]))
