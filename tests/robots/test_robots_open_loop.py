"""Open-loop physics of the robot models under constant voltages: do they move as their kinematics say?

Raw MuJoCo on the scene files. Voltages are chosen from the kinematic models (no-load voltage
K_w * wheel rate), and every comparison uses measured wheel rates and geometry read from the
compiled model, so a wrong axis sign, a misplaced wheel or a slipping contact shows up as a
kinematic mismatch.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_assets import OMNI_WHEELS, load, motor_constants, set_pose, yaw

HEADING0 = 0.4  # start off the world axes so that no world symmetry can hide an error [rad]
CTRL_PERIOD = 0.01  # s


def wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def circle_radius(points: np.ndarray) -> float:
    """Least-squares (Kasa) circle through (n, 2) points."""
    design = np.c_[2 * points, np.ones(len(points))]
    cx, cy, c = np.linalg.lstsq(design, (points**2).sum(axis=1), rcond=None)[0]
    return float(np.sqrt(c + cx * cx + cy * cy))


def record(
    model: mujoco.MjModel, data: mujoco.MjData, seconds: float, sensors: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """Step `seconds` at the current ctrl; sample the origin position and `sensors` every CTRL_PERIOD."""
    substeps = round(CTRL_PERIOD / model.opt.timestep)
    log: dict[str, list] = {"xy": [], **{s: [] for s in sensors}}
    for _ in range(round(seconds / CTRL_PERIOD)):
        mujoco.mj_step(model, data, nstep=substeps)
        log["xy"].append(data.sensor("pos").data[:2].copy())
        for s in sensors:
            log[s].append(data.sensor(s).data.copy())
    return {k: np.array(v) for k, v in log.items()}


def body_frame(displacement: np.ndarray, heading: float) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    return np.array([c * displacement[0] + s * displacement[1], -s * displacement[0] + c * displacement[1]])


# --- differential drive -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def diffdrive() -> mujoco.MjModel:
    return load("diffdrive")


def _wheel_geometry(model: mujoco.MjModel) -> tuple[float, float]:
    """(wheel radius, half-track) of the diff-drive model."""
    return float(model.geom("wheel_left").size[0]), abs(float(model.body("wheel_left").pos[1]))


def test_diffdrive_equal_voltages_drive_straight(diffdrive: mujoco.MjModel) -> None:
    data = mujoco.MjData(diffdrive)
    set_pose(diffdrive, data, HEADING0)
    start = data.sensor("pos").data[:2].copy()
    data.ctrl[:] = 3.0
    travelled = 0.0
    for _ in range(1000):
        mujoco.mj_step(diffdrive, data, nstep=10)
        travelled = float(np.linalg.norm(data.sensor("pos").data[:2] - start))
        if travelled >= 3.0:
            break
    assert travelled >= 3.0
    assert abs(np.degrees(wrap(yaw(data) - HEADING0))) <= 0.5
    lateral = body_frame(data.sensor("pos").data[:2] - start, HEADING0)[1]
    assert abs(lateral) <= 3.0 * np.tan(np.radians(0.5))


@pytest.mark.parametrize("volts", [(1.0, 2.0), (2.0, 4.0), (1.5, 2.0), (-2.0, -1.0)], ids=str)
def test_diffdrive_arc_radius_matches_wheel_kinematics(diffdrive: mujoco.MjModel, volts: tuple[float, float]) -> None:
    """Turning radius of the axle midpoint = b (w_R + w_L)/(w_R - w_L) from the measured wheel rates."""
    r_w, b = _wheel_geometry(diffdrive)
    data = mujoco.MjData(diffdrive)
    set_pose(diffdrive, data, HEADING0)
    data.ctrl[:] = volts  # (left, right)
    record(diffdrive, data, 2.0, ())
    log = record(diffdrive, data, 3.0, ("wheel_left_vel", "wheel_right_vel", "vel"))
    w_l, w_r = log["wheel_left_vel"].mean(), log["wheel_right_vel"].mean()
    radius_kin = b * abs((w_r + w_l) / (w_r - w_l))
    assert circle_radius(log["xy"]) == pytest.approx(radius_kin, rel=0.01)
    # Soft contact: the wheel sinks by |dist|, and its effective rolling radius lies between r_w - sink and r_w.
    wheels = {diffdrive.geom("wheel_left").id, diffdrive.geom("wheel_right").id}
    sink = max(-c.dist for c in data.contact[:data.ncon] if wheels & set(c.geom))
    rolling_radius = log["vel"][:, 0].mean() / ((w_r + w_l) / 2)
    assert r_w - sink <= rolling_radius <= r_w


def test_diffdrive_spins_in_place_about_the_predicted_point(diffdrive: mujoco.MjModel) -> None:
    """Opposite voltages spin the robot about a point beside the origin that §7.1's -m d_c w^2 term predicts.

    Spinning at w needs a forward wheel force m w^2 |d_c| (CoM behind the axle). The motors give it by
    slowing down along their torque-speed line, sum(phi_dot) = -F r_w / (K_w^2/R + b_j), which makes the
    origin creep backwards at v_x = r_w sum(phi_dot)/2 while the robot spins.
    """
    r_w, b = _wheel_geometry(diffdrive)
    data = mujoco.MjData(diffdrive)
    set_pose(diffdrive, data, HEADING0)
    start = data.sensor("pos").data[:2].copy()
    data.ctrl[:] = (-1.0, 1.0)
    record(diffdrive, data, 2.0, ())
    log = record(diffdrive, data, 2.0, ("wheel_left_vel", "wheel_right_vel", "vel", "gyro"))
    omega = log["gyro"][:, 2].mean()
    w_l, w_r = log["wheel_left_vel"].mean(), log["wheel_right_vel"].mean()
    assert omega == pytest.approx(r_w * (w_r - w_l) / (2 * b), rel=0.02)

    mass = mujoco.mj_getTotalmass(diffdrive)
    chassis = diffdrive.body("chassis").id
    d_c = (data.xmat[chassis].reshape(3, 3).T @ (data.subtree_com[chassis] - data.xpos[chassis]))[0]
    motor = motor_constants(diffdrive, "motor_left")
    wheel_dof = diffdrive.joint("wheel_left").dofadr[0]
    damping = (motor["N"] * motor["K"]) ** 2 / motor["R"] + diffdrive.dof_damping[wheel_dof]
    v_x_pred = mass * omega**2 * d_c * r_w**2 / (2 * damping)
    v = log["vel"].mean(axis=0)
    assert v[0] == pytest.approx(v_x_pred, rel=0.1)
    assert abs(v[1]) < 0.1 * abs(v[0])  # no lateral slip to speak of
    offset = abs(v[0] / omega)
    assert offset < 0.1 * b
    assert np.max(np.linalg.norm(log["xy"] - start, axis=1)) < 2 * offset + 1e-3


# --- four omni wheels ---------------------------------------------------------------------------------------

OMNI_SCENES = ("scene.xml", "scene_rollers.xml")


def wheel_matrix(model: mujoco.MjModel) -> np.ndarray:
    """(4, 3) rim speed of each wheel per body twist (u, w, omega), from the model's wheel frames and joint axes.

    A positive joint rate about axis a moves the hub along (a x z) * r_w relative to the ground.
    """
    rows = []
    for wheel in OMNI_WHEELS:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.body(wheel).quat)
        axis = rot.reshape(3, 3) @ model.joint(wheel).axis
        drive = np.cross(axis, [0.0, 0.0, 1.0])[:2]
        position = model.body(wheel).pos[:2]
        rows.append([drive[0], drive[1], position[0] * drive[1] - position[1] * drive[0]])
    return np.array(rows)


@pytest.mark.parametrize("scene", OMNI_SCENES)
def test_omni_wheel_matrix_is_seed000_eq5(scene: str) -> None:
    model = load("omni", scene)
    alpha = np.arange(4) * np.pi / 2
    distance = np.hypot(*model.body("wheel_0").pos[:2])
    expected = np.stack([-np.sin(alpha), np.cos(alpha), np.full(4, distance)], axis=1)
    np.testing.assert_allclose(wheel_matrix(model), expected, atol=1e-7)
    angles = [np.arctan2(*model.body(w).pos[1::-1]) for w in OMNI_WHEELS]
    np.testing.assert_allclose(np.unwrap(angles), alpha, atol=1e-9)


def test_omni_equal_positive_wheel_rates_turn_ccw() -> None:
    model = load("omni")
    data = mujoco.MjData(model)
    data.ctrl[:] = 4.0
    log = record(model, data, 1.0, ("gyro", "wheel_0_vel"))
    omega = log["gyro"][-1, 2]
    distance = np.hypot(*model.body("wheel_0").pos[:2])
    assert omega > 0
    assert omega == pytest.approx(model.geom("wheel_0").size[0] * log["wheel_0_vel"][-1, 0] / distance, rel=0.01)


def _omni_run(scene: str, twist: np.ndarray, seconds: float = 3.0) -> tuple[mujoco.MjModel, mujoco.MjData, dict]:
    """From rest at HEADING0, apply the no-load voltages K_w A twist / r_w of seed 000's matrix A."""
    model = load("omni", scene)
    data = mujoco.MjData(model)
    set_pose(model, data, HEADING0)
    r_w = float(model.body("chassis").pos[2])  # = wheel radius: test_assets checks the wheels rest on z = 0
    motor = motor_constants(model, "motor_0")
    k_w = motor["N"] * motor["K"]
    data.ctrl[:] = k_w * wheel_matrix(model) @ twist / r_w
    start = data.sensor("pos").data[:2].copy()
    log = record(model, data, seconds, ("vel", "gyro", *(f"{w}_vel" for w in OMNI_WHEELS)))
    log["start"] = start
    log["r_w"] = r_w
    return model, data, log


def _steady_wheel_mismatch(model: mujoco.MjModel, log: dict, window: int = 100) -> float:
    """max_n |measured wheel rate - (A * measured twist / r_w)_n|, relative to the largest wheel rate."""
    twist = np.c_[log["vel"][-window:, :2], log["gyro"][-window:, 2]].mean(axis=0)
    rates = np.array([log[f"{w}_vel"][-window:, 0].mean() for w in OMNI_WHEELS])
    predicted = wheel_matrix(model) @ twist / log["r_w"]
    return float(np.max(np.abs(rates - predicted)) / np.max(np.abs(rates)))


@pytest.mark.parametrize("scene", OMNI_SCENES)
@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 30.0], ids=["forward", "sideways", "diagonal30"])
def test_omni_translation_follows_matrix_A(scene: str, direction_deg: float) -> None:
    direction = np.radians(direction_deg)
    model, data, log = _omni_run(scene, 0.5 * np.array([np.cos(direction), np.sin(direction), 0.0]))
    moved = body_frame(log["xy"][-1] - log["start"], HEADING0)
    assert np.linalg.norm(moved) > 1.0
    assert abs(np.degrees(wrap(np.arctan2(moved[1], moved[0]) - direction))) <= 1.0
    assert abs(np.degrees(wrap(yaw(data) - HEADING0))) <= 0.5
    # Body twist -> wheel rates by A: what the robot does equals what its wheels say, to 1 %.
    assert _steady_wheel_mismatch(model, log) <= 0.01


@pytest.mark.parametrize("scene", OMNI_SCENES)
def test_omni_rotates_in_place(scene: str) -> None:
    model, _, log = _omni_run(scene, np.array([0.0, 0.0, 2.0]))
    assert log["gyro"][-100:, 2].mean() == pytest.approx(2.0, rel=0.1)
    assert np.max(np.linalg.norm(log["xy"] - log["start"], axis=1)) < 0.01
    # The roller rows sit +-r_w/5 off the wheel plane and take turns touching: averaged over 1 s they agree.
    assert _steady_wheel_mismatch(model, log) <= 0.01


# --- car-like -----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def carlike() -> mujoco.MjModel:
    return load("carlike")


@pytest.mark.parametrize("steer", [0.1, 0.3, -0.5])
def test_carlike_circle_matches_bicycle_model(carlike: mujoco.MjModel, steer: float) -> None:
    """At 2 V (lateral acceleration <= 0.5 m/s^2) the rear-axle midpoint circles at wheelbase / tan(steer)."""
    data = mujoco.MjData(carlike)
    set_pose(carlike, data, HEADING0)
    data.ctrl[:] = (2.0, 2.0, steer)
    record(carlike, data, 3.0, ())
    log = record(carlike, data, 3.0, ("steer_pos", "gyro"))
    actual = log["steer_pos"][:, 0].mean()
    # kp = 100 holds the angle against the tyre's aligning torque to a few milliradians.
    assert abs(actual - steer) < 5e-3
    assert np.sign(log["gyro"][:, 2].mean()) == np.sign(steer)
    wheelbase = carlike.body("steer").pos[0]
    assert circle_radius(log["xy"]) == pytest.approx(wheelbase / np.tan(abs(actual)), rel=0.03)


@pytest.mark.parametrize("volts", [2.0, 12.0])
def test_carlike_steering_never_leaves_its_range(carlike: mujoco.MjModel, volts: float) -> None:
    """Commands beyond the range, slewed at the documented rate limit, and raw full-range steps."""
    limit = carlike.joint("steer").range[1]
    rate = carlike.numeric("steer_rate_limit").data[0]
    data = mujoco.MjData(carlike)
    command, worst_slewed, worst_step = 0.0, 0.0, 0.0
    dt = carlike.opt.timestep
    for i in range(6000):
        target = 1.5 * limit * np.sign(np.sin(2 * np.pi * i * dt / 1.5))
        command += np.clip(target - command, -rate * dt, rate * dt)
        data.ctrl[:] = (volts, volts, command)
        mujoco.mj_step(carlike, data)
        worst_slewed = max(worst_slewed, abs(data.sensor("steer_pos").data[0]))
    for i in range(3000):
        data.ctrl[:] = (volts, volts, limit * np.sign(np.sin(2 * np.pi * i * dt / 1.0)))
        mujoco.mj_step(carlike, data)
        worst_step = max(worst_step, abs(data.sensor("steer_pos").data[0]))
    # MuJoCo joint limits are soft: allow 1 mrad when slewed, 5 mrad on instantaneous 1.2 rad steps.
    assert worst_slewed <= limit + 1e-3
    assert worst_step <= limit + 5e-3
    assert worst_slewed > limit - 5e-3  # the limit is actually reached
