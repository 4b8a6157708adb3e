"""The effective scenario.toml: a faithful round trip of the parsed scenario, written beside every
run's outputs, and running it again repeats the run bit for bit."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from formation_mj.cli import main
from formation_mj.record.files import read_npz
from formation_mj.scenario.effective import effective_data, effective_toml
from formation_mj.scenario.schema import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p for p in (ROOT / "scenarios").glob("*.toml") if p.name != "claims.toml")


def _same(a, b):
    return replace(a, source="", text="") == replace(b, source="", text="")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_round_trip_of_every_shipped_scenario(path):
    sc = load_scenario(path)
    again = parse_scenario(tomllib.loads(effective_toml(sc, plugins={})), name="other")
    assert _same(sc, again)


def test_round_trip_carries_the_runner_overrides():
    sc = load_scenario(ROOT / "scenarios" / "triangle_line.toml", controllers={"follower": "apf"})
    changed = replace(sc, seed=7, duration=1.5, metrics_from=0.75, plant="nominal")
    data = effective_data(changed)
    assert (data["seed"], data["duration_s"], data["metrics_from_s"], data["plant"]) == (7, 1.5, 0.75, "nominal")
    assert {r["controller"] for r in data["robots"] if "follows" in r} == {"apf"}
    assert _same(parse_scenario(data), changed)
    assert not _same(parse_scenario(effective_data(sc)), changed)  # the comparison itself can fail


def test_plugins_are_named_with_their_hash(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "triangle_line.toml")
    text = effective_toml(sc, plugins={tmp_path / "laws.py": "ab" * 32})
    assert f"--plugin {tmp_path / 'laws.py'}" in text and f"sha256 {'ab' * 32}" in text


def test_compare_variant_reruns_bit_for_bit(tmp_path):
    out = tmp_path / "cmp"
    scenario = str(ROOT / "scenarios" / "triangle_line.toml")
    assert main(["compare", scenario, "--controllers", "follower=apf", "--duration", "0.4", "--seeds", "1",
                 "--jobs", "1", "--out", str(out), "--quiet"]) == 0
    (run_dir,) = (out / "runs").iterdir()
    effective = tomllib.loads((run_dir / "scenario.toml").read_text())
    assert effective["duration_s"] == 0.4
    assert {r["controller"] for r in effective["robots"] if "follows" in r} == {"apf"}
    assert main(["run", str(run_dir / "scenario.toml"), "--out", str(tmp_path / "again"), "--quiet"]) == 0
    first, again = read_npz(run_dir / "trajectory.npz"), read_npz(tmp_path / "again" / "trajectory.npz")
    assert first.keys() == again.keys()
    for key in first:
        np.testing.assert_array_equal(first[key], again[key], err_msg=key)
    # and the effective file of the repeat is the same scenario again
    assert _same(load_scenario(tmp_path / "again" / "scenario.toml"), load_scenario(run_dir / "scenario.toml"))
