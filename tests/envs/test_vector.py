"""`FollowerVectorEnv` (the worlds of one Simulation) equals Gymnasium's `SyncVectorEnv` of single
`FollowerEnv`s step for step, in each autoreset mode (`data_equivalence`, exactly: observations,
rewards, flags and infos, final observations included)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from formation_mj.envs.follower import FollowerEnv
from formation_mj.envs.vector import FollowerVectorEnv
from formation_mj.resources import scenario_path
from formation_mj.scenario.schema import parse_scenario, parse_toml

N = 3


def _pair(scenario, mode: AutoresetMode, duration: float) -> tuple[FollowerVectorEnv, SyncVectorEnv]:
    vec = FollowerVectorEnv(scenario, "f1", num_envs=N, duration=duration, autoreset_mode=mode)
    sync = SyncVectorEnv([lambda: FollowerEnv(scenario, "f1", duration=duration) for _ in range(N)],
                         autoreset_mode=mode)
    return vec, sync


def _same(a, b, what: str) -> None:
    assert data_equivalence(a, b, exact=True), f"{what}:\n{a}\n{b}"


def _drive(vec: FollowerVectorEnv, sync: SyncVectorEnv, actions: np.ndarray, mode: AutoresetMode) -> list[bool]:
    """Step both with the same actions; in DISABLED mode reset the ended worlds by mask. Returns
    each step's 'some world ended' flag."""
    _same(vec.reset(seed=3), sync.reset(seed=3), "reset")
    ended, flags = np.zeros(N, bool), []
    for k, act in enumerate(actions):
        if mode == AutoresetMode.DISABLED and ended.any():
            _same(vec.reset(options={"reset_mask": ended.copy()}), sync.reset(options={"reset_mask": ended.copy()}),
                  f"masked reset before step {k}")
        a, b = vec.step(act), sync.step(act)
        _same(a, b, f"step {k} ({mode})")
        ended = a[2] | a[3]
        flags.append(bool(ended.any()))
    return flags


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_vector_env_is_sync_vector_env_of_follower_envs(mode: AutoresetMode) -> None:
    """25 steps of 0.1 s episodes: two ends of episode (truncation) in every world."""
    vec, sync = _pair("triangle_line", mode, 0.1)
    actions = np.random.default_rng(1).uniform(-0.2, 0.2, (25, N, 2))
    flags = _drive(vec, sync, actions, mode)
    assert sum(flags) == 2
    assert vec.simulation.worlds == N


def test_sync_equivalence_sees_a_difference() -> None:
    """The check fails where one world's action differs."""
    vec, sync = _pair("triangle_line", AutoresetMode.NEXT_STEP, 0.1)
    vec.reset(seed=0)
    sync.reset(seed=0)
    act = np.zeros((N, 2))
    other = act.copy()
    other[1, 0] = 0.1
    assert not data_equivalence(vec.step(act), sync.step(other), exact=True)


def _small_arena():
    path = scenario_path("triangle_line")
    data = parse_toml(path.read_text(), str(path))
    data["arena"], data["duration_s"], data["metrics_from_s"] = {"half_size_m": [0.6, 0.6]}, 0.4, 0.0
    return parse_scenario(data, name="small")


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_a_failed_world_resets_alone(mode: AutoresetMode) -> None:
    """World 0's follower drives out of a 0.6 m arena and fails (terminated) while the others go
    on: it is reset alone, with its own clock, as the SyncVectorEnv resets its env."""
    vec, sync = _pair(_small_arena(), mode, 0.4)
    actions = np.zeros((60, N, 2))
    actions[:, 0, 0] = -2.4
    flags = _drive(vec, sync, actions, mode)
    assert any(flags)


def test_bad_masks_and_stepping_an_ended_world_are_refused() -> None:
    vec = FollowerVectorEnv("triangle_line", num_envs=2, duration=0.02, autoreset_mode=AutoresetMode.DISABLED)
    vec.reset()
    for bad in (np.array([1, 0]), np.array([False, False]), np.ones(3, bool)):
        with pytest.raises(ValueError, match="reset_mask"):
            vec.reset(options={"reset_mask": bad})
    vec.step(np.zeros((2, 2)))
    _, _, _, truncated, _ = vec.step(np.zeros((2, 2)))
    assert truncated.all()
    with pytest.raises(RuntimeError, match=r"worlds \[0, 1\] ended"):
        vec.step(np.zeros((2, 2)))


def test_the_bench_timing_runs() -> None:
    from formation_mj.bench.vector_env import vector_env_timing

    out = vector_env_timing(worlds=2, robots=3, steps=3, repeats=1)
    assert out["env"] > 0 and out["simulation"] > 0 and out["laws"] > 0
    assert out["ratio"] == out["env"] / out["simulation"]
