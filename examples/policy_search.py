"""A small policy search in numpy through the vector environment (formation_mj.envs.FollowerVectorEnv):
follower f1 of triangle_line, under MuJoCo physics, tunes the two gains of a linear policy by the
cross-entropy method, one candidate per world of one Simulation; then the tuned policy drives a
whole episode and its formation metrics print beside the shipped l_psi_fl law's.

The policy, with e the slot error and u_L the leader's velocity, both in f1's body frame (the
look-ahead point P = p + d e(theta) moves at (v, d omega)):
    v = g[0] e_x + u_L,x        omega = (g[1] e_y + u_L,y) / d
(g = (2, 2) is examples/pettingzoo_policies.py's proportional policy). Under a minute.

    python examples/policy_search.py
"""

from __future__ import annotations

import time

import numpy as np

from formation_mj import run
from formation_mj.envs.follower import FollowerEnv
from formation_mj.envs.report import formation_table
from formation_mj.envs.vector import FollowerVectorEnv

SCENARIO, AGENT = "triangle_line", "f1"
WORLDS, ITERATIONS, ELITE, EPISODE_S = 6, 4, 2, 2.0


def policy(gains: np.ndarray, obs: np.ndarray, lookahead: float) -> np.ndarray:
    """(n, 2) velocity commands for (n, 2) gains and (n, dim) observations: the slot error
    (columns 0-1), the heading relative to the leader (4) and the leader's velocity (10-11)
    (docs/environments.md, "Observation")."""
    error, rel, lead = obs[:, 0:2], obs[:, 4], obs[:, 10:12]
    c, s = np.cos(rel), np.sin(rel)
    fed = np.column_stack([c * lead[:, 0] + s * lead[:, 1], -s * lead[:, 0] + c * lead[:, 1]])
    p_dot = gains * error + fed
    return np.column_stack([p_dot[:, 0], p_dot[:, 1] / lookahead])


def returns(env: FollowerVectorEnv, gains: np.ndarray, lookahead: float) -> np.ndarray:
    """Each world's return (the sum of rewards: -slot error, less the contact penalty) of one episode."""
    obs, _ = env.reset(seed=[0] * env.num_envs)  # every candidate from the same start
    total, done = np.zeros(env.num_envs), np.zeros(env.num_envs, bool)
    while not done.all():
        obs, reward, terminated, truncated, _ = env.step(policy(gains, obs, lookahead))
        total += np.where(done, 0.0, reward)
        done |= terminated | truncated
    return total


def search(seed: int = 0) -> np.ndarray:
    """The cross-entropy method: sample WORLDS gain vectors, keep the ELITE best, refit, repeat."""
    rng = np.random.default_rng(seed)
    env = FollowerVectorEnv(SCENARIO, AGENT, num_envs=WORLDS, duration=EPISODE_S)
    d = env.task.params[AGENT].lookahead
    mean, std = np.full(2, 0.3), np.full(2, 1.0)
    for it in range(ITERATIONS):
        gains = np.abs(mean + std * rng.standard_normal((WORLDS, 2)))
        score = returns(env, gains, d)
        elite = gains[np.argsort(score)[-ELITE:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.2
        print(f"iteration {it}: best return {score.max():8.3f}, mean gains {np.round(mean, 2)}")
    return mean


def evaluate(gains: np.ndarray):
    """A whole episode of the tuned policy through FollowerEnv; its RunResult."""
    env = FollowerEnv(SCENARIO, AGENT)
    d = env.task.params[AGENT].lookahead
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, _ = env.step(policy(gains[None], obs[None], d)[0])
        if terminated or truncated:
            break
    [res] = env.simulation.result()
    return res


def main() -> None:
    start = time.perf_counter()
    gains = search()
    print(f"search: {time.perf_counter() - start:.1f} s wall, gains {np.round(gains, 3)}")
    print(formation_table({"policy search (vector env)": evaluate(gains), "l_psi_fl (shipped)": run(SCENARIO)}, [AGENT]))


if __name__ == "__main__":
    main()
