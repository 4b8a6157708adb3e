"""Gymnasium `FollowerVectorEnv`: `num_envs` worlds of one scenario in one `Simulation` (one loop,
the worlds' robots as rows of one state array), each world a `FollowerEnv` (docs/environments.md).

Autoreset as Gymnasium's `SyncVectorEnv` of `FollowerEnv`s does it, step for step
(tests/envs/test_vector.py): NEXT_STEP resets a finished world on the next `step` (its reward 0,
its flags False), SAME_STEP resets it within the step and puts its last observation and info in
`info["final_obs"]` and `info["final_info"]`, DISABLED leaves it to `reset(options={"reset_mask": m})`.
Resetting some worlds while the others go on is `Simulation.reset(worlds=...)`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from formation_mj.envs.follower import box, first_follower
from formation_mj.envs.render import render_world
from formation_mj.envs.task import COLLISION_PENALTY, RewardFn, Task
from formation_mj.prepare import as_scenario
from formation_mj.scenario.schema import Scenario
from formation_mj.simulation import Simulation


class FollowerVectorEnv(VectorEnv):
    """`num_envs` `FollowerEnv`s as the worlds of one loop; world j starts with seed `seed + j`
    (`seed` default: the scenario's). Other arguments as `FollowerEnv`'s; `threads`: physics threads."""

    def __init__(self, scenario: Scenario | str | Path = "triangle_line", agent: str | None = None,
                 action: str = "velocity", *, num_envs: int = 4,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, reward: RewardFn | None = None,
                 collision_penalty: float = COLLISION_PENALTY, plant: str | None = None, duration: float | None = None,
                 seed: int | None = None, threads: int = 1, render_mode: str | None = None,
                 render_size: Sequence[int] = (480, 640)):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs: expected a positive number of worlds, got {num_envs}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        sc = as_scenario(scenario)
        base = sc.seed if seed is None else int(seed)
        self.agent = agent if agent is not None else first_follower(sc)
        self.num_envs = int(num_envs)
        self.task = Task(sc, [self.agent], action, reward=reward, collision_penalty=collision_penalty, plant=plant,
                         duration=duration, seeds=[base + j for j in range(self.num_envs)], threads=threads)
        self.single_observation_space = box(self.task.observation_bounds[self.agent])
        self.single_action_space = box(self.task.action_bounds[self.agent])
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {"autoreset_mode": self.autoreset_mode, "render_modes": ["rgb_array"], "render_fps": 30}
        self.render_mode, self.render_size = render_mode, tuple(render_size)
        self._ended = np.zeros(self.num_envs, bool)  # the worlds whose episode ended at the last step

    # -- reset ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Every world from its start (with `options={"reset_mask": m}`, the worlds where m is True).
        `seed`: world j with seed `seed + j`, or one seed (or None: its own again) per world."""
        mask = _mask((options or {}).get("reset_mask"), self.num_envs)
        if seed is not None:
            seeds = [seed + j for j in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} worlds: expected one per world")
            if isinstance(seed, int):
                super().reset(seed=seed)
            sim = self.task.sim
            for j, s in enumerate(seeds):
                if s is not None and mask[j]:
                    sim.scenarios[j] = replace(sim.scenarios[j], seed=int(s))
        self._reset_worlds(mask)
        self._ended[mask] = False
        obs = self.task.observe()[self.agent]
        return obs.copy(), _masked(self.task.info({self.agent: obs})[self.agent], mask)

    def _reset_worlds(self, mask: np.ndarray) -> None:
        if mask.all():
            self.task.reset()
        else:
            self.task.reset(worlds=np.flatnonzero(mask).tolist())

    # -- step ----------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control period of every running world with its row of `actions` (num_envs, width)."""
        pending = self._ended.copy()
        if pending.any() and self.autoreset_mode == AutoresetMode.DISABLED:
            raise RuntimeError(f"worlds {np.flatnonzero(pending).tolist()} ended: reset them with "
                               "reset(options={'reset_mask': ...}) before stepping (autoreset is disabled)")
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and pending.all():
            first, reset_info = self.reset()
            return first, np.zeros(self.num_envs), np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool), reset_info
        self.task.step({self.agent: np.asarray(actions, float)})
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and pending.any():
            self._reset_worlds(pending)  # the finished worlds were not stepped: they start again instead
        obs = self.task.observe()
        rewards = self.task.rewards(obs)[self.agent]
        terminated, truncated = self.task.ends()
        info = self.task.info(obs)[self.agent]
        own = obs[self.agent]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            rewards[pending], terminated[pending], truncated[pending] = 0.0, False, False
        ended = terminated | truncated
        infos = _masked(info, np.ones(self.num_envs, bool))
        if self.autoreset_mode == AutoresetMode.SAME_STEP and ended.any():
            infos = self._final(infos, own, info, ended)
            own = self.task.observe()[self.agent]
            infos.update(_masked(self.task.info({self.agent: own})[self.agent], np.ones(self.num_envs, bool)))
        self._ended = ended
        return own.copy(), rewards, terminated, truncated, infos

    def _final(self, infos: dict[str, Any], obs: np.ndarray, info: dict[str, np.ndarray],
               ended: np.ndarray) -> dict[str, Any]:
        """SAME_STEP: the ended worlds' last observations and infos, then those worlds reset."""
        for j in np.flatnonzero(ended):
            one = {k: v[j].item() for k, v in info.items()}
            infos = self._add_info(infos, {"final_obs": obs[j].copy(), "final_info": one}, int(j))
        self._reset_worlds(ended)
        return infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        return tuple(render_world(self.task.sim, j, self.render_size) for j in range(self.num_envs))

    @property
    def simulation(self) -> Simulation:
        """The `Simulation` underneath (one world per environment)."""
        return self.task.sim


def _mask(mask: Any, n: int) -> np.ndarray:
    """A reset mask of `n` worlds (None: all), checked as Gymnasium's vector environments do."""
    if mask is None:
        return np.ones(n, bool)
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
        raise ValueError(f"options['reset_mask']: expected a numpy bool array of shape ({n},), got {mask!r}")
    if not mask.any():
        raise ValueError("options['reset_mask']: expected at least one True (a world to reset)")
    return mask


def _masked(info: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """An info of arrays as Gymnasium's vector environments give it: each key with its `_key`
    mask, zeros where the mask is False."""
    out: dict[str, Any] = {}
    for key, values in info.items():
        out[key] = np.where(mask, values, np.zeros_like(values))
        out[f"_{key}"] = mask.copy()
    return out
