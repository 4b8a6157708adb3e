"""A file robot's own wheel actuators (`actuation = "model"`, robots/model_actuation.py) and a URDF's
`package://` meshes (`package_paths`). caster_bot.xml has velocity servos (kv 0.5) on its wheels, as
users' files have; its torque-actuator variant is written here (`<motor>`)."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.control.base import Command, RobotState
from formation_mj.robots.drive import Drive
from formation_mj.robots.file_robot import FileRobot
from formation_mj.robots.model_actuation import model_drive
from formation_mj.runner import run
from formation_mj.scenario.schema import RobotSpec, load_scenario
from formation_mj.scene.builder import compile_scene, compose
from formation_mj.scene.inspect_robot import inspect_robot
from formation_mj.simulation import Simulation
from tests.robots.file_scenarios import FILES, triangle

TORQUE_LAW = "shojaei_nn_of"  # a follower law commanding wheel torques on a unicycle
RADIUS, MASS = 0.04, 1.25  # caster_bot.xml's wheel radius [m] and mass [kg]


def caster(tmp_path: Path, servo: str = "") -> Path:
    """caster_bot.xml, or with its two servos replaced by `servo` (a format with {j} for the joint)."""
    if not servo:
        return FILES / "caster_bot.xml"
    text = (FILES / "caster_bot.xml").read_text()
    for side in ("left", "right"):
        text = text.replace(f'<velocity name="{side}_servo" joint="{side}_hinge" kv="0.5"/>',
                            servo.format(j=f"{side}_hinge"))
    path = tmp_path / "servo_bot.xml"
    path.write_text(text)
    return path


MOTORS = '<motor joint="{j}" gear="2" ctrlrange="-0.1 0.1"/>'  # torque actuators: 0.2 N m per wheel at most


def model_robot(file: Path) -> FileRobot:
    return FileRobot(file=file, drive_class="differential", left=("left_hinge",), right=("right_hinge",),
                     actuation="model")


def alone(robot: FileRobot) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = RobotSpec(name="r", robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0), controller="",
                     fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    return model, mujoco.MjData(model)


def model_triangle(file: Path, follower: str = "l_psi_fl", duration: float = 20.0) -> str:
    """caster_bot's triangle job (slots 0.31 m) with every robot on its own actuators."""
    text = triangle("caster_bot.xml", 0.31, duration).replace((FILES / "caster_bot.xml").as_posix(), file.as_posix())
    text = re.sub(r"^motor = .*$", 'actuation = "model"', text, flags=re.M)
    return text.replace('controller = "l_psi_fl"', f'controller = "{follower}"')


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_velocity_servos_are_kept_and_read_as_they_are() -> None:
    params, loaded = inspect_robot(model_robot(FILES / "caster_bot.xml"))
    acts = params.actuators
    assert acts is not None and acts.servo == "velocity"
    assert acts.gain == pytest.approx([0.5, 0.5]) and acts.damping == pytest.approx([-0.5, -0.5])
    assert any("kept the file's actuator 'left_servo'" in c for c in loaded.changes)
    # no control or force range in the file: no speed or torque limit
    assert params.motor.no_load_speed == np.inf and params.motor.torque_limit == np.inf


def test_constant_wheel_rate_on_velocity_servos_rolls_at_radius_times_rate() -> None:
    """3 s of a 5 rad/s set point on both servos (gear 1: ctrl is the rate): u = r w within 2 %."""
    model, data = alone(model_robot(FILES / "caster_bot.xml"))
    data.ctrl[[model.actuator(f"r/motor_{j}").id for j in ("left_hinge", "right_hinge")]] = 5.0
    mujoco.mj_step(model, data, nstep=int(3.0 / model.opt.timestep))
    assert data.sensor("r/vel").data[0] == pytest.approx(RADIUS * 5.0, rel=0.02)


def test_the_drive_sets_velocity_servos_to_the_rolling_rates() -> None:
    """(u, omega) = (0.2 m/s, 1 rad/s): set points (u -+ b omega) / r on (left, right), b = 0.1 m."""
    params, _ = inspect_robot(model_robot(FILES / "caster_bot.xml"))
    drive = model_drive(Drive)(params, control_period=0.01)
    state = RobotState(0.0, 0.0, 0.0, 0.1, 0.0, 0.0, wheel_rates=np.array([2.5, 2.5]))
    ctrl = drive.voltages(drive.torques(Command("velocity", (0.2, 1.0)), state), state.wheel_rates)
    assert ctrl == pytest.approx([(0.2 - 0.1) / RADIUS, (0.2 + 0.1) / RADIUS], rel=1e-12)
    with pytest.raises(ValueError, match="velocity commands only"):
        drive.torques(Command("wheel_torque", (0.01, 0.01)), state)


def test_triangle_line_holds_on_the_files_velocity_servos(tmp_path: Path) -> None:
    res = run(load_scenario(_write(tmp_path, model_triangle(FILES / "caster_bot.xml"))))
    assert res.ok, res.reason
    for name in ("f1", "f2"):
        assert res.metrics["robots"][name]["position_error_final_m"] < 0.02
    assert not res.metrics["collision"] and res.trajectory["robot_contacts"].max() == 0


def test_a_torque_law_on_velocity_servos_exits_2_naming_law_and_actuation(capsys, tmp_path: Path) -> None:
    path = _write(tmp_path, model_triangle(FILES / "caster_bot.xml", TORQUE_LAW, duration=1.0))
    assert main(["validate", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    assert len(line.splitlines()) == 1 and "robots[1].controller" in line
    assert TORQUE_LAW in line and "actuation 'model' with velocity servos carries velocity commands only" in line


def test_torque_actuators_accelerate_the_robot_as_newton_says(tmp_path: Path) -> None:
    """0.05 ctrl on both `<motor gear=2>`: 0.1 N m per wheel, F = 2 tau / r = 5 N on the effective
    mass m + 2 I_w / r^2 (wheel spin inertia 0.5 x 0.1 kg x r^2): u(0.5 s) = F / m_e x 0.5 s."""
    robot = model_robot(caster(tmp_path, MOTORS))
    params, _ = inspect_robot(robot)
    assert params.actuators is not None and params.actuators.servo == "torque"
    assert params.motor.torque_limit == pytest.approx(0.2)  # gear 2 x ctrl range 0.1
    model, data = alone(robot)
    data.ctrl[[model.actuator(f"r/motor_{j}").id for j in ("left_hinge", "right_hinge")]] = 0.05
    mujoco.mj_step(model, data, nstep=int(0.5 / model.opt.timestep))
    m_e = MASS + 2 * 0.5 * 0.1 * RADIUS**2 / RADIUS**2
    assert data.sensor("r/vel").data[0] == pytest.approx(2 * 0.1 / RADIUS / m_e * 0.5, rel=0.02)


@pytest.mark.parametrize("follower", [TORQUE_LAW, "l_psi_fl"])
def test_torque_actuators_carry_a_torque_law_and_a_velocity_law(tmp_path: Path, follower: str) -> None:
    file = caster(tmp_path, MOTORS)
    res = run(load_scenario(_write(tmp_path, model_triangle(file, follower, duration=2.0 if follower == TORQUE_LAW
                                                                   else 20.0))))
    assert res.ok, res.reason
    if follower == "l_psi_fl":  # through the drive's velocity loop, as on formation-mj's motors
        for name in ("f1", "f2"):
            assert res.metrics["robots"][name]["position_error_final_m"] < 0.02
    # the recorded torque limit is the file's: gear x control range
    assert res.trajectory["torque_limit"] == pytest.approx([0.2, 0.2, 0.2])


@pytest.mark.parametrize(("servo", "found"), [
    ('<position joint="{j}" kp="2"/>', "position servo"),
    ('<general joint="{j}" dyntype="filter" dynprm="0.05"/>', "activation dynamics"),
    ('<general joint="{j}" biastype="affine" biasprm="0 0 0.5"/>', "velocity bias 0.5 is positive"),
    ('<motor joint="{j}" ctrlrange="0 1"/>', "does not turn the wheel both ways"),
    ("", "has 0 actuators"),
])
def test_actuators_the_drive_cannot_command_exit_2(capsys, tmp_path: Path, servo: str, found: str) -> None:
    file = caster(tmp_path, servo or " ")
    assert main(["validate", str(_write(tmp_path, model_triangle(file, duration=1.0)))]) == 2
    line = capsys.readouterr().err.strip()
    assert "robots[0].actuation" in line and found in line and str(file) in line


def test_a_motor_table_beside_model_actuation_exits_2(capsys, tmp_path: Path) -> None:
    text = model_triangle(FILES / "caster_bot.xml", duration=1.0).replace(
        'actuation = "model"', 'actuation = "model"\nmotor = { k = 0.01 }', 1)
    assert main(["validate", str(_write(tmp_path, text))]) == 2
    assert "robots[0].motor" in capsys.readouterr().err


def test_inspect_and_validate_print_the_actuators(capsys, tmp_path: Path) -> None:
    file = str(FILES / "caster_bot.xml")
    assert main(["inspect", file, "--left", "left_hinge", "--right", "right_hinge", "--actuation", "model"]) == 0
    out = capsys.readouterr().out
    assert "actuation model: velocity servos (kv 0.5, gain 0.5, gear 1)" in out and "carries velocity commands" in out
    assert main(["validate", str(_write(tmp_path, model_triangle(caster(tmp_path, MOTORS), duration=1.0)))]) == 0
    assert "actuation model: torque actuators (gain 1, gear 2)" in capsys.readouterr().out


def test_a_urdf_with_model_actuation_is_refused(capsys, tmp_path: Path) -> None:
    text = triangle("urdf_bot.urdf", 0.4, duration=1.0)
    text = re.sub(r"^motor = .*$", 'actuation = "model"', text, flags=re.M)
    assert main(["validate", str(_write(tmp_path, text))]) == 2
    line = capsys.readouterr().err.strip()
    assert "robots[0].actuation" in line and "a URDF has no actuators" in line
    file = str(FILES / "urdf_bot.urdf")
    assert main(["inspect", file, "--left", "left_wheel_joint", "--right", "right_wheel_joint", "--actuation", "model"]) == 2
    line = capsys.readouterr().err.strip()
    assert f"{file}: actuation: " in line and "a URDF has no actuators" in line


# -- package:// meshes ---------------------------------------------------------------------------------
CUBE_OBJ = "".join(f"v {x} {y} {z}\n" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)) + (
    "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n")


def _package_bot(tmp_path: Path, reference: str) -> Path:
    """urdf_bot.urdf with its base box (0.26 x 0.2 x 0.06 m) as a cube mesh named by `reference`,
    the file in robot/ and the package my_pkg in pkgs/my_pkg (meshes/shell.obj)."""
    (tmp_path / "pkgs" / "my_pkg" / "meshes").mkdir(parents=True, exist_ok=True)
    (tmp_path / "pkgs" / "my_pkg" / "meshes" / "shell.obj").write_text(CUBE_OBJ)
    (tmp_path / "robot").mkdir(exist_ok=True)
    text = (FILES / "urdf_bot.urdf").read_text().replace(
        '<geometry><box size="0.26 0.2 0.06"/></geometry>',
        f'<geometry><mesh filename="{reference}" scale="0.13 0.1 0.03"/></geometry>')
    path = tmp_path / "robot" / "mesh_bot.urdf"
    path.write_text(text)
    return path


def _package_scenario(tmp_path: Path, reference: str, packages: str = '{ my_pkg = "pkgs/my_pkg" }') -> Path:
    file = _package_bot(tmp_path, reference)
    text = triangle("urdf_bot.urdf", 0.41, duration=1.0).replace((FILES / "urdf_bot.urdf").as_posix(), file.as_posix())
    text = text.replace('drive_class = "differential"', f'drive_class = "differential"\npackage_paths = {packages}')
    return _write(tmp_path, text)


def test_package_meshes_resolve_through_package_paths(tmp_path: Path) -> None:
    """The base box as a package:// mesh gives the box's footprint (0.13 x 0.1 half sizes)."""
    path = _package_scenario(tmp_path, "package://my_pkg/meshes/shell.obj")
    robot = load_scenario(path).robots[0].robot_file
    assert robot is not None and robot.package_paths == {"my_pkg": (tmp_path / "pkgs" / "my_pkg").resolve()}
    params, _ = inspect_robot(robot)
    assert np.abs(params.footprint.vertices).max(axis=0) == pytest.approx([0.13, 0.1])
    assert main(["validate", str(path)]) == 0


@pytest.mark.parametrize(("reference", "packages", "key", "found"), [
    ("package://my_pkg/../../outside.obj", '{ my_pkg = "pkgs/my_pkg" }', "mesh", "lies outside"),
    ("package://other_pkg/meshes/shell.obj", '{ my_pkg = "pkgs/my_pkg" }', "package_paths", "package 'other_pkg'"),
    ("package://my_pkg/meshes/shell.obj", '{ my_pkg = "no/such" }', "package_paths.my_pkg", "no folder"),
    ("package://my_pkg/meshes/shell.obj", '{ "my-pkg" = "pkgs/my_pkg" }', "package_paths.my-pkg", "ROS package name"),
])
def test_package_paths_refusals_exit_2(capsys, tmp_path: Path, reference: str, packages: str, key: str,
                                       found: str) -> None:
    (tmp_path / "outside.obj").write_text(CUBE_OBJ)
    path = _package_scenario(tmp_path, reference, packages)
    assert main(["validate", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    assert len(line.splitlines()) == 1 and f"robots[0].{key}" in line and found in line


LIMITED = '<velocity joint="{j}" kv="0.5" ctrlrange="-10 10" forcerange="-0.05 0.05"/>'  # 10 rad/s, 0.05 N m


def test_the_limits_are_the_actuators_ranges(capsys, tmp_path: Path) -> None:
    """A servo's control range bounds the rate it holds (10 rad/s: 0.4 m/s at the rim), its force range
    the torque; a start speed above the rim speed exits 2, as for a motor's no-load speed."""
    file = caster(tmp_path, LIMITED)
    params, _ = inspect_robot(model_robot(file))
    assert params.motor.no_load_speed == pytest.approx(10.0) and params.motor.torque_limit == pytest.approx(0.05)
    text = model_triangle(file, duration=1.0).replace('controller = "kanayama"', 'controller = "kanayama"\n'
                                                       "velocity = [0.45, 0.0]", 1)
    assert main(["validate", str(_write(tmp_path, text))]) == 2
    line = capsys.readouterr().err
    assert "robots[0].velocity" in line and "expected at most 0.4 m/s" in line


def test_model_actuation_in_batched_worlds_and_beside_dc_motors(tmp_path: Path) -> None:
    """Two worlds of the model-actuated triangle (2 s) in one Simulation equal runs alone; a leader on
    formation-mj's motors beside followers on their own servos runs (their drives are banked apart)."""
    path = _write(tmp_path, model_triangle(FILES / "caster_bot.xml", duration=2.0))
    sim = Simulation([path, path])
    sim.reset()
    while not sim.done:
        sim.step()
    results = sim.result()
    assert all(r.ok for r in results)
    single = run(load_scenario(path))
    assert np.array_equal(results[1].trajectory["pose"], single.trajectory["pose"])
    mixed = triangle("caster_bot.xml", 0.31, 2.0)
    head, sep, rest = mixed.partition('name = "f1"')
    mixed = head + sep + re.sub(r"^motor = .*$", 'actuation = "model"', rest, flags=re.M)
    res = run(load_scenario(_write(tmp_path, mixed)))
    assert res.ok, res.reason
    assert np.isfinite(res.trajectory["voltage"][:-1, :, :2]).all()


def test_package_paths_are_written_absolute_and_inspect_takes_them(capsys, tmp_path: Path) -> None:
    """The run folder's scenario.toml runs again bit for bit (its package folders absolute), and
    `inspect --package` resolves the same mesh."""
    path = _package_scenario(tmp_path, "package://my_pkg/meshes/shell.obj")
    assert main(["run", str(path), "--out", str(tmp_path / "a")]) == 0
    assert main(["run", str(tmp_path / "a" / "scenario.toml"), "--out", str(tmp_path / "b")]) == 0
    a, b = np.load(tmp_path / "a" / "trajectory.npz"), np.load(tmp_path / "b" / "trajectory.npz")
    assert np.array_equal(a["pose"], b["pose"])
    capsys.readouterr()
    file = str(tmp_path / "robot" / "mesh_bot.urdf")
    args = ["inspect", file, "--left", "left_wheel_joint", "--right", "right_wheel_joint"]
    assert main([*args, "--package", f"my_pkg={tmp_path / 'pkgs' / 'my_pkg'}"]) == 0
    assert "footprint: 4 vertices" in capsys.readouterr().out
    assert main(args) == 2
    assert "package 'my_pkg', which is not in package_paths (none given)" in capsys.readouterr().err
