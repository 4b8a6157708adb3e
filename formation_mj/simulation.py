"""`Simulation`: the loop that the caller steps, one control period at a time.

    sim = Simulation("triangle_line", seeds=[0, 1, 2, 3])   # W = 4 worlds of one loop
    sample = sim.reset()
    while not sim.done:
        sample = sim.step({"f1": np.array([0.2, 0.0])})   # f1's command in every world; the rest run their laws
    results = sim.result()                                  # one RunResult per world

`runner.run` is this with no commands: reset, step until done, result. A robot whose law is
`external` (`controller = "external"`) gets its commands only from `step`, every step; any other
robot runs its scenario law unless `step` gives it a command, which then replaces the law's for
that step (the law still runs, so its state goes on). Either passes through the robot's input
limits and drive layer as a law's command does (docs/architecture.md, "One control step").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj import trajectory as layout
from formation_mj.control.base import COMMAND_KINDS, Command, accepted_shapes
from formation_mj.control.geometry import wrap
from formation_mj.control.laws.external import EXTERNAL
from formation_mj.outcome import RunResult, result_of, write_files, write_outputs
from formation_mj.plugins import load_entry_points
from formation_mj.prepare import Prepared, as_scenario, check_budget, make_world, with_overrides
from formation_mj.record.video import VideoSpec
from formation_mj.safety import Bodies, clearances
from formation_mj.scenario.schema import VIRTUAL_LEADER, Scenario
from formation_mj.sim.loop import Loop, loop_key
from formation_mj.sim.mujoco_plant import MujocoPlant, quiet_warnings
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.recording import formation_errors

# What `Sample` holds besides the recorded keys it shares with the trajectory (formation_mj/trajectory.py
# declares those, with their units): the axes gain a leading `W` (worlds).
SAMPLE_KEYS: tuple[str, ...] = ("t", "pose", "vel", "wheel_rate", "steer", "reference", "l", "psi", "l_d", "psi_d",
                                "distance_error", "bearing_error", "position_error", "slot", "tracking_error",
                                "robot_contacts", "obstacle_contacts", "min_clearance_m")
SAMPLE_ONLY: tuple[layout.Key, ...] = (
    layout.Key("leader_frame", ("R", 3), "float64", "m, m, rad",
               "each follower's pose in the frame of the robot (or virtual leader) it follows; NaN for leaders"),
    layout.Key("status", (), "str", "-", "ok, failed or interrupted"),
)


Paths = str | Path | Sequence[str | Path] | None  # one path, or one per world


class CommandError(ValueError):
    """A command given to `Simulation.step` that the robot cannot take; the message names the robot."""


@dataclass(frozen=True)
class Sample:
    """The worlds at one control instant, as arrays with a leading world axis (W, ...); robots in
    each world's scenario order, padded with NaN to the most robots of any world.

    `values[key]` for every key of `SAMPLE_KEYS` (shapes and units as the trajectory declares
    them, `unit(key)`) and of `SAMPLE_ONLY`; `names[j]` the robots of world j.
    """

    values: Mapping[str, np.ndarray]
    names: tuple[tuple[str, ...], ...]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.values[key]

    def __getattr__(self, key: str) -> np.ndarray:
        try:
            return self.values[key]
        except KeyError:
            raise AttributeError(key) from None

    @staticmethod
    def unit(key: str) -> str:
        """The unit of a key (formation_mj/trajectory.py, or `SAMPLE_ONLY`)."""
        declared = layout.declared(key) or next((k for k in SAMPLE_ONLY if k.name == key), None)
        if declared is None:
            raise KeyError(f"{key!r} is not a sample key; expected one of {', '.join(SAMPLE_KEYS)}")
        return declared.unit


class Simulation:
    """W worlds of one loop (scenarios of one plant, control period and duration), stepped by the caller.

    Args:
        scenarios: a `Scenario`, a scenario file or a shipped scenario's name, or a list of them.
        plant, duration: override every scenario's (as `run` does).
        open_ended: step past the duration until the caller stops (`done` only when every world has
            stopped); the records grow by the scenario's number of samples at a time, and each
            growth is checked against the run budget (docs/limits.md). The duration still shapes
            the references that depend on it.
        seed: the seed of a single world; seeds: one world per seed (of the one scenario given, or
            one seed per scenario given).
        threads: physics threads (results do not depend on it).
        progress: called with the simulated time after each step.
        on_start: called with each world's plant before the first step (the viewer attaches here).

    Raises:
        ScenarioError: a scenario is malformed; ValueError: the worlds cannot share one loop.
    """

    def __init__(self, scenarios: Scenario | str | Path | Sequence[Scenario | str | Path], *, plant: str | None = None,
                 seed: int | None = None, seeds: Sequence[int] | None = None, duration: float | None = None,
                 threads: int = 1, progress: Callable[[float], None] | None = None,
                 on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None, open_ended: bool = False):
        load_entry_points()  # laws of installed packages, as every entry of the API
        given = [scenarios] if isinstance(scenarios, Scenario | str | Path) else list(scenarios)
        scs = [as_scenario(s) for s in given]
        if seeds is not None:
            seeds = [int(s) for s in seeds]
            if len(scs) == 1:
                scs = scs * len(seeds)
            elif len(seeds) != len(scs):
                raise ValueError(f"{len(seeds)} seeds for {len(scs)} scenarios: expected one seed per scenario")
        elif seed is not None:
            seeds = [int(seed)] * len(scs)
        self.scenarios = [with_overrides(sc, plant, None if seeds is None else seeds[j], duration)
                          for j, sc in enumerate(scs)]
        if not self.scenarios:
            raise ValueError("a Simulation needs at least one scenario")
        for sc in self.scenarios:
            check_budget(sc, False)
        first = self.scenarios[0]
        for sc in self.scenarios[1:]:
            if loop_key(sc) != loop_key(first):
                raise ValueError(f"scenario {sc.name!r} cannot share a loop with {first.name!r}: the worlds of one "
                                 "Simulation need one plant, control period and duration")
        self.threads, self.progress, self.on_start, self.open_ended = threads, progress, on_start, open_ended
        self._loop: Loop | None = None
        self.wall_s = 0.0  # seconds spent stepping since the last reset

    # -- episode -------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Sample:
        """Every world from its start; with `seed`, world j runs with seed `seed + j` from now on
        (start jitter, noise and perturbations drawn anew). Returns the first sample."""
        if seed is not None:
            self.scenarios = [replace(sc, seed=int(seed) + j) for j, sc in enumerate(self.scenarios)]
        worlds, self._prepared = [], []
        offset = 0
        for sc in self.scenarios:
            world, prep, bodies = make_world(sc, offset)
            worlds.append(world)
            self._prepared.append((prep, bodies))
            offset += len(world.robots)
        self._loop = loop = Loop(worlds, progress=self.progress, threads=self.threads, open_ended=self.open_ended)
        if self.on_start is not None:
            for w in worlds:
                self.on_start(w.plant)
        self._external = [i for i, rb in enumerate(loop.robots) if rb.law.name == EXTERNAL]
        self.wall_s = 0.0
        loop.start()
        return self.observe()

    @property
    def loop(self) -> Loop:
        if self._loop is None:
            raise RuntimeError("call reset() before stepping or observing the Simulation")
        return self._loop

    @property
    def done(self) -> bool:
        """No step is left: the last control instant is recorded, or every world has stopped."""
        return self.loop.done

    @property
    def worlds(self) -> int:
        return len(self.scenarios)

    def step(self, commands: Mapping[str, Any] | None = None) -> Sample:
        """One control period; returns the sample at its end.

        `commands` by robot name: a `Command`, or the values of the robot's own command kind,
        (width,) in every world or (W, width) one row per world (a row of NaN: that world's robot
        runs its law); or by command kind: (W, R, width) arrays, a row of NaN where a robot takes
        none. A robot whose law is `external` needs one every step.

        Raises:
            CommandError: a command for an unknown robot, of a kind or shape its drive does not
                take, not finite, or missing for an external robot.
            RuntimeError: the Simulation is done (or was never reset).
        """
        loop = self.loop
        if loop.done:
            raise RuntimeError("the Simulation is done: call reset() to run it again")
        external = self._commands(commands or {})
        if loop.k == loop.capacity:  # an open-ended run's records grow by a chunk, within the budget
            for sc in self.scenarios:
                check_budget(replace(sc, duration=(loop.capacity + loop.n_steps) * loop.control_period), False)
        start = time.perf_counter()
        with quiet_warnings():
            loop.step(external or None)
        self.wall_s += time.perf_counter() - start
        return self.observe()

    def run(self) -> Simulation:
        """Every remaining step with the scenarios' laws alone (reset first if never reset).

        Raises:
            CommandError: a robot is `external` (it needs `step`'s commands).
            ValueError: the Simulation is open-ended (it has no end to run to).
        """
        if self.open_ended:
            raise ValueError("an open-ended Simulation has no end to run to: call step() until you stop")
        if self._loop is None:
            self.reset()
        loop = self.loop
        if self._external:
            rb = loop.robots[self._external[0]]
            raise CommandError(f"robot {rb.name!r} is external and needs a command every step: drive it with step()")
        start = time.perf_counter()
        with quiet_warnings():
            while not loop.done:
                loop.step()
        self.wall_s += time.perf_counter() - start
        return self

    @property
    def statuses(self) -> list[str]:
        """Each world's status: ok (running or finished), failed, or interrupted (another world's law
        failed without naming its robot and stopped the loop: run it again)."""
        return [w.status for w in self.loop.worlds]

    def result(self, out: Paths = None, *, rerun: Paths = None, video: Paths = None, video_spec: VideoSpec | None = None,
               worlds: Sequence[int] | None = None) -> list[RunResult]:
        """The `RunResult` of each world (of `worlds` only, if given), the samples recorded so far.
        Each of `out` (folders: metrics.json, trajectory.npz, the effective scenario.toml), `rerun`
        (.rrd recordings) and `video` (.mp4) names one path per world returned, and writes there
        what `run` writes."""
        loop = self.loop
        wall = self.wall_s / len(loop.worlds)  # each world's share of the loop's time
        results = [result_of(self.scenarios[j], res, loop.worlds[j].robots, *self._prepared[j], wall)
                   for j, res in enumerate(loop.results())
                   if worlds is None or j in worlds]
        folders, recordings, videos = (_per_world(p, len(results), what) for p, what in
                                       ((out, "output folders"), (rerun, "recordings"), (video, "videos")))
        for res, folder, recording, mp4 in zip(results, folders, recordings, videos, strict=True):
            if folder is not None:
                res.out = write_outputs(res, folder)
            write_files(res, rerun=recording, video=mp4, video_spec=video_spec)
        return results

    @property
    def prepared(self) -> list[Prepared]:
        """What was prepared for each world (compiled model, robot parameters, reference)."""
        self.loop  # noqa: B018 (raises before the first reset)
        return [p for p, _ in self._prepared]

    # -- commands ------------------------------------------------------------------------------
    def _commands(self, commands: Mapping[str, Any]) -> dict[int, np.ndarray]:
        """The commands as robot row -> values, each checked against its robot's drive."""
        loop = self.loop
        out: dict[int, np.ndarray] = {}
        for key, value in commands.items():
            if key in COMMAND_KINDS and not any(key in w.local for w in loop.worlds):
                self._by_kind(key, value, out)
            else:
                self._by_name(key, value, out)
        missing = [i for i in self._external if i not in out and loop.worlds[loop.world_of[i]].alive]
        if missing:
            i = missing[0]
            raise CommandError(f"robot {loop.robots[i].name!r} (world {int(loop.world_of[i])}) is external and needs "
                               f"a command every step; none given at step {loop.k}")
        return out

    def _by_name(self, name: str, value: Any, out: dict[int, np.ndarray]) -> None:
        loop = self.loop
        rows = [w.index[name] for w in loop.worlds if name in w.index]
        if not rows:
            known = sorted({n for w in loop.worlds for n in w.names})
            raise CommandError(f"no robot named {name!r}; expected one of {', '.join(known)}")
        kind = None
        if isinstance(value, Command):
            kind, value = value.kind, value.values
        values = np.asarray(value, float)
        if values.ndim == 1:
            values = np.broadcast_to(values, (len(rows), len(values)))
        if values.ndim != 2 or values.shape[0] != len(rows):
            raise CommandError(f"robot {name!r}: expected values of shape (width,) or ({len(rows)}, width), "
                               f"got shape {np.shape(value)}")
        for i, row in zip(rows, values, strict=True):
            if not np.isnan(row).all():
                out[i] = self._checked(i, kind, row)

    def _by_kind(self, kind: str, value: Any, out: dict[int, np.ndarray]) -> None:
        loop = self.loop
        values = np.asarray(value, float)
        most = max(len(w.robots) for w in loop.worlds)
        if values.ndim != 3 or values.shape[:2] != (len(loop.worlds), most):
            raise CommandError(f"{kind} commands: expected an array of shape ({len(loop.worlds)}, {most}, width), "
                               f"got shape {values.shape}")
        for w, block in zip(loop.worlds, values, strict=True):
            for local, row in enumerate(block[:len(w.robots)]):
                if not np.isnan(row).all():
                    out[w.offset + local] = self._checked(w.offset + local, kind, row)

    def _checked(self, i: int, kind: str | None, values: np.ndarray) -> np.ndarray:
        """Robot row i's command values, if its drive takes them this step; else `CommandError`."""
        loop = self.loop
        rb = loop.robots[i]
        group = next(g for g in loop.groups if i in g.robots)
        own = group.law.command_kind or None  # "" before a `StepLaws` law has learnt its kind
        where = f"robot {rb.name!r} (world {int(loop.world_of[i])})"
        if kind is not None and kind not in COMMAND_KINDS:
            raise CommandError(f"{where}: unknown command kind {kind!r}; expected one of {', '.join(COMMAND_KINDS)}")
        kind = kind or own
        if own and kind != own:
            raise CommandError(f"{where}: its drive takes {own} commands here (those of law {rb.law.name!r}), "
                               f"not {kind}")
        width = group.law.command_width
        if kind is None or values.shape not in accepted_shapes(rb.params).get(kind, ()) or \
                (width and values.shape != (width,)):
            raise CommandError(f"{where}: expected a {kind} command of {width} values, got shape {values.shape}")
        if not np.isfinite(values).all():
            raise CommandError(f"{where}: a non-finite {kind} command {values.tolist()}")
        return values

    # -- observation ---------------------------------------------------------------------------
    def observe(self) -> Sample:
        """The worlds now: the states the last step ended in (the trajectory's next sample)."""
        loop = self.loop
        truth, rates, steer, _ = loop.sensed
        k, period = loop.k, loop.control_period
        most = max(len(w.robots) for w in loop.worlds)
        wheels = rates.shape[1]
        per_robot = {"pose": 3, "vel": 3, "wheel_rate": wheels, "steer": 0, "l": 0, "psi": 0, "l_d": 0, "psi_d": 0,
                     "distance_error": 0, "bearing_error": 0, "position_error": 0, "slot": 2, "leader_frame": 3}
        W = len(loop.worlds)
        values: dict[str, np.ndarray] = {key: np.full((W, most, *((n,) if n else ())), np.nan)
                                         for key, n in per_robot.items()}
        values["t"] = np.full(W, k * period)
        values["reference"] = np.full((W, 3), np.nan)
        values["tracking_error"] = np.full(W, np.nan)
        values["status"] = np.array([w.status for w in loop.worlds])
        contacts = np.zeros((len(loop.worlds), 2), np.int64)
        if loop.mujoco:
            loop.contacts(contacts)
        values["robot_contacts"], values["obstacle_contacts"] = np.zeros(W, np.int64), np.zeros(W, np.int64)
        values["min_clearance_m"] = np.full(W, np.nan)
        for j, w in enumerate(loop.worlds):
            n, rows = len(w.robots), w.rows
            ref = loop.refs.at(loop.refs.of_world[j], k)
            own = {"pose": truth[None, rows, :3], "reference": np.full((1, 3), np.nan),
                   "l_d": loop.slots[None, rows, 0], "psi_d": loop.slots[None, rows, 1]}
            if ref is not None:
                own["reference"][0] = (ref.p[0], ref.p[1], ref.theta)
            for key in ("l", "psi", "distance_error", "bearing_error", "position_error"):
                own[key] = np.full((1, n), np.nan)
            own["slot"], own["tracking_error"] = np.full((1, n, 2), np.nan), np.full(1, np.nan)
            formation_errors(own, w.robots, w.local, w.leader)  # the metrics' own definitions
            for key in ("l", "psi", "l_d", "psi_d", "distance_error", "bearing_error", "position_error", "slot"):
                values[key][j, :n] = own[key][0]
            values["pose"][j, :n], values["vel"][j, :n] = truth[rows, :3], truth[rows, 3:6]
            values["wheel_rate"][j, :n], values["steer"][j, :n] = rates[rows], steer[rows]
            values["reference"][j], values["tracking_error"][j] = own["reference"][0], own["tracking_error"][0]
            values["leader_frame"][j, :n] = _leader_frame(w, truth[rows, :3], own["reference"][0])
            self._safety(j, truth[rows, :3], contacts if loop.mujoco else None, values)
        return Sample(values, tuple(tuple(w.names) for w in loop.worlds))

    def _safety(self, j: int, pose: np.ndarray, contacts: np.ndarray | None, values: dict[str, np.ndarray]) -> None:
        """World j's contacts now (MuJoCo's contact list, or overlapping footprints on the nominal
        plant, as the recorded run counts them) and its smallest footprint clearance."""
        bodies: Bodies = self._prepared[j][1]
        clear = clearances(pose[None], bodies)[0]
        values["min_clearance_m"][j] = np.nanmin(clear) if np.isfinite(clear).any() else np.nan
        if contacts is not None:
            values["robot_contacts"][j], values["obstacle_contacts"][j] = contacts[j]
        else:
            pairs = bodies.pairs()[clear < 0]
            robot = int(np.count_nonzero(pairs[:, 1] < bodies.n_robots))
            values["robot_contacts"][j], values["obstacle_contacts"][j] = robot, len(pairs) - robot


def _per_world(paths: Paths, n: int, what: str) -> list[str | Path | None]:
    """One path (or None) per world of `n`."""
    if paths is None:
        return [None] * n
    each = [paths] if isinstance(paths, str | Path) else list(paths)
    if len(each) != n:
        raise ValueError(f"{len(each)} {what} for {n} worlds: expected one per world")
    return list(each)


def _leader_frame(w: Any, pose: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(n, 3) each follower's pose in the frame of what it follows; NaN rows for leaders."""
    out = np.full((len(w.robots), 3), np.nan)
    for i, rb in enumerate(w.robots):
        if rb.follows is None:
            continue
        lead = reference if rb.follows == VIRTUAL_LEADER else pose[w.local[rb.follows]]
        c, s = np.cos(lead[2]), np.sin(lead[2])
        dx, dy = pose[i, 0] - lead[0], pose[i, 1] - lead[1]
        out[i] = c * dx + s * dy, -s * dx + c * dy, wrap(pose[i, 2] - lead[2])
    return out
