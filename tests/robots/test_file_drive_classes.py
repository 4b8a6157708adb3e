"""The `omni` and `carlike` drive classes of file robots (robots/file_omni.py, robots/file_carlike.py):
what is read from the file, open-loop rolling at the read radius, the triangle formation, every
shipped law of the class for 2 s, and bad mappings. The robot files are written in users' styles:
tests/robots/files/omni3_bot.xml (three omni wheels at 120 deg with passive roller hinges, degrees,
MuJoCo's default collision bits), car_bot.xml (rear-wheel drive, a steered front axle, mirrored
wheel axes, the file's own servos) and ackermann_bot.xml (the same car with a steering knuckle per
front wheel)."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj.cli import main
from formation_mj.control.controllers import all_controllers
from formation_mj.robots.file_carlike import ackermann
from formation_mj.robots.file_robot import FileRobot
from formation_mj.robots.read_params import circumradius
from formation_mj.runner import run
from formation_mj.scenario.schema import RobotSpec, load_scenario
from formation_mj.scene.builder import compile_scene, compose
from formation_mj.scene.inspect_robot import inspect_robot
from tests.robots.file_scenarios import assert_two_worlds_equal_runs_alone

FILES = Path(__file__).parent / "files"
OMNI, CAR, ACKERMANN = FILES / "omni3_bot.xml", FILES / "car_bot.xml", FILES / "ackermann_bot.xml"
OMNI_WHEELS = ("wheel_0_axle", "wheel_1_axle", "wheel_2_axle")
MOTOR = {"k": 0.01, "resistance": 1.0, "gear": 20.0, "v_max": 12.0, "i_max": 2.0, "rotor_inertia": 1e-6}
MOTOR_TOML = "{ k = 0.01, resistance = 1.0, gear = 20.0, v_max = 12.0, i_max = 2.0, rotor_inertia = 1e-6 }"


def omni(**kw) -> FileRobot:
    return FileRobot(file=OMNI, drive_class="omni", joints=OMNI_WHEELS, motor=MOTOR, **kw)


def car(**kw) -> FileRobot:
    return FileRobot(file=CAR, drive_class="carlike", left=("rear_left_axle",), right=("rear_right_axle",),
                     steering=("steering",), motor=MOTOR, **kw)


def ackermann_car(**kw) -> FileRobot:
    return FileRobot(file=ACKERMANN, drive_class="carlike", left=("rear_left_axle",), right=("rear_right_axle",),
                     steering=("steer_left", "steer_right"), motor=MOTOR, **kw)


KEYS = {
    "omni": (f'file = "{OMNI.as_posix()}"\ndrive_class = "omni"\n'
             f'wheels = {{ joints = ["wheel_0_axle", "wheel_1_axle", "wheel_2_axle"] }}\nmotor = {MOTOR_TOML}\n'),
    "carlike": (f'file = "{CAR.as_posix()}"\ndrive_class = "carlike"\n'
                'wheels = { left = ["rear_left_axle"], right = ["rear_right_axle"] }\n'
                f'steering = {{ joint = "steering" }}\nmotor = {MOTOR_TOML}\n'),
    "ackermann": (f'file = "{ACKERMANN.as_posix()}"\ndrive_class = "carlike"\n'
                  'wheels = { left = ["rear_left_axle"], right = ["rear_right_axle"] }\n'
                  f'steering = {{ joints = ["steer_left", "steer_right"] }}\nmotor = {MOTOR_TOML}\n'),
}


# -- what is read ---------------------------------------------------------------------------------

def test_omni_inspect_reads_what_the_file_says() -> None:
    """omni3_bot.xml: 2.5 kg plate + 3 wheels of 0.14 kg hub and 12 x 0.005 kg rollers; rolling radius
    0.03 + 0.01 m; wheels 0.12 m from the centre at 0, 120, 240 deg, axles radially out, so each drives
    along its position angle - 90 deg."""
    params, loaded = inspect_robot(omni())
    assert params.mass == pytest.approx(3.1, rel=1e-9)
    assert params.wheel_radius == pytest.approx(0.04, rel=1e-9)
    assert np.hypot(*params.wheel_positions.T) == pytest.approx([0.12] * 3, rel=1e-9)
    angles = np.degrees(np.arctan2(params.wheel_axes[:, 1], params.wheel_axes[:, 0]))
    assert angles == pytest.approx([-90.0, 30.0, 150.0], abs=1e-9)
    assert params.holonomic and params.n_wheels == 3
    assert loaded.origin == pytest.approx((0.0, 0.0), abs=1e-12) and loaded.heading == 0.0
    assert params.lookahead == pytest.approx(0.16)  # the plate's front edge
    assert circumradius(params.footprint) == pytest.approx(0.16, rel=1e-3)
    assert any("'plate': contype/conaffinity 1/1 -> 2/3" in c for c in loaded.changes)
    assert sum("removed the file's actuator" in c for c in loaded.changes) == 3


def test_omni_directions_given_reverse_the_axles_they_disagree_with() -> None:
    """Directions given opposite to the read ones reverse those wheels' axes; the rest stay."""
    params, loaded = inspect_robot(omni(directions=tuple(math.radians(d) for d in (90.0, 30.0, 330.0))))
    angles = np.degrees(np.arctan2(params.wheel_axes[:, 1], params.wheel_axes[:, 0]))
    assert angles == pytest.approx([90.0, 30.0, -30.0], abs=1e-9)
    reversed_ = [c for c in loaded.changes if "axis reversed" in c]
    assert len(reversed_) == 2 and "'wheel_0_axle'" in reversed_[0] and "'wheel_2_axle'" in reversed_[1]


def test_carlike_inspect_reads_what_the_file_says() -> None:
    """car_bot.xml: 2.0 + 2 x 0.1 + 0.1 + 2 x 0.08 kg; wheel radius 0.045 m; rear track 0.22 m; the
    steering hinge 0.24 m ahead of the rear axle, range +-0.5 rad; the right wheel turns about -y in
    the file and is reversed so that equal torques drive both rear wheels forward."""
    params, loaded = inspect_robot(car())
    assert params.mass == pytest.approx(2.46, rel=1e-9)
    assert params.wheel_radius == pytest.approx(0.045, rel=1e-9)
    assert params.wheel_positions[:, 1] == pytest.approx([0.11, -0.11], rel=1e-9)
    assert params.wheelbase == pytest.approx(0.24, rel=1e-9)
    assert params.steer_limit == pytest.approx(0.5) and params.steer_rate_limit == pytest.approx(2.0)
    assert params.carlike and params.n_wheels == 2
    assert params.wheel_axes == pytest.approx(np.array([[1.0, 0.0], [1.0, 0.0]]), abs=1e-12)
    assert loaded.origin == pytest.approx((-0.12, 0.0))
    assert params.lookahead == pytest.approx(0.32)  # the shell's front edge, 0.2 m ahead of the body centre
    assert any("'rear_right_axle': axis reversed" in c for c in loaded.changes)
    assert any("'steering_servo' on steering joint 'steering'" in c for c in loaded.changes)


def test_ackermann_knuckles_follow_a_virtual_steering_joint() -> None:
    """ackermann_bot.xml: knuckles 0.24 m ahead of the rear axle, 0.22 m apart, +-0.6 rad. The servo
    steers a virtual joint at their midpoint (the bicycle's front wheel): the wheelbase is 0.24 m and
    the steering limit the bicycle angle at which the inner knuckle reaches 0.6 rad,
    atan(tan 0.6 / (1 + k tan 0.6)) with k = 0.22 / (2 x 0.24)."""
    params, loaded = inspect_robot(ackermann_car())
    k = 0.22 / 0.48
    assert params.mass == pytest.approx(2.46, rel=1e-9)
    assert params.wheelbase == pytest.approx(0.24, rel=1e-9)
    assert params.steer_limit == pytest.approx(math.atan(math.tan(0.6) / (1.0 + k * math.tan(0.6))), rel=1e-9)
    assert sum("held to the Ackermann angle" in c for c in loaded.changes) == 2
    assert ackermann(np.array([0.3]), k, 1.0)[0] > 0.3 > ackermann(np.array([0.3]), k, -1.0)[0]  # inner steers more


def _circle(robot: FileRobot, delta: float, volts: float = 2.0) -> tuple[float, float, float]:
    """(radius of the circle driven, the servo joint's angle, the largest knuckle error from its
    Ackermann angle) with the steering servo at `delta` and `volts` on both rear motors: 3 s settling,
    3 s measured."""
    spec = RobotSpec(name="r", robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0), controller="",
                     fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    data = mujoco.MjData(model)
    for joint in robot.wheels:
        data.actuator(f"r/motor_{joint}").ctrl = volts
    data.actuator("r/steer").ctrl = delta
    mujoco.mj_step(model, data, nstep=3000)
    points = []
    for _ in range(300):
        mujoco.mj_step(model, data, nstep=10)
        points.append(data.sensor("r/pos").data[:2].copy())
    xy = np.array(points)
    cx, cy, c = np.linalg.lstsq(np.c_[2 * xy, np.ones(len(xy))], (xy**2).sum(axis=1), rcond=None)[0]
    angle = float(data.sensor("r/steer_pos").data[0])
    error = 0.0
    if len(robot.steering) == 2:
        k = 0.22 / 0.48
        error = max(abs(data.joint(f"r/{j}").qpos[0] - ackermann(np.array([angle]), k, side)[0])
                    for j, side in zip(robot.steering, (1.0, -1.0), strict=True))
    return float(np.sqrt(c + cx * cx + cy * cy)), angle, error


@pytest.mark.parametrize("robot", ["carlike", "ackermann"])
@pytest.mark.parametrize("delta", [0.3, -0.45])
def test_a_fixed_steering_angle_drives_the_bicycle_circle(robot: str, delta: float) -> None:
    """Steering held at delta, 0.45 m/s: the circle's radius is the bicycle model's L / tan(delta)
    with the angle reached, larger by the tyres' understeer only (0 to +4 %; measured +2.0 to +2.8 %
    for both cars, the shipped car +0.8 to +1.6 % at 0.5 m/s); the knuckles hold their Ackermann
    angles within 1 mrad (measured 0.5 mrad)."""
    radius, angle, error = _circle(ROBOTS[robot](), delta)
    assert angle == pytest.approx(delta, abs=0.005)
    bicycle = 0.24 / math.tan(abs(angle))
    assert 1.0 <= radius / bicycle < 1.04, radius / bicycle
    assert error < 1e-3


def test_inspect_cli_prints_the_numbers(capsys) -> None:
    assert main(["inspect", str(OMNI), "--drive", "omni", "--wheels", ",".join(OMNI_WHEELS)]) == 0
    out = capsys.readouterr().out
    assert "3 driven wheels, radius 0.04 m, distance from the centre 0.12 m, drive directions -90, 30, 150 deg" in out
    assert "mass 3.1 kg" in out
    assert main(["inspect", str(CAR), "--drive", "carlike", "--left", "rear_left_axle", "--right", "rear_right_axle",
                 "--steering", "steering"]) == 0
    out = capsys.readouterr().out
    assert "2 driven wheels, radius 0.045 m, track 0.22 m, wheelbase 0.24 m; steering limit +-0.5 rad" in out
    assert "mass 2.46 kg" in out and "carlike, left rear_left_axle, right rear_right_axle, steering steering" in out


# -- rolling at the read radius --------------------------------------------------------------------

def _held(robot: FileRobot, volts: dict[str, float], seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """((u, w, omega) of the body, the wheel rates) after `seconds` of constant motor voltages on one
    robot alone (a car's steering servo held at 0)."""
    spec = RobotSpec(name="r", robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0), controller="",
                     fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    data = mujoco.MjData(model)
    for joint, v in volts.items():
        data.actuator(f"r/motor_{joint}").ctrl = v
    mujoco.mj_step(model, data, nstep=int(seconds / model.opt.timestep))
    vel, gyro = data.sensor("r/vel").data, data.sensor("r/gyro").data
    rates = np.array([data.sensor(f"r/{j}_vel").data[0] for j in robot.wheels])
    return np.array([vel[0], vel[1], gyro[2]]), rates


def test_omni_constant_wheel_command_rolls_at_the_read_radius() -> None:
    """Voltages in proportion to each wheel's forward component a_n . x (0, 0.87, -0.87 x 4 V): the
    body speed is within 2 % of the twist the read radius gives for the measured wheel rates,
    (u, w, omega) = (B^T)^-1 rates, B the wheel map with r_w as read; it rolls sideways and turns
    hardly at all."""
    params, _ = inspect_robot(omni())
    twist, rates = _held(omni(), {j: 4.0 * a for j, a in zip(OMNI_WHEELS, params.wheel_axes[:, 0], strict=True)})
    predicted = np.linalg.solve(params.wheel_matrix.T, rates)
    assert twist[0] > 0.3
    assert twist[0] == pytest.approx(predicted[0], rel=0.02)
    assert abs(twist[1]) < 0.02 * twist[0] and abs(twist[2]) < 0.05


def test_carlike_constant_wheel_command_rolls_at_the_read_radius() -> None:
    """3 V on both rear motors, steering at 0: the body speed is within 2 % of r_w times the mean rear
    wheel rate (the reversed right axle turns forward too), and it drives straight."""
    params, _ = inspect_robot(car())
    twist, rates = _held(car(), {"rear_left_axle": 3.0, "rear_right_axle": 3.0})
    assert rates.min() > 0.0 and twist[0] > 0.3
    assert twist[0] == pytest.approx(params.wheel_radius * rates.mean(), rel=0.02)
    assert abs(twist[2]) < 0.01


# -- formations --------------------------------------------------------------------------------------

def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


TRIANGLE_LAWS = {"omni": ("kanayama", "l_psi_fl"), "carlike": ("kanayama", "gao_smc"), "ackermann": ("kanayama", "gao_smc")}
ROBOTS = {"omni": omni, "carlike": car, "ackermann": ackermann_car}


def triangle(drive_class: str, slot: float, duration: float = 20.0, leader: str | None = None,
             follower: str | None = None) -> str:
    """triangle_line's job (a leader on the x axis at 0.1 m/s, followers at +-120 deg) with slots at
    `slot` [m] and every robot from `KEYS[drive_class]`; the followers start a few cm and 0.2 rad off
    their slots."""
    lead, follow = TRIANGLE_LAWS[drive_class]
    leader, follower = leader or lead, follower or follow
    poses = {"leader": (0.0, 0.0, 0.0), "f1": (slot * math.cos(2.1) - 0.05, slot * math.sin(2.1) + 0.03, 0.2),
             "f2": (slot * math.cos(-2.1) - 0.05, slot * math.sin(-2.1) - 0.03, -0.2)}
    rows = []
    for name, (x, y, yaw) in poses.items():
        row = f'[[robots]]\nname = "{name}"\n{KEYS[drive_class]}pose = [{x:.4f}, {y:.4f}, {yaw}]\n'
        if name == "leader":
            row += f'controller = "{leader}"\n'
        else:
            row += (f'controller = "{follower}"\nfollows = "leader"\nl_d = {slot:.4f}\n'
                    f'psi_d_deg = {120.0 if name == "f1" else -120.0}\n')
        rows.append(row)
    return (f"duration_s = {duration}\ntimestep_s = 0.001\ncontrol_period_s = 0.01\nmetrics_from_s = {duration / 2}\n"
            'seed = 0\n[arena]\nhalf_size_m = [8.0, 8.0]\n[reference]\ntype = "line"\nstart = [0.0, 0.0]\n'
            'heading = 0.0\nspeed = 0.1\n' + "\n".join(rows)
            + "[controllers.kanayama]\nk_x = 10.0\nk_y = 64.0\nk_theta = 16.0\n[controllers.l_psi_fl]\nalpha1 = 2.0\n")


@pytest.mark.parametrize("drive_class", ["omni", "carlike", pytest.param("ackermann", marks=pytest.mark.slow)])
def test_triangle_line_holds_with_file_robots(drive_class: str, tmp_path: Path) -> None:
    """triangle_line's job with slots at 2.5 x the footprint's circumradius: every follower ends within
    2 cm of its slot and no robot touches another (measured: 0.1 mm and less)."""
    params, _ = inspect_robot(ROBOTS[drive_class]())
    res = run(load_scenario(_write(tmp_path, triangle(drive_class, 2.5 * circumradius(params.footprint)))))
    assert res.ok, res.reason
    for name in ("f1", "f2"):
        assert res.metrics["robots"][name]["position_error_final_m"] < 0.02
    assert not res.metrics["collision"]
    assert res.trajectory["robot_contacts"].max() == 0


def _laws(kind: str) -> list[str]:
    return sorted(n for n, law in all_controllers().items() if law.__module__.startswith("formation_mj.control.laws.")
                  and kind in law.kinds and law.role in ("leader", "follower"))


@pytest.mark.parametrize(("drive_class", "law"), [("omni", n) for n in _laws("(3,0)")]
                         + [("carlike", n) for n in _laws("(1,1)")])
def test_every_shipped_law_of_the_class_runs_2_s(drive_class: str, law: str, tmp_path: Path) -> None:
    """A 2 s triangle with the law as the leader's (followers: the class's triangle law) or the
    followers' (leader: Kanayama) ends without error."""
    role = all_controllers()[law].role
    text = triangle(drive_class, 0.9, duration=2.0, **({"leader": law} if role == "leader" else {"follower": law}))
    res = run(load_scenario(_write(tmp_path, text)))
    assert res.ok, res.reason
    assert np.isfinite(res.trajectory["pose"]).all()


# -- bad mappings ----------------------------------------------------------------------------------------

def _inspect_line(capsys, *argv: str) -> tuple[int, str]:
    code = main(["inspect", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return code, err[0]


def _variant(tmp_path: Path, source: Path, old: str, new: str) -> Path:
    text = source.read_text()
    assert old in text
    path = tmp_path / source.name
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(("wheels", "extra", "key", "found"), [
    ("wheel_0_axle,wheel_1_axle,nope", (), "wheels.joints", "no joint 'nope'"),
    ("wheel_0_axle,wheel_0_axle,wheel_1_axle", (), "wheels.joints", "given twice"),
    ("wheel_0_axle,wheel_1_axle", (), "wheels.joints", "at least 3"),
    (",".join(OMNI_WHEELS), ("--directions", "0,30,150"), "wheels.directions_deg", "not 0 deg"),
    (",".join(OMNI_WHEELS), ("--left", "wheel_0_axle"), "wheels.left", "one list"),
])
def test_bad_omni_mappings_exit_2_with_one_line(capsys, wheels: str, extra: tuple[str, ...], key: str,
                                                found: str) -> None:
    code, line = _inspect_line(capsys, str(OMNI), "--drive", "omni", "--wheels", wheels, *extra)
    assert code == 2 and str(OMNI) in line and f": {key}: " in line and found in line, line


def test_an_omni_wheel_that_is_not_a_hinge_exits_2(capsys, tmp_path: Path) -> None:
    path = _variant(tmp_path, OMNI, 'name="wheel_2_axle" type="hinge"', 'name="wheel_2_axle" type="slide"')
    code, line = _inspect_line(capsys, str(path), "--drive", "omni", "--wheels", ",".join(OMNI_WHEELS))
    assert code == 2 and str(path) in line and ": wheels.joints: " in line and "slide joint, expected a hinge" in line


CAR_ARGS = ("--drive", "carlike", "--left", "rear_left_axle", "--right", "rear_right_axle")


@pytest.mark.parametrize(("extra", "key", "found"), [
    ((), "steering.joint", "needs its steering joint"),
    (("--steering", "nope"), "steering.joint", "no joint 'nope'"),
    (("--steering", "rear_left_axle"), "steering.joint", "also a driven wheel"),
    (("--steering", "steering,steering"), "steering.joint", "two different ones"),
])
def test_bad_carlike_mappings_exit_2_with_one_line(capsys, extra: tuple[str, ...], key: str, found: str) -> None:
    code, line = _inspect_line(capsys, str(CAR), *CAR_ARGS, *extra)
    assert code == 2 and str(CAR) in line and f": {key}: " in line and found in line, line


@pytest.mark.parametrize(("old", "new", "found"), [
    ('name="steering" type="hinge"', 'name="steering" type="slide"', "slide joint, expected a hinge"),
    ('axis="0 0 1" range="-0.5 0.5"', 'axis="0 0 1"', "has no range"),
    ('range="-0.5 0.5"', 'range="-0.3 0.5"', "symmetric about 0"),
    ('axis="0 0 1" range', 'axis="1 0 0" range', "does not turn about the vertical"),
    ('<body name="front_axle" pos="0.12 0 0">', '<body name="front_axle" pos="0.12 0.05 0">', "off the centre line"),
])
def test_a_steering_joint_that_cannot_steer_exits_2(capsys, tmp_path: Path, old: str, new: str, found: str) -> None:
    path = _variant(tmp_path, CAR, old, new)
    code, line = _inspect_line(capsys, str(path), *CAR_ARGS, "--steering", "steering")
    assert code == 2 and str(path) in line and ": steering.joint: " in line and found in line, line


def test_knuckles_given_right_first_exit_2(capsys) -> None:
    code, line = _inspect_line(capsys, str(ACKERMANN), *CAR_ARGS, "--steering", "steer_right,steer_left")
    assert code == 2 and str(ACKERMANN) in line and ": steering.joint: " in line and "the left knuckle, then" in line


def test_a_scenario_with_a_bad_carlike_mapping_exits_2(capsys, tmp_path: Path) -> None:
    text = triangle("carlike", 0.9, duration=1.0)
    assert main(["validate", str(_write(tmp_path, text))]) == 0
    capsys.readouterr()
    path = _write(tmp_path, text.replace('steering = { joint = "steering" }\n', "", 1))
    assert main(["validate", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    assert "robots[0].steering.joint" in line and "car_bot.xml" in line and "needs its steering joint" in line
    path = _write(tmp_path, triangle("omni", 0.4, duration=1.0).replace('drive_class = "omni"',
                                                                         'drive_class = "omni"\nsteering = {}', 1))
    assert main(["validate", str(path)]) == 2
    assert "robots[0].steering" in capsys.readouterr().err


# -- batched worlds, contacts ------------------------------------------------------------------------

@pytest.mark.parametrize("drive_class", ["omni", "carlike"])
def test_file_robots_in_batched_worlds_and_the_stepping_simulation(drive_class: str, tmp_path: Path) -> None:
    """Two worlds of the class's triangle (1 s) step in one Simulation; each world equals a run alone."""
    path = _write(tmp_path, triangle(drive_class, 0.9, duration=1.0))
    assert_two_worlds_equal_runs_alone(path)


@pytest.mark.parametrize("drive_class", ["omni", "carlike"])
def test_two_file_robots_driven_into_each_other_touch(drive_class: str, tmp_path: Path) -> None:
    """Two robots of the class on one line towards each other: their shells (contype 1 or 0 in the
    files) touch, and `--fail-on-collision` exits 4."""
    rows = []
    for name, x, heading in (("a", -0.8, 0.0), ("b", 0.8, math.pi)):
        rows.append(f'[[robots]]\nname = "{name}"\n{KEYS[drive_class]}pose = [{x}, 0.0, {heading}]\n'
                    f'controller = "kanayama"\n[robots.reference]\ntype = "line"\nstart = [{x}, 0.0]\n'
                    f'heading = {heading}\nspeed = 0.3\n')
    path = _write(tmp_path, "duration_s = 4.0\n[arena]\nhalf_size_m = [5.0, 5.0]\n" + "\n".join(rows))
    res = run(load_scenario(path))
    assert res.metrics["collision"]
    assert res.trajectory["robot_contacts"].max() > 0
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--fail-on-collision"]) == 4


@pytest.mark.parametrize(("argv", "key", "found"), [
    ((str(CAR), *CAR_ARGS, "--steering", "steering", "--lookahead", "0.1", "--directions", "0,120,240"),
     "wheels.directions_deg", "only an omni robot"),
    ((str(OMNI), "--drive", "omni", "--wheels", ",".join(OMNI_WHEELS), "--steering", "wheel_0_axle"),
     "steering", "only a carlike robot steers"),
    ((str(OMNI), "--drive", "omni", "--wheels", ",".join(OMNI_WHEELS), "--package", "bad-name=."),
     "--package", "ROS package name"),
])
def test_keys_of_another_drive_class_exit_2(capsys, argv: tuple[str, ...], key: str, found: str) -> None:
    """A mapping key the robot's drive class has no use for is refused, not dropped."""
    code, line = _inspect_line(capsys, *argv)
    assert code == 2 and key in line and found in line, line


def test_a_carlike_origin_off_the_rear_axle_exits_2(capsys, tmp_path: Path) -> None:
    for key, value in (("origin", "[0.05, 0.0]"), ("heading_deg", "10.0")):
        text = (f'[[robots]]\nname = "car"\nfile = "{CAR.as_posix()}"\ndrive_class = "carlike"\n'
                'wheels = { left = ["rear_left_axle"], right = ["rear_right_axle"] }\nsteering = { joint = "steering" }\n'
                f"motor = {MOTOR_TOML}\n{key} = {value}\npose = [0.0, 0.0, 0.0]\ncontroller = \"external\"\n")
        path = tmp_path / f"car_{key}.toml"
        path.write_text(text)
        assert main(["validate", str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"robots[0].{key}" in err[0] and "rear axle's midpoint" in err[0], err
