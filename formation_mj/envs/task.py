"""The one mapping between a `Simulation` and the robots a learner drives (docs/environments.md):
which robots act, their action bounds, their observation vectors, rewards and episode ends.
`FollowerEnv`, `parallel_env`, the dm_env environment and `FollowerVectorEnv` all read it.

The agents' laws are replaced by `external` (formation_mj/control/laws/external.py), so their
commands come only from the learner; the other robots run their scenario laws. Every array here
has the worlds first (W, ...): a single environment is W = 1.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.control.geometry import wrap
from formation_mj.control.laws.external import EXTERNAL
from formation_mj.params import RobotParams
from formation_mj.prepare import as_scenario
from formation_mj.scenario.schema import VIRTUAL_LEADER, Limits, Scenario, parse_scenario
from formation_mj.simulation import Sample, Simulation

ACTIONS = ("velocity", "wheel_torque")
CLEARANCE_CAP_M = 1.0  # clearances beyond this are reported as this: nothing is near
COLLISION_PENALTY = 1.0  # default reward lost per control step in contact
CLEARANCE_COLUMN = -2  # the clearance's place in the observation vector (time_left is last)

# (reward function) sample, world, agent name, its observation -> reward of that step
RewardFn = Callable[[Sample, int, str, np.ndarray], float]


@dataclass(frozen=True)
class Field:
    """One block of an observation vector."""

    name: str
    width: int
    unit: str
    what: str
    angle: bool = False  # bounded to [-pi, pi]


def observation_fields(n_wheels: int) -> tuple[Field, ...]:
    """The observation layout of a robot with `n_wheels` driven wheels, in vector order."""
    return (
        Field("slot_error", 2, "m", "the slot minus the robot's tracked point (look-ahead point of a follower, "
              "origin of a leader), in the robot's body frame (x forward, y left)"),
        Field("leader_frame", 3, "m, m, rad", "the robot's pose in the frame of what it follows (its leader, the "
              "virtual leader; a leader: its reference)"),
        Field("formation_error", 2, "m, rad", "l - l_d and wrap(psi - psi_d) (0 where l_d = 0); a leader: its "
              "distance from its reference, 0"),
        Field("velocity", 3, "m/s, m/s, rad/s", "the robot's body-frame velocity (u, w, omega)"),
        Field("leader_velocity", 3, "m/s, m/s, rad/s", "the followed robot's body-frame velocity; the reference's "
              "(v, 0, omega) for the virtual leader and for a leader"),
        Field("wheel_rate", n_wheels, "rad/s", "the driven wheels' rates"),
        Field("steer", 1, "rad", "the steering angle (0 without steering)", angle=True),
        Field("clearance", 1, "m", f"the smallest footprint clearance to any other body, at most {CLEARANCE_CAP_M}"),
        Field("time_left", 1, "s", "the scenario's duration minus the time"),
    )


def observation_bounds(n_wheels: int, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation vector of `observation_fields(n_wheels)`."""
    low, high = [], []
    for f in observation_fields(n_wheels):
        lo, hi = np.full(f.width, -np.inf), np.full(f.width, np.inf)
        if f.name in ("leader_frame", "formation_error"):
            lo[-1], hi[-1] = -np.pi, np.pi
        elif f.angle:
            lo[:], hi[:] = -np.pi, np.pi
        elif f.name == "clearance":
            hi[:] = CLEARANCE_CAP_M
        elif f.name == "time_left":
            lo[:], hi[:] = 0.0, duration
        low.append(lo)
        high.append(hi)
    return np.concatenate(low), np.concatenate(high)


def action_bounds(params: RobotParams, limits: Limits, action: str) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of a robot's commands of kind `action`, from its compiled model.

    wheel_torque: the torque its motors deliver at rest, min(N K I_max, N K V_max / R) [N m].
    velocity: (v, omega), or (u, w, omega) for a holonomic robot: along each axis alone, the speed
    at which the fastest wheel reaches its no-load speed; a car-like robot's yaw rate is that of its
    full steering at top speed; the robot's scenario `limits` cap both [m/s, rad/s].
    """
    if action == "wheel_torque":
        torque = min(params.motor.torque_limit, params.motor.stall_torque)
        return np.full(params.n_wheels, -torque), np.full(params.n_wheels, torque)
    if action != "velocity":
        raise ValueError(f"unknown action {action!r}; expected one of {', '.join(ACTIONS)}")
    axes = (0, 1, 2) if params.holonomic else (0, 2)
    top = []
    for a in axes:
        rates = np.abs(params.rolling_rates(np.eye(3)[a]))
        top.append(params.max_wheel_speed / float(rates.max()) if rates.max() > 0 else np.inf)
    if params.carlike:
        top[-1] = top[0] * np.tan(params.steer_limit) / params.wheelbase
    caps = [limits.v_max] * (len(axes) - 1) + [limits.omega_max]
    high = np.minimum(np.array(top, float), caps)
    return -high, high


def select_agents(sc: Scenario, agents: str | Sequence[str]) -> list[str]:
    """The robots that act: "followers" (robots with `follows`), "all", or a list of names; every
    robot that is already `external` must be among them (nobody else commands it)."""
    names = [r.name for r in sc.robots]
    if agents == "followers":
        chosen = [r.name for r in sc.robots if r.follows is not None]
    elif agents == "all":
        chosen = names
    elif isinstance(agents, str):
        raise ValueError(f"agents: expected 'followers', 'all' or a list of robot names, got {agents!r}")
    else:
        chosen = list(agents)
        unknown = [a for a in chosen if a not in names]
        if unknown or len(set(chosen)) != len(chosen) or not chosen:
            raise ValueError(f"agents: expected distinct names of {', '.join(names)}, got {chosen}")
    left = [r.name for r in sc.robots if r.controller == EXTERNAL and r.name not in chosen]
    if left:
        raise ValueError(f"robot {left[0]!r} is external: name it among the agents, nobody else commands it")
    if not chosen:
        raise ValueError(f"scenario {sc.name!r} has no followers to act")
    return [n for n in names if n in chosen]  # scenario order


def external_scenario(sc: Scenario, agents: Sequence[str], action: str) -> Scenario:
    """The scenario with the agents' laws replaced by `external` commands of kind `action`."""
    if action not in ACTIONS:
        raise ValueError(f"unknown action {action!r}; expected one of {', '.join(ACTIONS)}")
    data = copy.deepcopy(dict(sc.data))
    for robot in data["robots"]:
        if robot["name"] in agents:
            robot["controller"], robot["gains"] = EXTERNAL, {"command": action}
    parsed = parse_scenario(data, name=sc.name, source=sc.source, text=sc.text)
    # what `run`'s overrides change on a parsed scenario (prepare.with_overrides) is kept
    return replace(parsed, plant=sc.plant, seed=sc.seed, duration=sc.duration, metrics_from=sc.metrics_from)


class Task:
    """The agents of W worlds of one scenario (one world per seed of `seeds`).

    Args:
        scenario: a `Scenario`, a scenario file or a shipped scenario's name.
        agents: "followers", "all" or a list of robot names (`select_agents`).
        action: "velocity" or "wheel_torque" (`action_bounds`).
        reward: replaces the default reward: called with (sample, world, agent, observation).
        collision_penalty: the default reward's cost of a step in contact.
        plant, duration, seeds, threads: as `Simulation`'s.
    """

    def __init__(self, scenario: Scenario | str | Path, agents: str | Sequence[str] = "followers",
                 action: str = "velocity", *, reward: RewardFn | None = None,
                 collision_penalty: float = COLLISION_PENALTY, plant: str | None = None, duration: float | None = None,
                 seeds: Sequence[int] | None = None, threads: int = 1):
        base = as_scenario(scenario)
        self.agents = select_agents(base, agents)
        self.action, self.reward_fn, self.collision_penalty = action, reward, float(collision_penalty)
        self.sim = Simulation(external_scenario(base, self.agents, action), plant=plant, duration=duration,
                              seeds=None if seeds is None else list(seeds), threads=threads)
        first = self.sim.scenarios[0]
        self.duration, self.period = first.duration, first.control_period
        self.names = [r.name for r in first.robots]
        self.local = {a: self.names.index(a) for a in self.agents}
        self.n_steps = round(self.duration / self.period)
        self._bind(self.sim.reset())

    @property
    def worlds(self) -> int:
        return self.sim.worlds

    def _bind(self, sample: Sample) -> None:
        """What the mapping needs of the compiled worlds: parameters and bounds."""
        prep = self.sim.prepared[0]
        sc = self.sim.scenarios[0]
        self.params = {a: prep.params[self.local[a]] for a in self.agents}
        self.spec = {a: sc.robot(a) for a in self.agents}
        self.action_bounds = {a: action_bounds(self.params[a], self.spec[a].limits, self.action) for a in self.agents}
        self.observation_bounds = {a: observation_bounds(self.params[a].n_wheels, self.duration) for a in self.agents}
        self.sample = sample

    # -- episode -------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, worlds: Sequence[int] | None = None) -> Sample:
        """Every world (or only those of `worlds`, which start again at their own time 0 while the
        others go on: `Simulation.reset(worlds=...)`) from its start; with `seed`, world j runs with
        seed `seed + j` as `Simulation.reset` says."""
        self.sample = self.sim.reset(seed=seed, worlds=None if worlds is None else list(worlds))
        return self.sample

    def step(self, actions: dict[str, np.ndarray]) -> Sample:
        """One control period with each agent's (W, width) actions, clipped to its action bounds."""
        commands = {}
        for a in self.agents:
            low, high = self.action_bounds[a]
            values = np.asarray(actions[a], float).reshape(self.worlds, len(low))
            commands[a] = np.clip(np.nan_to_num(values, nan=0.0), low, high)
        self.sample = self.sim.step(commands)
        return self.sample

    @property
    def t(self) -> np.ndarray:
        """(W,) each world's time in its episode [s] (a stopped world's: its last recorded instant)."""
        return self.sample.t

    @property
    def steps(self) -> np.ndarray:
        """(W,) the control steps each world has completed in its episode."""
        return np.rint(self.sample.t / self.period).astype(int)

    # -- what the agents see -------------------------------------------------------------------
    def observe(self) -> dict[str, np.ndarray]:
        """Each agent's (W, dim) observations of the last sample (`observation_fields`), within their bounds."""
        s = self.sample
        out = {}
        for a in self.agents:
            i, p, spec = self.local[a], self.params[a], self.spec[a]
            pose, vel = s.pose[:, i], s.vel[:, i]
            if spec.follows is None or spec.follows == VIRTUAL_LEADER:
                ref = self._references(s, i)
                lead_vel = np.column_stack([ref[:, 3], np.zeros(len(ref)), ref[:, 4]])
            else:
                lead_vel = s.vel[:, self.names.index(spec.follows)]
            if spec.follows is None:  # a leader: its reference is its slot
                err = ref[:, :2] - pose[:, :2]
                frame = _in_frame(pose, ref[:, :3])
                form = np.column_stack([np.hypot(*err.T), np.zeros(len(err))])
            else:
                look = pose[:, :2] + p.lookahead * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
                err, frame = s.slot[:, i] - look, s.leader_frame[:, i]
                form = np.column_stack([s.distance_error[:, i], np.nan_to_num(s.bearing_error[:, i])])
            c, sn = np.cos(pose[:, 2]), np.sin(pose[:, 2])
            body_err = np.column_stack([c * err[:, 0] + sn * err[:, 1], -sn * err[:, 0] + c * err[:, 1]])
            near = np.nan_to_num(s.clearance[:, i], nan=CLEARANCE_CAP_M)  # the Simulation's, the metrics' distance
            steer = np.nan_to_num(s.steer[:, i]) if p.steered else np.zeros(len(pose))
            obs = np.column_stack([body_err, frame, form, vel, lead_vel, s.wheel_rate[:, i, :p.n_wheels], steer,
                                   np.minimum(near, CLEARANCE_CAP_M), np.clip(self.duration - self.t, 0.0, self.duration)])
            low, high = self.observation_bounds[a]
            out[a] = np.clip(np.nan_to_num(obs), low, high)
        return out

    def _references(self, s: Sample, i: int) -> np.ndarray:
        """(W, 5) the reference robot i tracks (its own, else its world's) at each world's own time:
        x, y, theta, v, omega."""
        out = np.zeros((self.worlds, 5))
        name = self.names[i]
        for j, (sc, prep) in enumerate(zip(self.sim.scenarios, self.sim.prepared, strict=True)):
            ref = sc.robot_references.get(name, prep.reference)
            if ref is not None:
                r = ref.sample(float(self.t[j]))
                out[j] = r.p[0], r.p[1], r.theta, r.v, r.omega
        return out

    def contact(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each agent's (W,) flag: its footprint overlaps another body's (clearance < 0)."""
        return {a: o[:, CLEARANCE_COLUMN] < 0.0 for a, o in obs.items()}

    def rewards(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each agent's (W,) rewards: -|slot_error| [m] - `collision_penalty` in contact, or the user's."""
        s = self.sample
        out = {}
        touching = self.contact(obs)
        for a, o in obs.items():
            if self.reward_fn is not None:
                out[a] = np.array([float(self.reward_fn(s, j, a, o[j])) for j in range(self.worlds)])
            else:
                out[a] = -np.hypot(o[:, 0], o[:, 1]) - self.collision_penalty * touching[a]
        return out

    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """(terminated, truncated), each (W,): a world that failed (diverged, left the arena, a law
        failed) terminates; one at the scenario's duration, or interrupted by another's failure, is
        truncated."""
        s = self.sample
        failed = s.status == "failed"
        truncated = ~failed & ((self.steps >= self.n_steps) | (s.status == "interrupted"))
        return failed, truncated

    def info(self, obs: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        """Each agent's info of world 0..W-1 as arrays: time [s], slot error [m], contact."""
        touching = self.contact(obs)
        return {a: {"t": self.t.astype(float), "slot_error_m": np.hypot(o[:, 0], o[:, 1]), "contact": touching[a]}
                for a, o in obs.items()}


def _in_frame(pose: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(W, 3) poses in the frames (x, y, theta) of `frame`."""
    c, s = np.cos(frame[:, 2]), np.sin(frame[:, 2])
    dx, dy = pose[:, 0] - frame[:, 0], pose[:, 1] - frame[:, 1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, wrap(pose[:, 2] - frame[:, 2])])


def state_vector(sample: Sample, world: int) -> np.ndarray:
    """The whole world at once (PettingZoo's `state()`): every robot's pose and body velocity, then
    the reference pose; NaN (no reference) as 0."""
    return np.nan_to_num(np.concatenate([np.column_stack([sample.pose[world], sample.vel[world]]).ravel(),
                                         sample.reference[world]]))
