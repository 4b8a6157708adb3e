"""Gymnasium `FollowerEnv`: one follower of a scenario is the agent, the other robots run their
scenario laws under the same physics (docs/environments.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from formation_mj.envs.render import render_world
from formation_mj.envs.task import COLLISION_PENALTY, RewardFn, Task
from formation_mj.scenario.schema import Scenario
from formation_mj.simulation import Simulation


def box(bounds: tuple[np.ndarray, np.ndarray]) -> spaces.Box:
    low, high = bounds
    return spaces.Box(low.astype(np.float64), high.astype(np.float64), dtype=np.float64)


def first_follower(scenario: Scenario | str | Path) -> str:
    from formation_mj.prepare import as_scenario

    sc = as_scenario(scenario)
    follower = next((r.name for r in sc.robots if r.follows is not None), None)
    if follower is None:
        raise ValueError(f"scenario {sc.name!r} has no follower to be the agent")
    return follower


class FollowerEnv(gym.Env):
    """One follower of `scenario` driven by `step`'s actions; the others run their laws.

    Args:
        scenario: a `Scenario`, a scenario file or a shipped name (default triangle_line).
        agent: the follower that acts (default: the scenario's first follower; a leader may act too).
        action: "velocity" ((v, omega), or (u, w, omega) for a holonomic robot) or "wheel_torque"
            (one torque per driven wheel); the bounds are read from the compiled model.
        reward: replaces the default -|slot error| - collision_penalty in contact: called with
            (sample, world, agent, observation) after each step.
        plant, duration, seed: override the scenario's (`Simulation`).
        render_mode: None or "rgb_array" (`render_size` (height, width) pixels, the top camera).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, scenario: Scenario | str | Path = "triangle_line", agent: str | None = None,
                 action: str = "velocity", *, reward: RewardFn | None = None,
                 collision_penalty: float = COLLISION_PENALTY, plant: str | None = None, duration: float | None = None,
                 seed: int | None = None, render_mode: str | None = None, render_size: Sequence[int] = (480, 640)):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.agent = agent if agent is not None else first_follower(scenario)
        self.task = Task(scenario, [self.agent], action, reward=reward, collision_penalty=collision_penalty,
                         plant=plant, duration=duration, seeds=None if seed is None else [seed])
        self.observation_space = box(self.task.observation_bounds[self.agent])
        self.action_space = box(self.task.action_bounds[self.agent])
        self.render_mode, self.render_size = render_mode, tuple(render_size)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """The episode from its start; `seed` draws the scenario's randomness (start jitter, noise) anew."""
        super().reset(seed=seed)
        self.task.reset(seed)
        obs = self.task.observe()
        return obs[self.agent][0], _one(self.task.info(obs)[self.agent])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.task.step({self.agent: np.asarray(action, float)[None]})
        obs = self.task.observe()
        reward = self.task.rewards(obs)[self.agent][0]
        terminated, truncated = self.task.ends()
        return (obs[self.agent][0], float(reward), bool(terminated[0]), bool(truncated[0]),
                _one(self.task.info(obs)[self.agent]))

    def render(self) -> np.ndarray | None:
        """The world now (the last recorded instant) as an (height, width, 3) uint8 frame."""
        if self.render_mode is None:
            return None
        return render_world(self.task.sim, 0, self.render_size)

    @property
    def simulation(self) -> Simulation:
        """The `Simulation` underneath (its `result()` is the episode's trajectory and metrics)."""
        return self.task.sim


def _one(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """World 0's entries of an info of arrays, as Python scalars."""
    return {k: v[0].item() for k, v in info.items()}
