"""Every shipped scenario's nominal peak wheel speed is at most 0.7 x its motor's no-load speed."""

from pathlib import Path

import pytest

from formation_mj.feasibility import HEADROOM, peak_wheel_speeds
from formation_mj.scenario.schema import load_scenario

SCENARIOS = sorted(p for p in (Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml") if p.name != "claims.toml")


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_nominal_peak_wheel_speed_has_headroom(path):
    sc = load_scenario(path)
    for name, (peak, no_load) in peak_wheel_speeds(sc).items():
        assert peak > 0.0, f"{name} never moves: the check would be empty"
        assert peak <= HEADROOM * no_load, f"{path.name}: {name} needs {peak:.1f} rad/s of {no_load:.1f} no-load"
