"""The omni roller model is selectable per robot and drives like the fast model."""

from pathlib import Path

import pytest
import tomllib

from formation_mj.runner import run
from formation_mj.scenario.schema import parse_scenario

BASE = tomllib.loads((Path(__file__).resolve().parents[2] / "scenarios" / "omni_wedge_line.toml").read_text())


def test_roller_fidelity_runs_and_has_the_fast_models_rolling_radius():
    BASE["robots"][0]["fidelity"] = "rollers"  # the leader only: both levels in one scene
    res = run(parse_scenario(BASE), duration=2.0)
    assert res.ok, res.reason
    assert res.model.npair == 8  # only the two fast robots' wheels have floor pairs
    leader, f1 = res.params[0], res.params[1]
    assert leader.wheel_radius == pytest.approx(f1.wheel_radius, rel=0.02)
    assert leader.mass == pytest.approx(f1.mass, rel=1e-6)
    # the roller leader tracks its line as the physics allows: within a centimetre after 2 s
    assert res.trajectory["tracking_error"][-1] < 0.01
