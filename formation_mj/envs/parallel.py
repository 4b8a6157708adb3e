"""PettingZoo `ParallelEnv`: several robots of a scenario act at once, the others run their laws
(docs/environments.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation_mj.envs.follower import box
from formation_mj.envs.render import render_world
from formation_mj.envs.task import COLLISION_PENALTY, RewardFn, Task, state_vector
from formation_mj.scenario.schema import Scenario


def parallel_env(scenario: Scenario | str | Path = "triangle_line", agents: str | Sequence[str] = "followers",
                 action: str = "velocity", **kwargs: Any) -> FormationParallelEnv:
    """The scenario's `agents` ("followers", "all" or a list of names) driven by `step`'s actions;
    `kwargs` as `FormationParallelEnv`'s."""
    return FormationParallelEnv(scenario, agents, action, **kwargs)


class FormationParallelEnv(ParallelEnv):
    """The agents of one world; every agent's observation, action and reward are `FollowerEnv`'s
    (formation_mj/envs/task.py). `state()` is every robot's pose and body velocity, then the
    reference pose: (6 R + 3,) [m, m, rad, m/s, m/s, rad/s]."""

    metadata = {"name": "formation_mj_v0", "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, scenario: Scenario | str | Path = "triangle_line", agents: str | Sequence[str] = "followers",
                 action: str = "velocity", *, reward: RewardFn | None = None,
                 collision_penalty: float = COLLISION_PENALTY, plant: str | None = None, duration: float | None = None,
                 seed: int | None = None, render_mode: str | None = None, render_size: Sequence[int] = (480, 640)):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.task = Task(scenario, agents, action, reward=reward, collision_penalty=collision_penalty, plant=plant,
                         duration=duration, seeds=None if seed is None else [seed])
        self.possible_agents = list(self.task.agents)
        self.agents: list[str] = []
        self._observation = {a: box(self.task.observation_bounds[a]) for a in self.possible_agents}
        self._action = {a: box(self.task.action_bounds[a]) for a in self.possible_agents}
        n = len(state_vector(self.task.sample, 0))
        self.state_space = spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.render_mode, self.render_size = render_mode, tuple(render_size)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._action[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self.task.reset(seed)
        self.agents = list(self.possible_agents)
        obs = self.task.observe()
        return _first(obs), {a: _one(i) for a, i in self.task.info(obs).items()}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        """Every live agent's action; a missing one is a KeyError naming it."""
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for agent {missing[0]!r}: every agent acts every step")
        self.task.step({a: np.asarray(actions[a], float)[None] for a in self.possible_agents})
        obs = self.task.observe()
        rewards = self.task.rewards(obs)
        terminated, truncated = (bool(f[0]) for f in self.task.ends())
        infos = {a: _one(i) for a, i in self.task.info(obs).items()}
        out = (_first(obs), {a: float(r[0]) for a, r in rewards.items()}, dict.fromkeys(self.agents, terminated),
               dict.fromkeys(self.agents, truncated), infos)
        if terminated or truncated:
            self.agents = []
        return out

    def state(self) -> np.ndarray:
        return state_vector(self.task.sample, 0)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        return render_world(self.task.sim, 0, self.render_size)

    def close(self) -> None:
        pass


def _first(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {a: o[0] for a, o in obs.items()}


def _one(info: dict[str, np.ndarray]) -> dict[str, Any]:
    return {k: v[0].item() for k, v in info.items()}
