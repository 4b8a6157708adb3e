"""File robots reused: named robot definitions shared by several robots, a shipped robot's own file
given through `file =` (the same compiled model and trajectory as the shipped type), the nominal
plant's skid factor for skid-steer file robots, and file robots under the safety filter."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from formation_mj import Simulation
from formation_mj.cli import main
from formation_mj.prepare import prepare
from formation_mj.resources import mjcf_dir, scenario_path
from formation_mj.robots import file_robot
from formation_mj.runner import run
from formation_mj.scenario.schema import load_scenario, parse_scenario
from formation_mj.scene.inspect_robot import inspect_robot
from formation_mj.sim.nominal_skid import skid_factors, skid_rule
from tests.robots.file_scenarios import FILES, ROBOTS, robot_keys, triangle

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


# ---- 2. a shipped robot through `file =` ----------------------------------------------------------

# what a user writes into a copy of diffdrive.xml for the seed004 preset (triangle_line's robots):
# the preset's chassis radius, half track and look-ahead on the elements they belong to
SEED004_EDITS = (('<geom name="chassis" class="chassis"/>', '<geom name="chassis" class="chassis" size="0.045 0.015"/>'),
                 ('<body name="wheel_left" pos="0 0.045 0">', '<body name="wheel_left" pos="0 0.04 0">'),
                 ('<body name="wheel_right" pos="0 -0.045 0">', '<body name="wheel_right" pos="0 -0.04 0">'),
                 ('<site name="lookahead" pos="0.05 0 0"/>', '<site name="lookahead" pos="0.06 0 0"/>'))
# shipped scenario -> (its robots' preset, the edits that write that preset into the file)
THROUGH_FILE = {"seed002_task1_string_circle": ("seed002", ()), "triangle_line": ("seed004", SEED004_EDITS)}


def _shipped_through_file(name: str, folder: Path) -> dict:
    """A shipped scenario with every diff-drive robot given by the shipped diff-drive file, as it is
    (seed002 is the file as it is) or with its preset's numbers written into a copy."""
    preset, edits = THROUGH_FILE[name]
    file = SHIPPED_DIFFDRIVE
    if edits:
        text = SHIPPED_DIFFDRIVE.read_text()
        for old, new in edits:
            assert text.count(old) == 1
            text = text.replace(old, new)
        file = folder / "diffdrive.xml"
        file.write_text(text)
    data = tomllib.loads(scenario_path(name).read_text())
    for robot in data["robots"]:
        assert robot.pop("type") == "diffdrive" and robot.pop("preset") == preset
        robot.update(file=file.as_posix(), drive_class="differential",
                     wheels={"left": ["wheel_left"], "right": ["wheel_right"]})
    return data


@pytest.mark.parametrize("plant", ["mujoco", "nominal"])
@pytest.mark.parametrize("name", list(THROUGH_FILE))
def test_a_shipped_robot_through_file_is_the_shipped_robot(tmp_path: Path, name: str, plant: str) -> None:
    """seed002 task 1 with its three diff-drives given as `file = assets/mjcf/diffdrive/diffdrive.xml`
    (no motor table: the file's own DC motors are kept; its origin and lookahead sites too), and
    triangle_line with a copy that has the seed004 preset's numbers: the compiled model is the
    shipped one field by field (tools/trajectory_baseline.py's comparison), and 2 s of the run are
    the shipped run's, bit for bit."""
    tool = _baseline_tool()
    shipped = load_scenario(scenario_path(name))
    through = parse_scenario(_shipped_through_file(name, tmp_path), name=name, source=str(scenario_path(name)))
    assert all(r.robot_file is not None for r in through.robots)
    if plant == "mujoco":
        assert tool.diff(tool.model_arrays(prepare(shipped).model), tool.model_arrays(prepare(through).model), False) == []
    a, b = run(shipped, plant=plant, duration=2.0), run(through, plant=plant, duration=2.0)
    assert a.status == b.status and a.reason == b.reason
    assert list(b.trajectory["robot_types"]) == ["file_differential"] * 3  # the record names the type it ran
    _same_trajectory(a.trajectory, b.trajectory, but=("robot_types",))


def _robot(file: Path, **keys) -> file_robot.FileRobot:
    return file_robot.FileRobot(file=file, drive_class="differential", left=("wheel_left",), right=("wheel_right",),
                                **keys)


def test_the_shipped_files_sites_and_motors_are_kept() -> None:
    params, loaded = inspect_robot(_robot(SHIPPED_DIFFDRIVE))
    assert loaded.changes == () and loaded.lookahead_rule == "the file's site 'lookahead'"
    assert params.lookahead == 0.05 and params.motor.gear == 20.0 and params.motor.resistance == pytest.approx(5.0)
    # with a motor table the file's motors are replaced by the table's
    replaced, loaded = inspect_robot(_robot(SHIPPED_DIFFDRIVE, motor=MOTOR))
    assert replaced.motor.resistance == pytest.approx(1.0) and any("removed the file's actuator 'motor_left'" in c
                                                                   for c in loaded.changes)


@pytest.mark.parametrize(("edit", "keys", "key", "found"), [
    (None, {"lookahead": 0.06}, "lookahead", "the file's site 'lookahead' gives it"),
    (None, {"heading": 0.1}, "heading_deg", "the file's site 'origin' gives the origin and heading"),
    (('<site name="lookahead" pos="0.05 0 0"/>', '<site name="lookahead" pos="0.05 0.01 0"/>'), {}, "file",
     "site 'lookahead' is not ahead of site 'origin' on its forward axis"),
    (('"origin"', '"centre"'), {}, "file", "a site is named 'lookahead' but none 'origin'"),
    (('<site name="origin" pos="0 0 0"/>', '<site name="origin" pos="0 0 0" euler="0.2 0 0"/>'), {}, "file",
     "site 'origin' is tilted"),
    (('<general name="motor_left" class="motor" joint="wheel_left"/>', ""), {}, "motor",
     "the file's wheel actuators are not formation-mj's DC motors"),
])
def test_a_file_site_or_motor_that_breaks_the_contract_is_refused(tmp_path: Path, edit, keys: dict, key: str,
                                                                  found: str) -> None:
    path = SHIPPED_DIFFDRIVE
    if edit is not None:
        text = SHIPPED_DIFFDRIVE.read_text()
        assert edit[0] in text
        path = tmp_path / "diffdrive.xml"
        path.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(file_robot.RobotFileError) as err:
        file_robot.load_file_robot(_robot(path, **keys))
    assert err.value.key == key and found in err.value.found, err.value


# ---- 3. the nominal plant's skid factor ------------------------------------------------------------

def _circle(file: str, skid: str = "") -> str:
    """One file robot alone, a Kanayama leader on a circle of 0.4 m at 0.1 m/s."""
    return (f'duration_s = 2.0\nplant = "nominal"\n[arena]\nhalf_size_m = [5.0, 5.0]\n[reference]\ntype = "velocity"\n'
            f'v = 0.1\nomega = 0.25\n[[robots]]\nname = "r"\n{robot_keys(file)}{skid}pose = [0.0, 0.0, 0.0]\n'
            'controller = "kanayama"\n')


def _skid_of_run(res) -> np.ndarray:
    """Yaw rate over (v_R - v_L) / track at each instant it turns, with v = r w along each wheel's drive axis."""
    p = res.params[0]
    rims = res.trajectory["wheel_rate"][:, 0, : p.n_wheels] * p.wheel_radius * p.wheel_axes[:, 0]
    left, right = p.wheel_positions[:, 1] > 0, p.wheel_positions[:, 1] < 0
    track = p.wheel_positions[left, 1].mean() - p.wheel_positions[right, 1].mean()
    omega = res.trajectory["vel"][:, 0, 2]
    turning = np.abs(omega) > 0.05
    assert turning.sum() > 50
    return omega[turning] / ((rims[turning][:, right].mean(axis=1) - rims[turning][:, left].mean(axis=1)) / track)


def test_the_skid_rule_from_the_wheel_layout() -> None:
    """Four wheels at x = +-0.1 m, track 0.26 m: chi = b^2 / (b^2 + a^2) = 0.13^2 / (0.13^2 + 0.1^2);
    wheels on one axle (a caster robot): chi = 1 exactly."""
    skid, _ = inspect_robot(file_robot.FileRobot(file=FILES / "skid_bot.xml", drive_class="differential",
                                                 left=tuple(ROBOTS["skid_bot.xml"][0]),
                                                 right=tuple(ROBOTS["skid_bot.xml"][1]), motor=MOTOR))
    assert skid_rule(skid) == pytest.approx(0.13**2 / (0.13**2 + 0.1**2), rel=1e-9)
    caster, _ = inspect_robot(file_robot.FileRobot(file=FILES / "caster_bot.xml", drive_class="differential",
                                                   left=("left_hinge",), right=("right_hinge",), motor=MOTOR))
    assert skid_rule(caster) == 1.0


def test_inspect_prints_the_skid_rule_of_a_skid_steer_robot(capsys) -> None:
    left, right = ROBOTS["skid_bot.xml"]
    assert main(["inspect", str(FILES / "skid_bot.xml"), "--left", ",".join(left), "--right", ",".join(right)]) == 0
    assert "nominal plant: skid factor 0.628 (b^2 / (b^2 + a^2)" in capsys.readouterr().out
    assert main(["inspect", str(FILES / "caster_bot.xml"), "--left", "left_hinge", "--right", "right_hinge"]) == 0
    assert "skid factor" not in capsys.readouterr().out


@pytest.mark.parametrize(("skid", "chi"), [("", 0.13**2 / (0.13**2 + 0.1**2)), ("skid_factor = 0.4\n", 0.4)])
def test_a_nominal_skid_steer_robot_turns_by_its_skid_factor(tmp_path: Path, skid: str, chi: float) -> None:
    """On the nominal plant a skid-steer file robot's yaw rate is chi (v_R - v_L) / track at every
    instant: chi from the wheel layout (the rule) or the scenario's `skid_factor`; a caster robot's is 1."""
    res = run(load_scenario(_write(tmp_path, _circle("skid_bot.xml", skid))))
    assert res.ok, res.reason
    assert np.allclose(_skid_of_run(res), chi, rtol=1e-9)
    caster = run(load_scenario(_write(tmp_path, _circle("caster_bot.xml"), "caster.toml")))
    assert np.allclose(_skid_of_run(caster), 1.0, rtol=1e-9)


def test_shipped_robots_keep_the_plain_unicycle() -> None:
    for name in ("triangle_line", "omni_wedge_line", "seed003_type11_pair"):
        sc = load_scenario(scenario_path(name))
        assert skid_factors(sc.robots, prepare(sc).params) == [1.0] * len(sc.robots)


def test_a_skid_factor_out_of_range_exits_2(capsys, tmp_path: Path) -> None:
    line = _error_line(capsys, _write(tmp_path, _circle("skid_bot.xml", "skid_factor = 1.5\n")))
    assert ": robots[0].skid_factor: " in line and "(0, 1]" in line


# ---- 4. file robots under the safety filter --------------------------------------------------------

OMNI_KEYS = {"drive_class": "omni", "wheels": {"joints": ["wheel_0_axle", "wheel_1_axle", "wheel_2_axle"]}}


def _keys(file: str) -> dict:
    """The file keys of a test robot file: an omni robot's wheels, or a differential robot's sides."""
    if file == "omni3_bot.xml":
        return {"file": (FILES / file).as_posix(), **OMNI_KEYS, "motor": MOTOR}
    left, right = ROBOTS[file]
    gear = 50.0 if file == "skid_bot.xml" else 20.0  # as tests/robots/file_scenarios.py's GEAR
    return {"file": (FILES / file).as_posix(), "drive_class": "differential", "wheels": {"left": left, "right": right},
            "motor": {**MOTOR, "gear": gear}}


def _head_on(filtered: bool, gap: float = 1.2, file: str = "caster_bot.xml") -> dict:
    """Two file robots, external velocity commands, facing each other `gap` apart."""
    keys = _keys(file)
    data = {"name": "head_on", "duration_s": 4.0, "arena": {"half_size_m": [3.0, 3.0]},
            "robots": [{"name": "a", **keys, "pose": [-gap / 2, 0.0, 0.0], "controller": "external",
                        "gains": {"command": "velocity"}},
                       {"name": "b", **keys, "pose": [gap / 2, 0.02, math.pi], "controller": "external",
                        "gains": {"command": "velocity"}}]}
    if filtered:
        data["safety"] = {"filter": {"margin_m": 0.01, "point_ahead_m": 0.0}}
    return data


@pytest.mark.parametrize("plant", ["mujoco", "nominal"])
def test_file_robots_driven_head_on_stop_short_with_the_filter_and_touch_without(plant: str) -> None:
    def drive(data: dict):
        sim = Simulation(parse_scenario(data, name="head_on"), plant=plant)
        sim.reset()
        while not sim.done:
            sim.step({"a": [0.3, 0.0], "b": [0.3, 0.0]})
        return sim.result()[0]

    free = drive(_head_on(False))
    assert free.metrics["collision"], "the test law must drive the pair into each other"
    safe = drive(_head_on(True))
    assert safe.ok, safe.reason
    assert not safe.metrics["collision"]
    # the barrier discs about the axles (point_ahead_m = 0) have the box shell's circumradius
    # hypot(0.1, 0.07) = 0.122 m: nose to nose the shells (0.1 m half length) stop where the discs
    # are the margin apart, 2 (0.122 - 0.1) + 0.01 = 0.054 m (measured 0.0549 / 0.0548 m)
    clearance = np.nanmin(safe.trajectory["min_clearance_m"])
    assert clearance == pytest.approx(2 * (math.hypot(0.1, 0.07) - 0.1) + 0.01, abs=0.003)
    assert safe.trajectory["filter_changed"].any() and not safe.trajectory["filter_fallback"].any()


@pytest.mark.parametrize("file", ["skid_bot.xml", "urdf_bot.urdf", "omni3_bot.xml"])
def test_each_file_robot_stops_short_under_the_filter_and_touches_without(file: str) -> None:
    """The other robot files (skid-steer, URDF, omni) driven head-on on MuJoCo: contact without the
    filter, none with it, and no braking fallback."""
    width = 3 if file == "omni3_bot.xml" else 2
    command = [0.3] + [0.0] * (width - 1)

    def drive(data: dict):
        sim = Simulation(parse_scenario(data, name="head_on"))
        sim.reset()
        while not sim.done:
            sim.step({"a": command, "b": command})
        return sim.result()[0]

    assert drive(_head_on(False, 1.4, file)).metrics["collision"], "the test law must drive the pair into each other"
    safe = drive(_head_on(True, 1.4, file))
    assert safe.ok and not safe.metrics["collision"], safe.reason
    assert safe.trajectory["filter_changed"].any() and not safe.trajectory["filter_fallback"].any()
