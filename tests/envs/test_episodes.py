"""Episodes of `FollowerEnv`: seeded resets repeat, other seeds differ; the observations are the
trajectory the same run records; reward, collision penalty, termination and truncation; render."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from formation_mj.envs.follower import FollowerEnv
from formation_mj.envs.task import observation_fields
from formation_mj.record.video import VideoUnavailable
from formation_mj.resources import scenario_path
from formation_mj.scenario.schema import parse_scenario, parse_toml

ROOT = Path(__file__).resolve().parents[2]


def _data(name: str = "triangle_line") -> dict:
    path = scenario_path(name)
    return parse_toml(path.read_text(), str(path))


def _columns(n_wheels: int) -> dict[str, slice]:
    out, start = {}, 0
    for f in observation_fields(n_wheels):
        out[f.name] = slice(start, start + f.width)
        start += f.width
    return out


def _episode(env: FollowerEnv, seed: int | None, steps: int) -> np.ndarray:
    obs = [env.reset(seed=seed)[0]]
    for k in range(steps):
        obs.append(env.step(np.array([0.05 + 0.01 * np.sin(k), 0.2]))[0])
    return np.array(obs)


def test_seeded_resets_repeat_and_other_seeds_differ() -> None:
    data = _data()
    data["start_jitter"] = {"position_m": 0.01, "heading_deg": 2.0, "robots": "all"}
    env = FollowerEnv(parse_scenario(data, name="jittered"), "f1", duration=0.3)
    a, b, c = _episode(env, 5, 20), _episode(env, 5, 20), _episode(env, 6, 20)
    assert np.array_equal(a, b)
    assert not np.allclose(a[0], c[0])  # the start is drawn anew
    assert np.array_equal(_episode(env, None, 20), c)  # no seed: the last seed's episode again


def test_observations_are_the_recorded_trajectory() -> None:
    """Observation k is the state of trajectory sample k: the velocities and wheel rates as
    recorded, and the slot error, leader frame and formation errors from the recorded poses."""
    env = FollowerEnv("triangle_line", "f1", duration=0.5)
    obs = _episode(env, 0, 50)
    [res] = env.simulation.result()
    traj, i, d = res.trajectory, 1, env.task.params["f1"].lookahead
    col = _columns(2)
    n = len(traj["t"])
    assert n == 50
    assert np.array_equal(obs[:n, col["velocity"]], traj["vel"][:, i])
    assert np.array_equal(obs[:n, col["leader_velocity"]], traj["vel"][:, 0])
    assert np.array_equal(obs[:n, col["wheel_rate"]], traj["wheel_rate"][:, i])
    pose, lead = traj["pose"][:, i], traj["pose"][:, 0]
    look = pose[:, :2] + d * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
    err = traj["slot"][:, i] - look
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    assert np.allclose(obs[:n, col["slot_error"]], np.column_stack([c * err[:, 0] + s * err[:, 1],
                                                                   -s * err[:, 0] + c * err[:, 1]]), atol=1e-12)
    assert np.allclose(np.hypot(*obs[:n, col["slot_error"]].T), traj["position_error"][:, i], atol=1e-12)
    cl, sl = np.cos(lead[:, 2]), np.sin(lead[:, 2])
    dx, dy = pose[:, 0] - lead[:, 0], pose[:, 1] - lead[:, 1]
    assert np.allclose(obs[:n, col["leader_frame"]][:, :2], np.column_stack([cl * dx + sl * dy, -sl * dx + cl * dy]),
                       atol=1e-12)
    assert np.allclose(obs[:n, col["formation_error"]],
                       np.column_stack([traj["distance_error"][:, i], traj["bearing_error"][:, i]]), atol=1e-12)
    assert np.allclose(obs[:n, col["time_left"]][:, 0], 0.5 - traj["t"])
    from formation_mj.safety import bodies_of, clearances  # the metrics' clearance, every pair

    prep, sc = env.task.sim.prepared[0], env.task.sim.scenarios[0]
    bodies = bodies_of(prep.model, prep.params, [o.name for o in sc.obstacles])
    pairs = bodies.pairs()
    mine = clearances(traj["pose"], bodies)[:, (pairs == i).any(axis=1)]
    assert np.array_equal(obs[:n, col["clearance"]][:, 0], np.minimum(mine.min(axis=1), 1.0))
    assert 0.05 < obs[0, col["clearance"]][0] < 0.3  # f1 starts about 0.15 m from its nearest neighbour


def _ram(obs: np.ndarray) -> np.ndarray:
    """A command that drives f1 at its leader (its origin seen from f1's body frame)."""
    xl, yl, th = obs[2:5]
    c, s = np.cos(th), np.sin(th)
    lx, ly = -c * xl - s * yl, s * xl - c * yl
    return np.array([0.3, 5.0 * np.arctan2(ly, lx)])


def test_reward_is_the_slot_error_and_contact_costs_the_penalty() -> None:
    """f1 driven into its leader touches it (from 0.9 s on): a step in contact costs the penalty
    on top of -|slot error|; without contact the reward is -|slot error| alone."""
    rewards = {}
    for penalty in (0.0, 5.0):
        env = FollowerEnv("triangle_line", "f1", duration=1.2, collision_penalty=penalty)
        obs, _ = env.reset()
        out = []
        while True:
            obs, r, terminated, truncated, info = env.step(_ram(obs))
            out.append((r, info["slot_error_m"], info["contact"]))
            if terminated or truncated:
                break
        rewards[penalty] = out
    assert truncated and not terminated and len(out) == 120
    touching = np.array([c for _, _, c in rewards[5.0]])
    assert touching.any() and not touching[:80].any()
    for (r0, e0, _), (r5, e5, c) in zip(rewards[0.0], rewards[5.0], strict=True):
        assert r0 == -e0 and e0 == e5
        assert r5 == pytest.approx(-e5 - 5.0 * c)
    [res] = env.simulation.result()
    assert res.metrics["collision"]  # MuJoCo's contact list agrees


def test_a_users_reward_replaces_the_default() -> None:
    seen = []

    def reward(sample, world, agent, obs):
        seen.append((world, agent, float(sample.t[world])))
        return float(obs[0])

    env = FollowerEnv("triangle_line", "f1", duration=0.1, reward=reward)
    env.reset()
    obs, r, *_ = env.step(np.zeros(2))
    assert r == obs[0] and seen == [(0, "f1", pytest.approx(0.01))]


def test_a_world_that_fails_terminates() -> None:
    """f1 driven out of a 0.6 m arena: the world fails (left the arena), the episode terminates."""
    data = _data()
    data["arena"], data["duration_s"], data["metrics_from_s"] = {"half_size_m": [0.6, 0.6]}, 1.0, 0.0
    env = FollowerEnv(parse_scenario(data, name="small"), "f1", duration=1.0)
    env.reset()
    for _ in range(100):
        _, _, terminated, truncated, _ = env.step(np.array([-2.4, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert env.simulation.statuses == ["failed"]
    assert "arena" in env.simulation.loop.worlds[0].reason


def test_render_without_an_opengl_backend_names_what_to_install() -> None:
    """The test session runs with MUJOCO_GL=disable (tests/conftest.py)."""
    assert os.environ["MUJOCO_GL"] == "disable"
    env = FollowerEnv("triangle_line", duration=0.1, render_mode="rgb_array")
    env.reset()
    with pytest.raises(VideoUnavailable, match=r"libegl1.*MUJOCO_GL"):
        env.render()
    assert FollowerEnv("triangle_line", duration=0.1).render() is None


RENDER = """
import numpy as np
from formation_mj.envs.follower import FollowerEnv
env = FollowerEnv("triangle_line", duration=0.1, render_mode="rgb_array", render_size=(120, 160))
env.reset()
first = env.render()
for _ in range(5):
    env.step(np.array([0.2, 0.0]))
frame = env.render()
print(first.shape, frame.shape, frame.dtype, int(frame.std() > 5))
"""


def test_render_gives_a_frame_with_a_backend() -> None:
    from formation_mj.record import video

    backend = next((b for b in video.BACKENDS if video.probe_backend(b) is None), None)
    if backend is None:
        pytest.skip("no OpenGL backend here")
    env = {**os.environ, "MUJOCO_GL": backend, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", RENDER], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[0] == "(120, 160, 3) (120, 160, 3) uint8 1"
