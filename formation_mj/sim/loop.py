"""The control loop, the same for both plants and for any number of worlds.

Each control step: sensors -> robot states -> (leader broadcast) -> laws -> input limits ->
drive layer -> plant; everything recorded into preallocated arrays (sim/recording.py). The loop
steps W worlds (sim/world.py) side by side: their robots' states are stacked into one set of
rows, and every law runs through one array interface (`BatchLaw`) once per step for all the
robots of one law, role, wheel count and drive class in all worlds, as the drive layer does.
A run alone is a batch of one world. A world that diverges stops alone (its rows are frozen); a
law that raises or returns a bad command fails its world, and the batch stops there for the runner
to run the other worlds again (`interrupted`). The arrays up to the failure are kept.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, cast

import numpy as np

from formation_mj import trajectory as layout
from formation_mj.control.base import Command, LawFault, ReferenceSample, RobotState
from formation_mj.control.laws.external import EXTERNAL
from formation_mj.sim.control import Rows, control_group, fault_message, filter_commands
from formation_mj.sim.groups import DriveFailed, Group, build_banks, build_groups, drive_mujoco
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.mujoco_worlds import MujocoWorlds
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.perturb import Disturbances, cut_motors
from formation_mj.sim.recording import LoopResult, grow, record_nominal_body, record_state, world_result
from formation_mj.sim.references import References
from formation_mj.sim.states import StateList, StateMap
from formation_mj.sim.world import World, radio_states

if TYPE_CHECKING:
    from formation_mj.scenario.schema import Scenario


def loop_key(sc: Scenario) -> tuple[str, float, int]:
    """What runs must share to be worlds of one loop: plant, control period, number of control steps.
    The one place this is decided (the runner groups by it, the Simulation and the loop check it)."""
    return sc.plant, sc.control_period, round(sc.duration / sc.control_period)


class RunFailed(Exception):
    """Stops the whole batch (every live world fails with this reason)."""


class WorldFault(Exception):
    """A law or drive error of one world; `world` is its index in the batch."""

    def __init__(self, world: int, reason: str):
        super().__init__(reason)
        self.world = world


class Loop:
    """Runs W worlds on their plants for their scenarios' duration at their control period.

    Every law runs through its `BatchLaw` (`batch_law`: the law's own array form, or `StepLaws`
    calling each robot's `step`), once per step for each group of robots (sim/groups.py) across
    the worlds; robots that see the leader reference are grouped per distinct reference. The
    worlds share the control period and the number of steps; physics runs on `threads` threads.
    """

    _prev: np.ndarray | None  # the measured rows of the step before (None before the first)

    def __init__(self, worlds: Sequence[World], *, progress: Callable[[float], None] | None = None, threads: int = 1,
                 open_ended: bool = False):
        self.worlds = list(worlds)
        first = self.worlds[0].scenario
        if any(loop_key(w.scenario) != loop_key(first) for w in self.worlds):
            raise ValueError("the worlds of one loop need one plant, control period and duration")
        self.control_period = first.control_period
        _, _, self.n_steps = loop_key(first)
        self.mujoco = self.worlds[0].mujoco
        # the MuJoCo plants (all or none: one plant per loop) read and checked as one set (sim/mujoco_worlds.py)
        self.plants = MujocoWorlds(cast("list[MujocoPlant]", [w.plant for w in self.worlds])) if self.mujoco else None
        self._noisy = any(w.sensors for w in self.worlds)
        effects = [w.effects for w in self.worlds if w.effects is not None]
        self._disturbances = Disturbances(effects) if any(e.options.disturbances for e in effects) else None
        self.sensed: tuple[np.ndarray, ...] = ()
        self.progress, self.threads = progress, max(1, threads)
        self.end = None if open_ended else self.n_steps  # the last control step; None: the caller stops
        self.robots = [rb for w in self.worlds for rb in w.robots]
        self.world_of = np.concatenate([np.full(len(w.robots), j) for j, w in enumerate(self.worlds)])
        self._arena = np.array([w.scenario.arena_half_size for w in self.worlds], float)[self.world_of]  # per row
        self._wheels = [r.params.n_wheels for r in self.robots]
        self.slots = np.concatenate([w.slot_rows() for w in self.worlds])  # l_d, psi_d, dl_d, dpsi_d of each follower
        self.refs = References(self.worlds, self.n_steps, self.control_period)
        leaders = [i for w in self.worlds for i in w.leader_rows()]
        # robots that see a reference are grouped per distinct reference; the others across worlds
        sees = [self.refs.of_row[i] if rb.follows is None else -1 for i, rb in enumerate(self.robots)]
        teams = [range(w.offset, w.offset + len(w.robots)) for w in self.worlds for _ in w.robots]
        self.groups = build_groups(self.robots, leaders, sees, teams, self.n_steps)
        self.rerun_alone = False  # a law raised without naming its robot: the runner runs each world alone
        worlds = [self.worlds[j] for j in self.world_of]
        self.banks = build_banks(self.groups, self.robots, cast("list[MujocoPlant]", [w.plant for w in worlds]),
                                 [i - w.offset for i, w in enumerate(worlds)]) if self.mujoco else []
        # the nominal plants take a `Command` per robot: its group and row there
        rows = {int(i): (g, j) for g in self.groups for j, i in enumerate(g.robots)}
        self._command_rows: list[tuple[Group, int]] = [rows[i] for i in range(len(self.robots))]

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> list[LoopResult]:
        """Every control step to the end; one result per world, in order."""
        self.start()
        while not self.done:
            self.step()
        return self.results()

    def start(self) -> None:
        """Before the first step: the arrays, the worlds' effects, the plants read at t = 0."""
        self.arrays = layout.allocate(self.n_steps + 1, len(self.robots), max(self._wheels), self.control_period)
        self._contacts = np.zeros((self.n_steps + 1, len(self.worlds), 2), np.int64)  # robot, obstacle pairs
        self.capacity = self.n_steps + 1  # samples allocated; an open-ended loop grows by as many again
        for w in self.worlds:
            if w.effects is not None:
                w.effects.start()
        if self.plants is not None:
            self.plants.read()
        # one pool for the run: starting threads every control step would cost more than it saves
        self._lanes = min(self.threads, len(self.worlds)) if self.mujoco else 1
        self._pool = ThreadPoolExecutor(self._lanes) if self._lanes > 1 else None
        self._rows = Rows(self.robots, self.worlds, self.world_of, self.refs, self.slots, self.arrays)
        self.k, self.done, self._prev = 0, False, None
        self._sense_states()

    def step(self, external: Mapping[int, np.ndarray] | None = None) -> None:
        """Control step k: formation changes, reference, laws (or `external` commands, by robot row,
        in place of the law's), record; then, before the last sample, drive and advance the plants
        one control period and sense the next states. A failure ends the batch as `run` reports it."""
        try:
            self._control_step(external)
            return
        except _AllStopped:
            pass
        except (RunFailed, WorldFault) as exc:  # a world's fault interrupts the others (the runner reruns them)
            self.rerun_alone = isinstance(exc, WorldFault) and exc.world < 0
            for j, w in enumerate(self.worlds):
                if w.alive:
                    failed = isinstance(exc, RunFailed) or j == exc.world
                    w.fail(str(exc), "failed") if failed else w.fail("", status="interrupted")
        except BaseException:
            self.close()
            raise
        self.close()

    def _grow(self) -> None:
        """An open-ended loop's records, one chunk (the scenario's samples) longer."""
        self._contacts = grow(self.arrays, self._contacts, self.groups, self.n_steps + 1, self.control_period)
        self.capacity += self.n_steps + 1

    def close(self) -> None:
        """No step is left: the threads are given back (the records stay)."""
        self.done, pool, self._pool = True, self._pool, None
        if pool is not None:
            pool.shutdown()

    def results(self) -> list[LoopResult]:
        """One result per world, in order (the samples recorded so far)."""
        return [self.result(j) for j in range(len(self.worlds))]

    def _control_step(self, external: Mapping[int, np.ndarray] | None) -> None:
        k, period = self.k, self.control_period
        t = k * period
        truth, rates, steer, _ = self.sensed
        states = self.states
        if k == self.capacity:
            self._grow()
        try:
            refs = [self.refs.at(j, k) for j in range(len(self.refs))]
        except Exception as exc:  # a plugin's reference: fail the run, not the batch
            reason = f"the reference raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}"
            if len(self.refs) > 1:  # not every world's: each runs again alone and finds out
                raise WorldFault(-1, reason) from None
            raise RunFailed(reason) from None
        received = radio_states(self.worlds, t, states)
        self._control(k, t, states, refs, received, external)
        self._record(self.arrays, k, truth, rates, steer, refs)
        if k == self.end:
            self.close()
            return
        self._advance(self.arrays, k, t, states)
        self.k = k + 1
        self._sense_states()
        if self.progress is not None:
            self.progress(t + period)

    def _sense_states(self) -> None:
        """The states the laws see at step k: measured rows with accelerations as backward
        differences of the measured u and omega (0 at the first step)."""
        truth, rates, steer, measured = self._sense()
        rows = np.empty((len(truth), 8))
        rows[:, :6] = measured
        prev = self._prev
        rows[:, 6:] = 0.0 if prev is None else (measured[:, 3:6:2] - prev[:, 3:6:2]) / self.control_period
        self._prev = measured
        self.states = StateList(rows, rates, steer, self._stamp(), self._wheels)
        for w in self.worlds:  # the slots of step k, as the laws and the observations see them
            w.apply_changes(self.k, self.k * self.control_period, self.slots)

    def _sense(self) -> tuple[np.ndarray, ...]:
        """(truth, rates, steer, measured) of every robot: the live worlds' plants now, a frozen
        world's last."""
        if self.plants is not None:  # self.mujoco
            truth, rates, steer = self.plants.state_arrays()
        else:
            parts = [w.plant.state_arrays() for w in self.worlds]
            truth, rates, steer = parts[0] if len(parts) == 1 else (np.concatenate(a) for a in zip(*parts, strict=True))
        measured = truth
        if self._noisy:
            measured = truth.copy()
            for w in self.worlds:
                if w.alive and w.sensors:
                    measured[w.rows] = w.sensors.measure(truth[w.rows])
        sensed = truth, rates, steer, measured
        for w in self.worlds:
            if not w.alive:  # frozen: the state it had when it stopped
                for now, before in zip(sensed, self.sensed, strict=True):
                    now[w.rows] = before[w.rows]
        self.sensed = sensed
        return sensed

    def _live_rows(self) -> slice | np.ndarray:
        """The rows of the live worlds (all rows while every world runs)."""
        if all(w.alive for w in self.worlds):
            return slice(None)
        return np.concatenate([np.arange(w.rows.start, w.rows.stop) for w in self.worlds if w.alive])

    def _stamp(self) -> float:
        return next((w.plant.time for w in self.worlds if w.alive), 0.0)

    def _advance(self, arrays: dict, k: int, t: float, states: StateList) -> None:
        """Drive the plants through one control period; a diverged plant stops its world."""
        live = [w for w in self.worlds if w.alive]
        if self.mujoco:
            try:
                drive_mujoco(self.banks, self.robots, arrays, k, states)
            except DriveFailed as exc:
                raise WorldFault(int(self.world_of[exc.row]), str(exc)) from None
        for w in live:
            if self.mujoco and w.failure is not None and w.failure.mode == "stop" and t + 1e-12 >= w.failure.t:
                plant = w.plant
                assert isinstance(plant, MujocoPlant) and w.leader is not None  # self.mujoco; a leader fails
                cut_motors(plant, w.leader)
            if w.effects is not None:
                w.effects.before_step(t)
        if self._disturbances is not None:  # the loads of both plants, from one implementation
            self._disturbances.apply(t)
        if self.plants is not None:  # self.mujoco
            self._physics(live)
            self.plants.read()
            rows = self._live_rows()
            arrays["torque_delivered"][k, rows] = self.plants.delivered_torques()[rows]
            for w, problem in zip(self.worlds, self.plants.problems(self._arena), strict=True):
                if problem and w.alive:
                    w.fail(problem)
        else:
            for w in live:
                plant = w.plant
                assert isinstance(plant, NominalPlant)  # not self.mujoco
                # control_group has set every group's command (Group declares it optional)
                plant.advance([Command(g.kind, g.command[j])  # type: ignore[index]
                               for g, j in self._command_rows[w.offset:w.rows.stop]],
                              self.control_period, loads=getattr(w.effects, "loads", None))
                if not np.isfinite(plant.x).all():
                    w.fail("NaN or Inf in the nominal plant state")
        if not any(w.alive for w in self.worlds):
            raise _AllStopped

    def _physics(self, live: Sequence[World]) -> None:
        """mj_step over one control period in every live world; on threads the bindings release
        the GIL, and the worlds share nothing, so the result does not depend on the threads. Each
        thread steps one share of the worlds in turn: one task per thread and step."""
        if self._pool is None or len(live) == 1:
            self._advance_share(live)
            return
        shares = [live[i::self._lanes] for i in range(min(self._lanes, len(live)))]
        list(self._pool.map(self._advance_share, shares))

    def _advance_share(self, share: Sequence[World]) -> None:
        """mj_step over one control period in each world of one thread's share."""
        for w in share:
            plant = w.plant
            assert isinstance(plant, MujocoPlant)  # self.mujoco
            plant.advance(self.control_period)

    # -- control -------------------------------------------------------------------------------
    def _control(self, k: int, t: float, states: StateList, refs: list[ReferenceSample | None],
                 received: dict[int, RobotState] | None, external: Mapping[int, np.ndarray] | None) -> None:
        """Every law's command (or the external one) after input limits, into each group's `command`."""
        neighbours: dict[int, StateMap] = {}  # per world, built once per step by the first group that asks
        alive = [w.alive for w in self.worlds]
        self._rows.stopped = None if all(alive) else ~np.array(alive)[self.world_of]
        for g in self.groups:
            try:
                control_group(self._rows, g, k, t, states, refs, received, neighbours, external)
            except LawFault as fault:
                raise WorldFault(int(self.world_of[g.robots[fault.row]]), fault_message(self.robots, g, fault, k, t)) from None
            except Exception as exc:  # a law's bug must fail this run, not the batch
                names = ", ".join(repr(self.robots[i].name) for i in g.robots)
                reason = f"controller {g.name!r} of robots {names} raised {type(exc).__name__} at step {k} (t = {t:.3f} s): {exc}"
                if len(self.worlds) == 1:
                    raise RunFailed(reason) from None
                raise WorldFault(-1, reason) from None  # which world is unknown: the runner runs each alone
        filter_commands(self._rows, self.groups, k, states)

    # -- record --------------------------------------------------------------------------------
    def _record(self, arrays: dict, k: int, truth: np.ndarray, rates: np.ndarray, steer: np.ndarray,
                refs: list[ReferenceSample | None]) -> None:
        record_state(arrays, k, truth, rates, steer, refs[0])
        for w in self.worlds:
            if w.alive:
                w.recorded = k
                if w.radio is not None and w.radio.fallback:
                    arrays["fallback_active"][k, [w.offset + i for i in w.radio.fallback]] = list(w.radio.fallback.values())
        if self.plants is not None:  # self.mujoco
            live, plants = self._live_rows(), self.plants
            arrays["wheel_angle"][k, live] = plants.wheel_angles()[live]
            arrays["pos3"][k, live], arrays["quat"][k, live] = plants.pos3[live], plants.quat[live]
            touching = self.contacts(self._contacts[k])
            for w, pairs in zip(self.worlds, touching, strict=True):
                if len(pairs) and w.alive:
                    w.contact_events.append(np.column_stack([np.full(len(pairs), k), pairs]))
        if not self.mujoco:
            record_nominal_body(arrays, k, truth, rates, self.control_period)

    def contacts(self, counts: np.ndarray) -> list[np.ndarray]:
        """MuJoCo: each world's chassis pairs touching now (body a, body b, depth); its robot-robot and
        robot-static pair counts into the (W, 2) `counts` (zero rows stay zero: a fresh array)."""
        assert self.plants is not None  # MuJoCo only
        touching = self.plants.chassis_contacts()
        for j, (w, pairs) in enumerate(zip(self.worlds, touching, strict=True)):
            if len(pairs) and w.alive:
                robot_pair = np.count_nonzero(pairs[:, 1] < len(w.robots))
                counts[j] = robot_pair, len(pairs) - robot_pair
        return touching

    def result(self, j: int) -> LoopResult:
        """World j's arrays: its rows, its wheels, cut after its last recorded step."""
        refs, w = self.refs, self.worlds[j]
        leads = [i for i, rb in enumerate(w.robots) if rb.follows is None and rb.law.name != EXTERNAL]
        columns = {"reference": refs.column(refs.of_world[j], self.capacity)} if refs.of_world[j] != 0 else {}
        own = {i: refs.column(refs.of_row[w.offset + i], self.capacity) for i in leads}
        return world_result(w, self.arrays, self._contacts[:, j], self.groups, columns, own)


class _AllStopped(Exception):
    """Every world has stopped: nothing is left to step."""
