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
from formation_mj.sim.world import World

# What `Sample` holds besides the recorded keys it shares with the trajectory (formation_mj/trajectory.py
# declares those, with their units): the axes gain a leading `W` (worlds).
SAMPLE_KEYS: tuple[str, ...] = ("t", "pose", "vel", "wheel_rate", "steer", "reference", "l", "psi", "l_d", "psi_d",
                                "distance_error", "bearing_error", "position_error", "slot", "tracking_error",
                                "robot_contacts", "obstacle_contacts", "min_clearance_m")
SAMPLE_ONLY: tuple[layout.Key, ...] = (
    layout.Key("leader_frame", ("R", 3), "float64", "m, m, rad",
               "each follower's pose in the frame of the robot (or virtual leader) it follows; NaN for leaders"),
    layout.Key("status", (), "str", "-", "ok, failed or interrupted"),
    layout.Key("clearance", ("R",), "float64", "m",
               "each robot's smallest footprint clearance to any other body; NaN where it has none to touch"),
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
        # where each world runs: (its loop, its index there). All worlds share one loop until a reset
        # of some of them, which starts those in a loop of their own, at their own time 0 (`reset`)
        self._place: list[tuple[Loop, int]] = []
        self._loops: list[Loop] = []
        self._prepared: list[tuple[Prepared, Any]] = []
        self._external: list[tuple[int, int]] = []  # (world, robot) of every robot whose law is external
        self.wall_s = 0.0  # seconds spent stepping since the last reset

    # -- episode -------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, worlds: Sequence[int] | None = None) -> Sample:
        """Every world from its start, or only `worlds` (indices): those start a new episode at their
        own time 0, with their own reference sampling, while the others go on untouched. With `seed`,
        world j runs with seed `seed + j` from now on (start jitter, noise and perturbations drawn
        anew). Returns the sample after the reset.

        Raises:
            ValueError: a world index out of range, or `worlds` before the first full reset.
        """
        W = len(self.scenarios)
        if worlds is None:
            targets = list(range(W))
        else:
            targets = sorted({int(j) for j in worlds})
            bad = [j for j in targets if not 0 <= j < W]
            if bad:
                raise ValueError(f"reset(worlds=...): world {bad[0]} does not exist; expected indices 0..{W - 1}")
            if not self._place and targets:
                raise ValueError("reset(worlds=...) needs a first reset() of every world")
        if seed is not None:
            for j in targets:
                self.scenarios[j] = replace(self.scenarios[j], seed=int(seed) + j)
        if not targets:
            return self.observe()
        made, prepared, offset = [], [], 0
        for j in targets:
            world, prep, bodies = make_world(self.scenarios[j], offset)
            made.append(world)
            prepared.append((prep, bodies))
            offset += len(world.robots)
        loop = Loop(made, progress=self.progress, threads=self.threads, open_ended=self.open_ended)
        if self.on_start is not None:
            for w in made:
                self.on_start(w.plant)
        if worlds is None:
            self.wall_s = 0.0
        if not self._place:  # the first reset: every world is in this loop
            self._place, self._prepared = [(loop, j) for j in range(W)], list(prepared)
        for i, j in enumerate(targets):
            before, at = self._place[j]
            if before is not loop:  # the world leaves its loop: frozen there, never stepped again
                before.worlds[at].fail("", status="reset")
            self._place[j], self._prepared[j] = (loop, i), prepared[i]
        # a loop none of whose worlds is placed there any more is dropped
        placed = {id(lp) for lp, _ in self._place}
        for old in self._loops:
            if id(old) not in placed:
                old.close()
        self._loops = [lp for lp in self._loops if id(lp) in placed] + [loop]
        self._external = [(j, i) for j in range(W) for i, rb in enumerate(self._world(j).robots)
                          if rb.law.name == EXTERNAL]
        self._group_worlds()
        loop.start()
        return self.observe()

    def _group_worlds(self) -> None:
        """The worlds `observe` evaluates together: those with the same bodies (their clearances) and
        those of one formation (their errors), each group in one call."""
        alike: dict[tuple, list[int]] = {}
        for j, (_, b) in enumerate(self._prepared):
            key = b.names, b.kinds, tuple((f.vertices.tobytes(), f.radius) for f in b.footprints)
            alike.setdefault(key, []).append(j)
        self._alike = list(alike.values())
        formations: dict[tuple, list[int]] = {}
        for j in range(self.worlds):
            w = self._world(j)
            shape = tuple((rb.name, rb.follows, rb.params.lookahead) for rb in w.robots), w.leader
            formations.setdefault(shape, []).append(j)
        self._formations = list(formations.values())

    @property
    def loop(self) -> Loop:
        """The one loop of every world (until a reset of some worlds gives those a loop of their own)."""
        if not self._loops:
            raise RuntimeError("call reset() before stepping or observing the Simulation")
        if len(self._loops) > 1:
            raise RuntimeError("the worlds run in several loops since a reset of some of them")
        return self._loops[0]

    def _world(self, j: int) -> World:
        loop, i = self._placed(j)
        return loop.worlds[i]

    def _placed(self, j: int) -> tuple[Loop, int]:
        if not self._place:
            raise RuntimeError("call reset() before stepping or observing the Simulation")
        return self._place[j]

    @property
    def done(self) -> bool:
        """No step is left: every world's last control instant is recorded, or it has stopped."""
        self._placed(0)
        return all(lp.done for lp in self._loops)

    @property
    def worlds(self) -> int:
        return len(self.scenarios)

    def step(self, commands: Mapping[str, Any] | None = None) -> Sample:
        """One control period; returns the sample at its end.

        `commands` by robot name: a `Command`, or the values of the robot's own command kind,
        (width,) in every world or (W, width) one row per world (a row of NaN: that world's robot
        runs its law); or by command kind: (W, R, width) arrays, a row of NaN where a robot takes
        none. A robot whose law is `external` needs one every step. A world whose episode has ended
        (while others go on after a partial reset) is not stepped, and its commands are not used.

        Raises:
            CommandError: a command for an unknown robot, of a kind or shape its drive does not
                take, not finite, or missing for an external robot.
            RuntimeError: the Simulation is done (or was never reset).
        """
        if self.done:
            raise RuntimeError("the Simulation is done: call reset() to run it again")
        external = self._commands(commands or {})
        for loop in self._loops:
            if not loop.done and loop.k == loop.capacity:  # an open-ended run's records grow by a chunk
                for lp, i in self._place:
                    if lp is loop:
                        sc = lp.worlds[i].scenario
                        check_budget(replace(sc, duration=(loop.capacity + loop.n_steps) * loop.control_period), False)
        start = time.perf_counter()
        with quiet_warnings():
            for loop in self._loops:
                if not loop.done:
                    loop.step(external.get(id(loop)) or None)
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
        if not self._place:
            self.reset()
        if self._external:
            j, i = self._external[0]
            raise CommandError(f"robot {self._world(j).names[i]!r} is external and needs a command every step: "
                               "drive it with step()")
        start = time.perf_counter()
        with quiet_warnings():
            for loop in self._loops:
                while not loop.done:
                    loop.step()
        self.wall_s += time.perf_counter() - start
        return self

    @property
    def statuses(self) -> list[str]:
        """Each world's status: ok (running or finished), failed, or interrupted (another world's law
        failed without naming its robot and stopped the loop: run it again)."""
        return [self._world(j).status for j in range(self.worlds)]

    def result(self, out: Paths = None, *, rerun: Paths = None, video: Paths = None, video_spec: VideoSpec | None = None,
               worlds: Sequence[int] | None = None) -> list[RunResult]:
        """The `RunResult` of each world (of `worlds` only, if given), the samples recorded so far.
        Each of `out` (folders: metrics.json, trajectory.npz, the effective scenario.toml), `rerun`
        (.rrd recordings) and `video` (.mp4) names one path per world returned, and writes there
        what `run` writes."""
        wall = self.wall_s / self.worlds  # each world's share of the loops' time
        results = []
        for j in range(self.worlds) if worlds is None else worlds:
            loop, i = self._placed(j)
            results.append(result_of(self.scenarios[j], loop.result(i), loop.worlds[i].robots, *self._prepared[j],
                                     wall))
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
        self._placed(0)  # raises before the first reset
        return [p for p, _ in self._prepared]

    # -- commands ------------------------------------------------------------------------------
    def _commands(self, commands: Mapping[str, Any]) -> dict[int, dict[int, np.ndarray]]:
        """The commands as loop (its id) -> robot row there -> values, each checked against its
        robot's drive; a world that is not stepped any more takes none."""
        out: dict[int, dict[int, np.ndarray]] = {}
        names = {n for j in range(self.worlds) for n in self._world(j).names} if commands else set()
        for key, value in commands.items():
            if key in COMMAND_KINDS and key not in names:
                self._by_kind(key, value, out)
            else:
                self._by_name(key, value, out)
        for j, local in self._external:
            loop, i = self._placed(j)
            w = loop.worlds[i]
            if not loop.done and w.alive and w.offset + local not in out.get(id(loop), {}):
                raise CommandError(f"robot {w.names[local]!r} (world {j}) is external and needs a command every "
                                   f"step; none given at step {loop.k}")
        return out

    def _by_name(self, name: str, value: Any, out: dict[int, dict[int, np.ndarray]]) -> None:
        worlds = [j for j in range(self.worlds) if name in self._world(j).index]
        if not worlds:
            known = sorted({n for j in range(self.worlds) for n in self._world(j).names})
            raise CommandError(f"no robot named {name!r}; expected one of {', '.join(known)}")
        kind = None
        if isinstance(value, Command):
            kind, value = value.kind, value.values
        values = np.asarray(value, float)
        if values.ndim == 1:
            values = np.broadcast_to(values, (len(worlds), len(values)))
        if values.ndim != 2 or values.shape[0] != len(worlds):
            raise CommandError(f"robot {name!r}: expected values of shape (width,) or ({len(worlds)}, width), "
                               f"got shape {np.shape(value)}")
        for j, row in zip(worlds, values, strict=True):
            if not np.isnan(row).all():
                self._put(j, self._world(j).local[name], kind, row, out)

    def _by_kind(self, kind: str, value: Any, out: dict[int, dict[int, np.ndarray]]) -> None:
        values = np.asarray(value, float)
        most = max(len(self._world(j).robots) for j in range(self.worlds))
        if values.ndim != 3 or values.shape[:2] != (self.worlds, most):
            raise CommandError(f"{kind} commands: expected an array of shape ({self.worlds}, {most}, width), "
                               f"got shape {values.shape}")
        for j, block in enumerate(values):
            for local, row in enumerate(block[:len(self._world(j).robots)]):
                if not np.isnan(row).all():
                    self._put(j, local, kind, row, out)

    def _put(self, j: int, local: int, kind: str | None, values: np.ndarray,
             out: dict[int, dict[int, np.ndarray]]) -> None:
        """World j's robot `local` gets `values`, if its drive takes them; else `CommandError`."""
        loop, at = self._placed(j)
        i = loop.worlds[at].offset + local
        rb = loop.robots[i]
        group = next(g for g in loop.groups if i in g.robots)
        own = group.law.command_kind or None  # "" before a `StepLaws` law has learnt its kind
        where = f"robot {rb.name!r} (world {j})"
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
        out.setdefault(id(loop), {})[i] = values

    # -- observation ---------------------------------------------------------------------------
    def observe(self) -> Sample:
        """The worlds now: the states the last step ended in (the trajectory's next sample); each
        world at its own time (worlds reset apart run on their own clocks)."""
        W = self.worlds
        worlds = [self._world(j) for j in range(W)]
        most = max(len(w.robots) for w in worlds)
        wheels = max(lp.sensed[1].shape[1] for lp in self._loops)
        per_robot = {"pose": 3, "vel": 3, "wheel_rate": wheels, "steer": 0, "l": 0, "psi": 0, "l_d": 0, "psi_d": 0,
                     "distance_error": 0, "bearing_error": 0, "position_error": 0, "slot": 2, "leader_frame": 3}
        values: dict[str, np.ndarray] = {key: np.full((W, most, *((n,) if n else ())), np.nan)
                                         for key, n in per_robot.items()}
        # each world's own time: its loop's clock while it runs, its last recorded instant once stopped
        values["t"] = np.array([(lp.k if w.alive else max(w.recorded, 0)) * lp.control_period
                                for w, (lp, _) in zip(worlds, self._place, strict=True)])
        values["reference"] = np.full((W, 3), np.nan)
        values["tracking_error"] = np.full(W, np.nan)
        values["status"] = np.array([w.status for w in worlds])
        values["robot_contacts"], values["obstacle_contacts"] = np.zeros(W, np.int64), np.zeros(W, np.int64)
        values["min_clearance_m"] = np.full(W, np.nan)
        values["clearance"] = np.full((W, most), np.nan)
        contacts = {}
        for loop in self._loops:
            if loop.mujoco:
                contacts[id(loop)] = np.zeros((len(loop.worlds), 2), np.int64)
                loop.contacts(contacts[id(loop)])
        placed: list[tuple[np.ndarray, np.ndarray | None]] = []  # each world's poses and contact counts
        for j, w in enumerate(worlds):
            loop, i = self._placed(j)
            truth, rates, steer, _ = loop.sensed
            n, rows = len(w.robots), w.rows
            ref = loop.refs.at(loop.refs.of_world[i], loop.k)
            if ref is not None:
                values["reference"][j] = (ref.p[0], ref.p[1], ref.theta)
            values["l_d"][j, :n], values["psi_d"][j, :n] = loop.slots[rows, 0], loop.slots[rows, 1]
            values["pose"][j, :n], values["vel"][j, :n] = truth[rows, :3], truth[rows, 3:6]
            values["wheel_rate"][j, :n, :rates.shape[1]], values["steer"][j, :n] = rates[rows], steer[rows]
            values["leader_frame"][j, :n] = _leader_frame(w, truth[rows, :3], values["reference"][j])
            counts = contacts.get(id(loop))
            placed.append((truth[rows, :3], None if counts is None else counts[i]))
        for js in self._formations:  # the worlds of one formation: their errors in one evaluation
            first, m = worlds[js[0]], len(js)
            n = len(first.robots)
            own = {"pose": values["pose"][js, :n], "reference": values["reference"][js],
                   "l_d": values["l_d"][js, :n], "psi_d": values["psi_d"][js, :n],
                   "slot": np.full((m, n, 2), np.nan), "tracking_error": np.full(m, np.nan)}
            for key in ("l", "psi", "distance_error", "bearing_error", "position_error"):
                own[key] = np.full((m, n), np.nan)
            formation_errors(own, first.robots, first.local, first.leader)  # the metrics' own definitions
            for key in ("l", "psi", "distance_error", "bearing_error", "position_error", "slot"):
                values[key][js, :n] = own[key]
            values["tracking_error"][js] = own["tracking_error"]
        self._safety(placed, values)
        return Sample(values, tuple(tuple(w.names) for w in worlds))

    def _safety(self, placed: list[tuple[np.ndarray, np.ndarray | None]], values: dict[str, np.ndarray]) -> None:
        """Each world's contacts now (its MuJoCo robot and obstacle pair counts; None: overlapping
        footprints on the nominal plant, as the recorded run counts them) and its smallest footprint
        clearance; the worlds with the same bodies in one evaluation (it costs per pair, not per world)."""
        for js in self._alike:
            bodies: Bodies = self._prepared[js[0]][1]
            clear = clearances(np.stack([placed[j][0] for j in js]), bodies)
            pairs = bodies.pairs()
            for r in range(bodies.n_robots):  # each robot's pairs: the nearest of them
                mine = clear[:, (pairs[:, 0] == r) | (pairs[:, 1] == r)]
                if mine.shape[1]:
                    values["clearance"][js, r] = mine.min(axis=1)
            for j, row in zip(js, clear, strict=True):
                values["min_clearance_m"][j] = np.nanmin(row) if np.isfinite(row).any() else np.nan
                contacts = placed[j][1]
                if contacts is not None:
                    values["robot_contacts"][j], values["obstacle_contacts"][j] = contacts
                else:
                    pairs = bodies.pairs()[row < 0]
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
