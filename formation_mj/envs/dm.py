"""A `dm_env.Environment` for `FollowerEnv`'s task: one follower acts, the others run their laws
(docs/environments.md). Its specs are the Gymnasium spaces' bounds."""

from __future__ import annotations

from pathlib import Path

import dm_env
import numpy as np
from dm_env import specs

from formation_mj.envs.follower import first_follower
from formation_mj.envs.task import COLLISION_PENALTY, RewardFn, Task
from formation_mj.scenario.schema import Scenario


class FollowerDmEnv(dm_env.Environment):
    """`FollowerEnv` in dm_env's terms: a LAST step with discount 0 where the world failed, with
    discount 1 at the scenario's duration (truncation); `step` after a LAST step resets.
    The arguments are `FollowerEnv`'s; `seed` fixes the scenario's seed."""

    def __init__(self, scenario: Scenario | str | Path = "triangle_line", agent: str | None = None,
                 action: str = "velocity", *, reward: RewardFn | None = None,
                 collision_penalty: float = COLLISION_PENALTY, plant: str | None = None, duration: float | None = None,
                 seed: int | None = None):
        self.agent = agent if agent is not None else first_follower(scenario)
        self.task = Task(scenario, [self.agent], action, reward=reward, collision_penalty=collision_penalty,
                         plant=plant, duration=duration, seeds=None if seed is None else [seed])
        self._reset_next = True

    def reset(self) -> dm_env.TimeStep:
        self.task.reset()
        self._reset_next = False
        return dm_env.restart(self.task.observe()[self.agent][0])

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        if self._reset_next:
            return self.reset()
        self.task.step({self.agent: np.asarray(action, float)[None]})
        obs = self.task.observe()
        reward = float(self.task.rewards(obs)[self.agent][0])
        terminated, truncated = (bool(f[0]) for f in self.task.ends())
        own = obs[self.agent][0]
        self._reset_next = terminated or truncated
        if terminated:
            return dm_env.termination(reward, own)
        if truncated:
            return dm_env.truncation(reward, own)
        return dm_env.transition(reward, own)

    def observation_spec(self) -> specs.BoundedArray:
        low, high = self.task.observation_bounds[self.agent]
        return specs.BoundedArray(low.shape, np.float64, low, high, name="observation")

    def action_spec(self) -> specs.BoundedArray:
        low, high = self.task.action_bounds[self.agent]
        return specs.BoundedArray(low.shape, np.float64, low, high, name=self.task.action)

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, name="reward")
