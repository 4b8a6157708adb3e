"""The examples' policies through the environments: the scripted proportional policy holds
triangle_line through PettingZoo (slot error below 2 cm over the last 5 s, no contact), the
random one does not; the policy search's return ranks a converging gain above a sluggish one."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np

from formation_mj.envs.report import formation_table, last_seconds_error
from formation_mj.envs.vector import FollowerVectorEnv

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def example(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def holds(res, followers=("f1", "f2")) -> bool:
    """The issue's verdict: every follower within 2 cm of its slot over the last 5 s, nothing touched."""
    return res.ok and not res.metrics["collision"] and all(last_seconds_error(res, f) < 0.02 for f in followers)


def test_the_proportional_policy_holds_triangle_line_through_pettingzoo() -> None:
    res = example("pettingzoo_policies").episode("proportional")
    assert res.trajectory["t"][-1] > 19.9
    assert holds(res), {f: last_seconds_error(res, f) for f in ("f1", "f2")}
    table = formation_table({"proportional": res}, ["f1", "f2"])
    assert table.count("\n") == 3 and "proportional" in table


def test_the_random_policy_does_not() -> None:
    res = example("pettingzoo_policies").episode("random", duration=6.0)
    assert not holds(res)


def test_the_search_return_prefers_a_converging_gain() -> None:
    """Over 1 s from a 0.13 m start error, gains 2/s shrink the slot error faster than 0.2/s, so
    their return (minus the summed error) is higher."""
    search = example("policy_search")
    env = FollowerVectorEnv("triangle_line", "f1", num_envs=2, duration=1.0)
    gains = np.array([[2.0, 2.0], [0.2, 0.2]])
    fast, slow = search.returns(env, gains, env.task.params["f1"].lookahead)
    assert fast > slow
