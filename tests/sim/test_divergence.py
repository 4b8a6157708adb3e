"""A run that diverges, or whose law misbehaves, is reported as failed with the reason and keeps
its trajectory up to that point (exit status 3 from the CLI)."""

import json
from pathlib import Path

import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.control.base import Command, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.runner import run
from formation_mj.scenario.schema import parse_scenario

GOOD = (Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml").read_text()


@register_controller("test_raises_at_step_5")
class RaisesAtStep5(Controller):
    role = "follower"
    defaults = {}

    def reset(self, obs):
        self.k = 0

    def step(self, obs):
        self.k += 1
        if self.k > 5:
            raise RuntimeError("boom")
        return Command("velocity", np.zeros(2))


@register_controller("test_returns_nan")
class ReturnsNaN(Controller):
    role = "follower"
    defaults = {}

    def step(self, obs):
        return Command("velocity", np.array([np.nan, 0.0]))


@register_controller("test_wrong_shape")
class WrongShape(Controller):
    role = "follower"
    defaults = {}

    def step(self, obs):
        return Command("velocity", np.zeros(5))


def test_leaving_the_arena_fails_with_reason_and_keeps_trajectory(tmp_path, capsys):
    path = tmp_path / "small.toml"
    # the reference stays on the arena (x <= 0.5 m in 5 s; one that leaves it is refused as bad
    # input), but f1's slot, 0.7 m from the leader at 120 deg, lies beyond y = 0.6 m
    text = GOOD
    for old, new in (("half_size_m = [5.0, 5.0]", "half_size_m = [0.6, 0.6]"), ("duration_s = 20.0", "duration_s = 5.0"),
                     ("metrics_from_s = 10.0", "metrics_from_s = 2.0")):
        text = text.replace(old, new)
    path.write_text(text.replace("l_d = 0.12\npsi_d_deg = 120.0", "l_d = 0.7\npsi_d_deg = 120.0"))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 3
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed"
    assert "left the arena" in metrics["reason"] and "'f1'" in metrics["reason"]
    t = np.load(out / "trajectory.npz")["t"]
    assert 0.5 < t[-1] < 5.0  # stopped where f1 crossed y = 0.6 m, before the end
    assert "left the arena" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("law", "words"),
    [("test_raises_at_step_5", ["raised RuntimeError", "step 5", "'f1'"]),
     ("test_returns_nan", ["non-finite", "step 0"]),
     ("test_wrong_shape", ["shape (5,)"])],
)
def test_misbehaving_law_fails_the_run_naming_law_and_step(law, words):
    sc = parse_scenario(
        {"duration_s": 1.0, "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
         "robots": [{"name": "leader", "type": "diffdrive", "pose": [0, 0, 0], "controller": "kanayama"},
                    {"name": "f1", "type": "diffdrive", "pose": [-0.3, 0, 0], "controller": law, "follows": "leader",
                     "l_d": 0.2, "psi_d_deg": 180}]})
    res = run(sc)
    assert res.status == "failed"
    assert law in res.reason
    for w in words:
        assert w in res.reason
    assert len(res.trajectory["t"]) < 101
