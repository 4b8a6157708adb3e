"""Every shipped scenario validates and runs for at least 1 s of simulated time in MuJoCo."""

from pathlib import Path

import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.runner import run

SCENARIOS = sorted(p for p in (Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml")
                   if p.name != "claims.toml")


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_validates_and_runs_one_second(path, capsys):
    assert main(["validate", str(path)]) == 0
    res = run(path, duration=1.0)
    assert res.ok, res.reason
    traj = res.trajectory
    assert traj["t"][-1] == pytest.approx(1.0)
    assert np.isfinite(traj["pose"]).all()
    moved = np.linalg.norm(traj["pose"][-1, :, :2] - traj["pose"][0, :, :2], axis=1)
    assert moved.max() > 1e-3  # something happened
