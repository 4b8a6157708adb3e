"""Each interface passes its library's own checks on a diff-drive, an omni and a car-like task:
Gymnasium's `check_env`, PettingZoo's `parallel_api_test` and dm_env's `EnvironmentTestMixin`;
the registered ids make; the action bounds are the compiled robots' own limits."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import formation_mj.envs  # noqa: F401 (registers the ids)
from formation_mj.envs.dm import FollowerDmEnv
from formation_mj.envs.follower import FollowerEnv
from formation_mj.envs.parallel import parallel_env
from formation_mj.envs.registration import IDS
from formation_mj.envs.task import action_bounds, observation_fields

# (scenario, agent): a diff-drive, an omni and a car-like follower (c2 behind the virtual leader)
TASKS = [("triangle_line", "f1"), ("omni_wedge_line", "f1"), ("seed003_type11_pair", "c2")]
SHORT = 0.2  # s: a few steps past the check's own, and an end of episode for dm_env's longer sequence


@pytest.mark.parametrize(("scenario", "agent"), TASKS)
@pytest.mark.parametrize("action", ["velocity", "wheel_torque"])
def test_gymnasium_check_env(scenario: str, agent: str, action: str) -> None:
    env = FollowerEnv(scenario, agent, action, duration=SHORT)
    with warnings.catch_warnings():  # check_env's advice (unbounded observations, unnormalised actions)
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=True)
    dim = sum(f.width for f in observation_fields(env.task.params[agent].n_wheels))
    assert env.observation_space.shape == (dim,)


@pytest.mark.parametrize(("scenario", "agent"), TASKS)
def test_pettingzoo_parallel_api_test(scenario: str, agent: str) -> None:
    for agents in ("followers", "all"):
        env = parallel_env(scenario, agents, duration=SHORT)
        parallel_api_test(env, num_cycles=30)
        assert env.state().shape == env.state_space.shape
    assert parallel_env(scenario, [agent]).possible_agents == [agent]


class _DmCheck(test_utils.EnvironmentTestMixin):
    task: tuple[str, str]

    def make_object_under_test(self):
        return FollowerDmEnv(*self.task, duration=SHORT)

    def make_action_sequence(self):  # past the episode's end (SHORT / period steps) and into the next
        for _ in range(int(SHORT / self.environment.task.period) + 5):
            yield self.make_action()


class DmDiffDriveTest(_DmCheck, absltest.TestCase):
    task = TASKS[0]


class DmOmniTest(_DmCheck, absltest.TestCase):
    task = TASKS[1]


class DmCarlikeTest(_DmCheck, absltest.TestCase):
    task = TASKS[2]


def test_registered_ids_make() -> None:
    for env_id in IDS:
        env = gymnasium.make(env_id, duration=SHORT)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        env.close()
    vec = gymnasium.make_vec("formation_mj/TriangleLine-v0", num_envs=2, vectorization_mode="vector_entry_point",
                             duration=SHORT)
    assert vec.reset(seed=0)[0].shape == (2, *vec.single_observation_space.shape)


def test_action_bounds_are_the_robots_limits() -> None:
    """Diff-drive seed004: r_w = 0.02 m, no-load wheel speed V_max / (N K) = 12 / 0.1 = 120 rad/s,
    half track b = 0.04 m: v = r_w w_nl = 2.4 m/s, omega = r_w w_nl / b = 60 rad/s; torque min(N K
    I_max, N K V_max / R) = min(0.05, 0.24) N m. A scenario limit caps the velocity bounds."""
    env = FollowerEnv("triangle_line", "f1", duration=SHORT)
    assert np.allclose(env.action_space.high, [2.4, 60.0]) and np.allclose(env.action_space.low, [-2.4, -60.0])
    torque = FollowerEnv("triangle_line", "f1", "wheel_torque", duration=SHORT).action_space
    assert np.allclose(torque.high, [0.05, 0.05])
    from formation_mj.scenario.schema import Limits

    params = env.task.params["f1"]
    assert np.allclose(action_bounds(params, Limits(v_max=0.3, omega_max=2.0), "velocity")[1], [0.3, 2.0])
    omni = FollowerEnv("omni_wedge_line", "f1", duration=SHORT).action_space
    assert omni.shape == (3,)
    car = FollowerEnv("seed003_type11_pair", "c2", duration=SHORT)
    p = car.task.params["c2"]
    v = car.action_space.high[0]
    assert car.action_space.high[1] == pytest.approx(v * np.tan(p.steer_limit) / p.wheelbase)
    with pytest.raises(ValueError, match="unknown action 'wrench'"):
        FollowerEnv("triangle_line", action="wrench")


def test_actions_beyond_the_bounds_are_clipped() -> None:
    """A command past the bounds drives as the bound does (the drive sees the clipped command)."""
    runs = []
    for scale in (1.0, 10.0):
        env = FollowerEnv("triangle_line", "f1", duration=SHORT)
        env.reset()
        for _ in range(5):
            obs = env.step(scale * env.action_space.high)[0]
        runs.append(obs)
    assert np.array_equal(runs[0], runs[1])


def test_bad_agents_are_refused() -> None:
    with pytest.raises(ValueError, match="expected distinct names of leader, f1, f2"):
        parallel_env("triangle_line", ["f9"])
    with pytest.raises(ValueError, match="expected 'followers', 'all' or a list"):
        parallel_env("triangle_line", "leaders")


def test_a_scenarios_overrides_are_kept() -> None:
    """A Scenario changed in Python (plant, seed, duration) keeps those changes once its agent is
    made external."""
    from dataclasses import replace

    from formation_mj.scenario.schema import load_scenario

    sc = replace(load_scenario("triangle_line"), plant="nominal", seed=7, duration=0.3, metrics_from=0.1)
    env = FollowerEnv(sc, "f1")
    made = env.simulation.scenarios[0]
    assert (made.plant, made.seed, made.duration, made.metrics_from) == ("nominal", 7, 0.3, 0.1)
    assert made.robot("f1").controller == "external" and made.robot("f2").controller == "l_psi_fl"
