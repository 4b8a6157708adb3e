"""Robots from their own MJCF or URDF file (robots/file_robot.py): what is read from the file, open-loop
rolling, the triangle formation, contacts, batched worlds and bad mappings. The robot files in
tests/robots/files are written in users' styles (degrees, floors and lights, velocity servos,
contype=0 conaffinity=1 everywhere, a condim=1 chassis, a URDF), not formation-mj's contract."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.robots.file_robot import FileRobot
from formation_mj.runner import run
from formation_mj.scenario.schema import RobotSpec, load_scenario
from formation_mj.scene.builder import compile_scene, compose
from formation_mj.scene.inspect_robot import inspect_robot
from tests.robots.file_scenarios import FILES, ROBOTS, assert_two_worlds_equal_runs_alone, robot_keys, triangle

MOTOR = {"k": 0.01, "resistance": 1.0, "gear": 20.0, "v_max": 12.0, "i_max": 2.0, "rotor_inertia": 1e-6}
# the values written in each file: total mass [kg], wheel radius [m], track [m]
WRITTEN = {"caster_bot.xml": (1.25, 0.04, 0.2), "skid_bot.xml": (3.8, 0.05, 0.26), "urdf_bot.urdf": (2.6, 0.06, 0.3),
           "sideways_bot.xml": (1.0, 0.03, 0.16)}


def file_robot(file: str, **kw) -> FileRobot:
    left, right = ROBOTS[file]
    return FileRobot(file=FILES / file, drive_class="differential", left=tuple(left), right=tuple(right),
                     motor=MOTOR, **kw)


@pytest.mark.parametrize("file", list(ROBOTS))
def test_inspect_reads_what_the_file_says(file: str) -> None:
    params, _ = inspect_robot(file_robot(file))
    mass, radius, track = WRITTEN[file]
    assert params.mass == pytest.approx(mass, rel=1e-9)
    assert params.wheel_radius == pytest.approx(radius, rel=1e-9)
    ys = params.wheel_positions[:, 1]
    assert ys[ys > 0].mean() - ys[ys < 0].mean() == pytest.approx(track, rel=1e-9)
    assert params.n_wheels == len(ROBOTS[file][0]) * 2
    # forward is perpendicular to the axle: every drive direction is +-x
    assert np.allclose(np.abs(params.wheel_axes[:, 0]), 1.0)


def test_origin_and_heading_follow_the_axle_and_can_be_given() -> None:
    """sideways_bot's file has forward along -y and the axle 0.03 m off its body origin."""
    params, loaded = inspect_robot(file_robot("sideways_bot.xml"))
    assert loaded.origin == pytest.approx((0.0, 0.03)) and math.degrees(loaded.heading) == pytest.approx(-90.0)
    assert params.lookahead == pytest.approx(0.07)  # the plate's front edge, 0.07 m ahead of the axle
    assert params.com_offset == pytest.approx(-(0.8 * 0.05 + 0.2 * 0.03) + 0.03)
    given, loaded = inspect_robot(file_robot("sideways_bot.xml", origin=(0.0, 0.0), heading=-math.pi / 2))
    assert loaded.origin == (0.0, 0.0) and given.com_offset == pytest.approx(-(0.8 * 0.05 + 0.2 * 0.03))


def test_collision_changes_are_listed_and_wheels_are_not_chassis() -> None:
    params, loaded = inspect_robot(file_robot("caster_bot.xml"))
    changes, rule = loaded.changes, loaded.lookahead_rule
    assert any("removed the file's actuator 'left_servo'" in c for c in changes)
    assert any("'shell': contype/conaffinity 0/1 -> 2/3" in c for c in changes)
    # the footprint is the shell box alone (0.1 x 0.07 half sizes), not the wheels 0.1 m out
    assert np.abs(params.footprint.vertices).max(axis=0) == pytest.approx([0.1, 0.07])
    assert params.lookahead == pytest.approx(0.1) and "front edge" in rule
    _, skid = inspect_robot(file_robot("skid_bot.xml"))
    assert any("condim 1 -> 3" in c for c in skid.changes)
    given, loaded = inspect_robot(file_robot("caster_bot.xml", lookahead=0.05))
    assert given.lookahead == pytest.approx(0.05) and loaded.lookahead_rule == "given"


def _held(file: str, volts: tuple[float, float], seconds: float = 3.0) -> tuple[float, float, float, float]:
    """(body speed u, yaw rate, mean left wheel rate, mean right wheel rate) after `seconds` of
    constant voltages (left, right) on one robot alone."""
    robot = file_robot(file)
    spec = RobotSpec(name="r", robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0), controller="",
                     fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    data = mujoco.MjData(model)
    n = len(robot.left)
    data.ctrl[:] = [volts[0]] * n + [volts[1]] * n  # motors: left wheels first
    mujoco.mj_step(model, data, nstep=int(seconds / model.opt.timestep))
    vel = data.sensor("r/vel").data[0]
    gyro = data.sensor("r/gyro").data[2]
    left = np.mean([data.sensor(f"r/{j}_vel").data[0] for j in robot.left])
    right = np.mean([data.sensor(f"r/{j}_vel").data[0] for j in robot.right])
    return float(vel), float(gyro), float(left), float(right)


@pytest.mark.parametrize("file", list(ROBOTS))
def test_constant_wheel_command_rolls_at_the_read_radius(file: str) -> None:
    """3 s of 3 V on every wheel: the body speed is within 2 % of r times the wheel rate, with r as read;
    the right wheels of skid_bot turn about -y, so their voltage is negated to roll forward."""
    params, _ = inspect_robot(file_robot(file))
    sign = -1.0 if file == "skid_bot.xml" else 1.0
    u, _, left, right = _held(file, (3.0, sign * 3.0))
    drive = params.wheel_axes[:, 0]
    rim = params.wheel_radius * np.mean([left * drive[0], right * drive[-1]])
    assert u > 0.2
    assert u == pytest.approx(rim, rel=0.02)


def test_skid_steer_turns_in_place_with_scrub() -> None:
    """Opposite voltages on skid_bot's sides: it turns in place at a rate between 15 % and 50 % of
    the no-slip rate r (w_R - w_L) / track: the wheels scrub sideways (wheelbase 0.2 m, track 0.26 m,
    tyre friction 1) and slip along their rims (measured: 23 %)."""
    params, _ = inspect_robot(file_robot("skid_bot.xml"))
    u, omega, left, right = _held("skid_bot.xml", (-3.0, -3.0))  # left backward, right (axis -y) forward
    kinematic = params.wheel_radius * (-right - left) / 0.26
    assert abs(u) < 0.02
    assert 0.15 * kinematic < omega < 0.5 * kinematic, (omega, kinematic)


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("file", list(ROBOTS))
def test_triangle_line_holds_with_file_robots(file: str, tmp_path: Path) -> None:
    """triangle_line's job with slots at 2.5 x the footprint's circumradius: every follower ends within 2 cm
    of its slot and no robot touches another."""
    params, _ = inspect_robot(file_robot(file))
    slot = 2.5 * float(np.max(np.linalg.norm(params.footprint.vertices, axis=1)) + params.footprint.radius)
    res = run(load_scenario(_write(tmp_path, triangle(file, slot))))
    assert res.ok, res.reason
    for name in ("f1", "f2"):
        assert res.metrics["robots"][name]["position_error_final_m"] < 0.02
    assert not res.metrics["collision"]
    assert res.trajectory["robot_contacts"].max() == 0


def test_two_file_robots_driven_into_each_other_touch(tmp_path: Path) -> None:
    """Two caster_bots (every geom contype=0 in the file: copies would never touch) on crossing lines."""
    rows = []
    for name, x, heading in (("a", -0.6, 0.0), ("b", 0.6, math.pi)):
        rows.append(f'[[robots]]\nname = "{name}"\n{robot_keys("caster_bot.xml")}pose = [{x}, 0.0, {heading}]\n'
                    f'controller = "kanayama"\n[robots.reference]\ntype = "line"\nstart = [{x}, 0.0]\n'
                    f'heading = {heading}\nspeed = 0.3\n')
    text = "duration_s = 4.0\n[arena]\nhalf_size_m = [5.0, 5.0]\n" + "\n".join(rows)
    path = _write(tmp_path, text)
    res = run(load_scenario(path))
    assert res.metrics["collision"]
    assert res.trajectory["robot_contacts"].max() > 0
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--fail-on-collision"]) == 4


def test_file_robots_in_batched_worlds_and_the_stepping_simulation(tmp_path: Path) -> None:
    """Two worlds of the caster_bot triangle (2 s) step in one Simulation; each world equals a run alone."""
    path = _write(tmp_path, triangle("caster_bot.xml", 0.31, duration=2.0))
    assert_two_worlds_equal_runs_alone(path)


def _inspect_line(capsys, *argv: str) -> tuple[int, str]:
    code = main(["inspect", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return code, err[0]


@pytest.mark.parametrize(("left", "right", "key", "found"), [
    ("left_hinge,nope", "right_hinge", "wheels.left", "no joint 'nope'"),
    ("left_hinge", "left_hinge", "wheels.right", "given twice"),
])
def test_bad_mappings_exit_2_with_one_line(capsys, left: str, right: str, key: str, found: str) -> None:
    file = str(FILES / "caster_bot.xml")
    code, line = _inspect_line(capsys, file, "--left", left, "--right", right)
    assert code == 2 and file in line and f": {key}: " in line and found in line


def test_a_joint_that_is_not_a_hinge_or_moves_no_geom_exits_2(capsys, tmp_path: Path) -> None:
    text = (FILES / "caster_bot.xml").read_text()
    slide = tmp_path / "slide.xml"
    slide.write_text(text.replace('name="left_hinge" type="hinge"', 'name="left_hinge" type="slide"'))
    code, line = _inspect_line(capsys, str(slide), "--left", "left_hinge", "--right", "right_hinge")
    assert code == 2 and "wheels.left" in line and "slide joint, expected a hinge" in line
    bare = tmp_path / "bare.xml"
    wheel = '<geom type="cylinder" size="0.04 0.01" euler="90 0 0" mass="0.1"/>\n      </body>\n      <body name="right_wheel"'
    inertial = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>\n      </body>\n      <body name="right_wheel"'
    bare.write_text(text.replace(wheel, inertial))
    code, line = _inspect_line(capsys, str(bare), "--left", "left_hinge", "--right", "right_hinge")
    assert code == 2 and "wheels.left" in line and "no collision geom" in line


def test_a_urdf_the_compiler_rejects_exits_2(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text((FILES / "urdf_bot.urdf").read_text().replace('<parent link="base_link"/><child link="left_wheel_link"/>',
                                                                  '<parent link="base_link"/><child link="no_link"/>'))
    code, line = _inspect_line(capsys, str(bad), "--left", "left_wheel_joint", "--right", "right_wheel_joint")
    assert code == 2 and str(bad) in line and ": file: " in line and "MuJoCo" in line


def test_a_scenario_with_a_bad_mapping_or_fidelity_beside_file_exits_2(capsys, tmp_path: Path) -> None:
    text = triangle("caster_bot.xml", 0.31, duration=1.0)
    path = _write(tmp_path, text.replace('left = ["left_hinge"]', 'left = ["left_hing"]', 1))
    assert main(["validate", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    assert "robots[0].wheels.left" in line and "caster_bot.xml" in line and "no joint 'left_hing'" in line
    path = _write(tmp_path, text.replace('drive_class = "differential"', 'drive_class = "differential"\nfidelity = "fast"', 1))
    assert main(["validate", str(path)]) == 2
    assert "robots[0].fidelity" in capsys.readouterr().err


def test_validate_prints_what_it_read(capsys, tmp_path: Path) -> None:
    assert main(["validate", str(_write(tmp_path, triangle("urdf_bot.urdf", 0.41, duration=1.0)))]) == 0
    out = capsys.readouterr().out
    assert "mass 2.6 kg" in out and "radius 0.06 m, track 0.3 m" in out and "changed: caster geom" in out


def test_the_effective_scenario_runs_again_bit_for_bit_from_the_run_folder(tmp_path: Path) -> None:
    """A robot file given relative to its scenario is written absolute into the run's scenario.toml."""
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "caster_bot.xml").write_text((FILES / "caster_bot.xml").read_text())
    text = triangle("caster_bot.xml", 0.31, duration=1.0)
    text = text.replace((FILES / "caster_bot.xml").as_posix(), "robots/caster_bot.xml")
    path = _write(tmp_path, text)
    assert main(["run", str(path), "--out", str(tmp_path / "a")]) == 0
    assert main(["run", str(tmp_path / "a" / "scenario.toml"), "--out", str(tmp_path / "b")]) == 0
    a, b = np.load(tmp_path / "a" / "trajectory.npz"), np.load(tmp_path / "b" / "trajectory.npz")
    assert np.array_equal(a["pose"], b["pose"])


CUBE_OBJ = "".join(f"v {x} {y} {z}\n" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)) + (
    "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n")


def _mesh_bot(tmp_path: Path, mesh_file: str) -> Path:
    """caster_bot with its shell as a mesh (a 0.2 x 0.14 x 0.04 m box) in meshes/ under `meshdir`."""
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (tmp_path / "meshes" / "shell.obj").write_text(CUBE_OBJ)
    text = (FILES / "caster_bot.xml").read_text()
    text = text.replace('<option timestep="0.002"/>', f'<compiler meshdir="meshes"/>\n  <asset><mesh name="shell" '
                        f'file="{mesh_file}" scale="0.1 0.07 0.02"/></asset>')
    text = text.replace('type="box" size="0.1 0.07 0.02"', 'type="mesh" mesh="shell"')
    path = tmp_path / "bot" / "mesh_bot.xml" if mesh_file.startswith("..") else tmp_path / "mesh_bot.xml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text)
    return path


def test_meshes_resolve_relative_to_the_robot_file_and_outside_is_refused(capsys, tmp_path: Path) -> None:
    path = _mesh_bot(tmp_path, "shell.obj")
    robot = FileRobot(file=path, drive_class="differential", left=("left_hinge",), right=("right_hinge",), motor=MOTOR)
    params, _ = inspect_robot(robot)  # compiled from the test's working directory, not the file's
    assert np.abs(params.footprint.vertices).max(axis=0) == pytest.approx([0.1, 0.07])
    outside = _mesh_bot(tmp_path, "../../outside.obj")
    (tmp_path / "outside.obj").write_text(CUBE_OBJ)
    code, line = _inspect_line(capsys, str(outside), "--left", "left_hinge", "--right", "right_hinge")
    assert code == 2 and ": mesh: " in line and "outside the robot file's folder" in line


@pytest.mark.parametrize(("file", "why"), [("urdf_bot.urdf", "a URDF has no actuators")])
def test_model_actuation_is_refused_with_the_reason(capsys, tmp_path: Path, file: str, why: str) -> None:
    text = triangle(file, 0.4, duration=1.0).replace('drive_class = "differential"',
                                                      'drive_class = "differential"\nactuation = "model"', 1)
    assert main(["validate", str(_write(tmp_path, text))]) == 2
    line = capsys.readouterr().err.strip()
    assert "robots[0].actuation" in line and why in line and file in line


def test_the_chassis_is_named_when_the_file_has_several_top_level_bodies(capsys, tmp_path: Path) -> None:
    text = (FILES / "caster_bot.xml").read_text().replace(
        '    <body name="base"', '    <body name="marker" pos="1 1 0.1"><geom type="box" size="0.05 0.05 0.05"/></body>\n'
        '    <body name="base"')
    path = tmp_path / "two.xml"
    path.write_text(text)
    code, line = _inspect_line(capsys, str(path), "--left", "left_hinge", "--right", "right_hinge")
    assert code == 2 and ": chassis: " in line and "2 top-level bodies" in line
    robot = FileRobot(file=path, drive_class="differential", left=("left_hinge",), right=("right_hinge",), motor=MOTOR,
                      chassis="base")
    params, _ = inspect_robot(robot)
    assert params.mass == pytest.approx(1.25)  # the marker body is not the robot's


def test_a_file_with_a_name_formation_mj_adds_exits_2(capsys, tmp_path: Path) -> None:
    path = tmp_path / "site.xml"
    text = (FILES / "caster_bot.xml").read_text()
    # on the chassis a site 'origin' is the robot's origin (tests/robots/test_file_robot_reuse.py); elsewhere it clashes
    path.write_text(text.replace('<joint name="left_hinge"', '<site name="origin"/><joint name="left_hinge"'))
    code, line = _inspect_line(capsys, str(path), "--left", "left_hinge", "--right", "right_hinge")
    assert code == 2 and ": file: " in line and "a site is named 'origin'" in line
