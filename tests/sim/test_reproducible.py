"""The same scenario and seed give the same trajectory, bit for bit."""

from pathlib import Path

import numpy as np

from formation_mj.runner import run

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "triangle_line.toml"


def test_two_runs_are_bit_identical():
    a = run(SCENARIO, duration=1.0).trajectory
    b = run(SCENARIO, duration=1.0).trajectory
    assert a.keys() == b.keys()
    for key in a:
        if a[key].dtype.kind == "f":
            assert np.array_equal(a[key], b[key], equal_nan=True), key
        else:
            assert np.array_equal(a[key], b[key]), key
