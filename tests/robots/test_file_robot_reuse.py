"""File robots reused: named robot definitions shared by several robots."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


from formation_mj.cli import main
from formation_mj.prepare import prepare
from formation_mj.resources import mjcf_dir
from formation_mj.robots import file_robot
from formation_mj.runner import run
from formation_mj.scenario.schema import load_scenario
from tests.robots.file_scenarios import FILES, robot_keys, triangle

MOTOR = {"k": 0.01, "resistance": 1.0, "gear": 20.0, "v_max": 12.0, "i_max": 2.0, "rotor_inertia": 1e-6}
ROOT = Path(__file__).resolve().parents[2]
SHIPPED_DIFFDRIVE = mjcf_dir() / "diffdrive" / "diffdrive.xml"


def _baseline_tool():
    """tools/trajectory_baseline.py: its `model_arrays` and `diff` are how the baseline compares models."""
    spec = importlib.util.spec_from_file_location("trajectory_baseline", ROOT / "tools" / "trajectory_baseline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _with_definition(file: str, slot: float, duration: float, name: str = "bot") -> str:
    """triangle()'s scenario with its three robots given by one `[robot_definitions.<name>]`."""
    keys = robot_keys(file)
    text = triangle(file, slot, duration=duration)
    assert text.count(keys) == 3
    return text.replace(keys, f'definition = "{name}"\n') + f"\n[robot_definitions.{name}]\n{keys}"


def _same_trajectory(a: dict, b: dict, but: tuple[str, ...] = ()) -> None:
    """Every array of two trajectories (but those named) equal, bit for bit (strings by value)."""
    assert set(a) == set(b)
    for key in set(a) - set(but):
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.shape == y.shape and x.dtype == y.dtype, key
        assert (x.tobytes() == y.tobytes()) if x.dtype.kind in "fiub" else np.array_equal(x, y), key


def _error_line(capsys, path: Path) -> str:
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# ---- 1. named robot definitions -------------------------------------------------------------------

def test_robots_of_one_definition_are_the_robots_written_out(tmp_path: Path) -> None:
    """Three robots of one definition compile to the model of the three written out, field by field,
    and run the same trajectory, bit for bit."""
    tool = _baseline_tool()
    inline = load_scenario(_write(tmp_path, triangle("skid_bot.xml", 0.5, duration=1.0), "inline.toml"))
    shared = load_scenario(_write(tmp_path, _with_definition("skid_bot.xml", 0.5, 1.0), "shared.toml"))
    assert shared.robots[0].robot_file is shared.robots[2].robot_file  # one FileRobot, parsed once
    assert tool.diff(tool.model_arrays(prepare(inline).model), tool.model_arrays(prepare(shared).model), False) == []
    a, b = run(inline), run(shared)
    assert a.ok and b.ok
    _same_trajectory(a.trajectory, b.trajectory)


def test_a_definition_loads_its_file_once(tmp_path: Path, monkeypatch) -> None:
    """Parsing loads a definition's file once (not once per robot), and so does composing the scene."""
    calls = []
    parse = file_robot._parse
    monkeypatch.setattr(file_robot, "_parse", lambda path: calls.append(path) or parse(path))
    sc = load_scenario(_write(tmp_path, _with_definition("caster_bot.xml", 0.31, 1.0)))
    assert len(calls) == 1
    prepare(sc)
    assert len(calls) == 2
    calls.clear()
    prepare(load_scenario(_write(tmp_path, triangle("caster_bot.xml", 0.31, duration=1.0), "inline.toml")))
    assert len(calls) == 3 + 1  # each robot's own keys are parsed apiece; the scene loads the one mapping once


@pytest.mark.parametrize(("edit", "key", "found"), [
    (lambda t: t.replace('definition = "bot"', 'definition = "rover"', 1), "robots[0].definition",
     "no robot definition 'rover'; defined: bot"),
    (lambda t: t.replace('definition = "bot"', 'definition = "bot"\nlookahead = 0.05', 1), "robots[0].lookahead",
     "takes 'lookahead' from its definition robot_definitions.bot"),
    (lambda t: t.replace('definition = "bot"', 'definition = "bot"\ntype = "diffdrive"', 1), "robots[0].type",
     "takes 'type' from its definition"),
    (lambda t: t.replace('[robot_definitions.bot]\nfile', '[robot_definitions.bot]\nfiles', 1),
     "robot_definitions.bot.files", "unknown key"),
    (lambda t: t.replace('left = ["left_hinge"]', 'left = ["left_hing"]', 1), "robot_definitions.bot.wheels.left",
     "no joint 'left_hing'"),
    (lambda t: t.replace("[robot_definitions.bot]", "[robot_definitions.'b/t']", 1), "robot_definitions.b/t",
     "expected"),
])
def test_a_bad_definition_or_reference_exits_2_with_one_line(capsys, tmp_path: Path, edit, key: str, found: str) -> None:
    line = _error_line(capsys, _write(tmp_path, edit(_with_definition("caster_bot.xml", 0.31, 1.0))))
    assert f": {key}: " in line and found in line, line


def test_the_effective_scenario_of_a_definition_reruns_bit_for_bit(tmp_path: Path) -> None:
    """A definition's robot file relative to its scenario is written absolute into the run's scenario.toml."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "caster_bot.xml").write_text((FILES / "caster_bot.xml").read_text())
    text = _with_definition("caster_bot.xml", 0.31, 1.0).replace((FILES / "caster_bot.xml").as_posix(), "robots/caster_bot.xml")
    path = _write(tmp_path, text)
    assert main(["run", str(path), "--out", str(tmp_path / "a")]) == 0
    again = tomllib.loads((tmp_path / "a" / "scenario.toml").read_text())
    assert again["robot_definitions"]["bot"]["file"] == (tmp_path / "robots" / "caster_bot.xml").resolve().as_posix()
    assert main(["run", str(tmp_path / "a" / "scenario.toml"), "--out", str(tmp_path / "b")]) == 0
    a, b = np.load(tmp_path / "a" / "trajectory.npz"), np.load(tmp_path / "b" / "trajectory.npz")
    assert np.array_equal(a["pose"], b["pose"])
