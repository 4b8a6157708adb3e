"""Two policies drive triangle_line's followers through PettingZoo (formation_mj.envs.parallel_env),
under MuJoCo physics, while the leader runs its own tracker; each prints its formation metrics
beside the shipped l_psi_fl law's on the same scenario.

- random: actions drawn uniformly within 5 % of each follower's action bounds;
- proportional: the look-ahead point P = p + d e(theta) steered to its slot S with
  P' = k (S - P) + v_L (the slot error in the observation times a gain, the leader's velocity fed
  forward), as (v, omega) = (P'_x, P'_y / d) in the follower's body frame.

    python examples/pettingzoo_policies.py            # both, 20 s each
"""

from __future__ import annotations

import sys

import numpy as np

from formation_mj import run
from formation_mj.envs.parallel import parallel_env
from formation_mj.envs.report import formation_table
from formation_mj.envs.task import observation_fields

SCENARIO = "triangle_line"


def columns(n_wheels: int = 2) -> dict[str, slice]:
    """Each observation field's slice (docs/environments.md, "Observation")."""
    out, start = {}, 0
    for f in observation_fields(n_wheels):
        out[f.name] = slice(start, start + f.width)
        start += f.width
    return out


def proportional(obs: np.ndarray, lookahead: float, gain: float = 2.0) -> np.ndarray:
    """(v, omega) that drive the look-ahead point to its slot: P' = gain (S - P) + the leader's
    velocity, both in the follower's body frame."""
    col = columns()
    error = obs[col["slot_error"]]
    rel = obs[col["leader_frame"]][2]  # the follower's heading relative to its leader's
    u, w = obs[col["leader_velocity"]][:2]
    c, s = np.cos(rel), np.sin(rel)
    lead = np.array([c * u + s * w, -s * u + c * w])  # the leader's velocity in the follower's frame
    p_dot = gain * error + lead
    return np.array([p_dot[0], p_dot[1] / lookahead])


def episode(policy: str, seed: int = 0, duration: float | None = None):
    """One episode of `policy` ("random" or "proportional"); returns the run's RunResult."""
    env = parallel_env(SCENARIO, "followers", "velocity", duration=duration)
    rng = np.random.default_rng(seed)
    d = {a: env.task.params[a].lookahead for a in env.possible_agents}
    obs, _ = env.reset(seed=seed)
    while env.agents:
        if policy == "random":
            actions = {a: 0.05 * rng.uniform(env.action_space(a).low, env.action_space(a).high) for a in env.agents}
        else:
            actions = {a: proportional(obs[a], d[a]) for a in env.agents}
        obs, _, _, _, _ = env.step(actions)
    [res] = env.task.sim.result()
    return res


def main(policies: list[str]) -> None:
    results = {f"{p} (PettingZoo)": episode(p) for p in policies}
    results["l_psi_fl (shipped)"] = run(SCENARIO)
    print(formation_table(results, ["f1", "f2"]))


if __name__ == "__main__":
    main(sys.argv[1:] or ["random", "proportional"])
