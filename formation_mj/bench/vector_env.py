"""`formation-mj bench`'s vector-env row: what the environment layer costs over the `Simulation` it
steps. `FollowerVectorEnv.step` against `Simulation.step` with the same commands, and against the
Simulation stepped with the laws alone, on W worlds of the bench's diff-drive formation. Needs the
`rl` extra (gymnasium); the bench skips the row, saying why, without it."""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from formation_mj.bench.measure import formation_scenario
from formation_mj.envs.task import external_scenario
from formation_mj.envs.vector import FollowerVectorEnv
from formation_mj.scenario.schema import parse_scenario
from formation_mj.simulation import Simulation


def vector_env_timing(worlds: int = 16, robots: int = 5, control_hz: int = 100, steps: int = 200,
                      repeats: int = 5) -> dict[str, Any]:
    """Median wall seconds per control step over `repeats` interleaved runs of `steps` steps each:
    `env` (the vector env, follower f1 of every world driven by a fixed action array made before
    timing), `simulation` (`Simulation.step` with the same commands), `laws` (the Simulation with
    every robot on its law); `ratio` = env / simulation (the issue's target: at most 1.15)."""
    data = formation_scenario("diffdrive", robots, duration=steps / control_hz, control_period=1.0 / control_hz)
    data["start_jitter"] = {"position_m": 0.002, "heading_deg": 0.5, "robots": "followers"}
    sc = parse_scenario(data, name=data["name"])
    speed = float(data["reference"]["speed"])
    actions = np.tile([speed, 0.0], (steps, worlds, 1)) + np.random.default_rng(0).normal(0.0, 0.01, (steps, worlds, 2))
    env = FollowerVectorEnv(sc, "f1", num_envs=worlds, seed=0)
    sim = Simulation(external_scenario(sc, ["f1"], "velocity"), seeds=range(worlds))
    laws = Simulation(sc, seeds=range(worlds))
    times: dict[str, list[float]] = {"env": [], "simulation": [], "laws": []}
    for _ in range(repeats):
        env.reset(seed=0)
        start = time.perf_counter()
        for k in range(steps):
            env.step(actions[k])
        times["env"].append((time.perf_counter() - start) / steps)
        sim.reset(seed=0)
        start = time.perf_counter()
        for k in range(steps):
            sim.step({"f1": actions[k]})
        times["simulation"].append((time.perf_counter() - start) / steps)
        laws.reset(seed=0)
        start = time.perf_counter()
        for _ in range(steps):
            laws.step()
        times["laws"].append((time.perf_counter() - start) / steps)
    out: dict[str, Any] = {key: statistics.median(v) for key, v in times.items()}
    out.update(worlds=worlds, robots=robots, control_hz=control_hz, steps=steps, repeats=repeats,
               ratio=out["env"] / out["simulation"])
    return out


def measure_vector_env(quick: bool, note: Any) -> dict[str, Any] | None:
    """The bench row (16 worlds x 5 robots at 100 Hz, 200 steps, median of 5; quick: 2 worlds x 3
    robots, 5 steps, 2 repeats), or None without gymnasium (noted)."""
    try:
        import gymnasium  # noqa: F401
    except ImportError:
        note("bench: vector env skipped: gymnasium is not installed (pip install formation-mj[rl])")
        return None
    note("bench: vector env")
    if quick:
        return vector_env_timing(worlds=2, robots=3, steps=5, repeats=2)
    return vector_env_timing()
