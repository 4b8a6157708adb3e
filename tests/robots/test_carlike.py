"""The car-like (1,1) robot's drive layer and nominal model (formation_mj/robots/carlike_drive.py, sim/nominal.py).

Steering commands obey the model's angle and rate limits whatever the law asks; the bicycle model
(theta' = v tan(delta) / L) holds exactly on the nominal plant and, through the project's drive and
loop, to within 3 % on MuJoCo physics (the tyres' understeer, assets/mjcf/carlike/README.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_mj.control.base import Command, Controller, Observation, RobotState
from formation_mj.kinds import CAR_LIKE
from formation_mj.params import RobotParams
from formation_mj.robots.carlike_drive import CarlikeDrive
from formation_mj.robots.drive import DriveGains
from formation_mj.robots.steering import V_MIN, slew_steer, steer_for_yaw_rate
from formation_mj.runner import prepare
from formation_mj.scenario.schema import Limits, parse_scenario
from formation_mj.sim.groups import Robot
from formation_mj.sim.loop import Loop
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.world import World

PERIOD = 0.01


def scenario(duration: float):
    return parse_scenario({
        "duration_s": duration, "control_period_s": PERIOD, "arena": {"half_size_m": [20.0, 20.0]},
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "c", "type": "carlike", "pose": [0.0, 0.0, 0.4], "controller": "kanayama"}],
    })


@pytest.fixture(scope="module")
def prepared():
    return prepare(scenario(1.0))


@pytest.fixture(scope="module")
def car(prepared) -> RobotParams:
    return prepared.params[0]


def kasa_radius(points: np.ndarray) -> float:
    """Least-squares circle through (n, 2) points."""
    design = np.c_[2 * points, np.ones(len(points))]
    cx, cy, c = np.linalg.lstsq(design, (points**2).sum(axis=1), rcond=None)[0]
    return float(np.sqrt(c + cx * cx + cy * cy))


class ConstantTurn(Controller):
    """Velocity command (v, v tan(delta) / L): the bicycle model's yaw rate for a steering angle delta."""

    name = "constant_turn"
    role = "leader"
    kinds = (CAR_LIKE,)

    def __init__(self, params: RobotParams, v: float, delta: float):
        super().__init__(params, control_period=PERIOD)
        self.values = np.array([v, v * np.tan(delta) / params.wheelbase])

    def step(self, obs: Observation) -> Command:
        return Command("velocity", self.values)


class Wild(Controller):
    """Every 0.3 s a random command of a random kind, far beyond what the steering can follow."""

    name = "wild"
    role = "leader"
    kinds = (CAR_LIKE,)

    def __init__(self, params: RobotParams, seed: int):
        super().__init__(params, control_period=PERIOD)
        self.rng, self.k, self.cmd = np.random.default_rng(seed), 0, None

    def step(self, obs: Observation) -> Command:
        if self.k % 30 == 0:
            kind = ("velocity", "acceleration", "drive_steer")[self.rng.integers(3)]
            lo, hi = {"velocity": ((-0.3, -20.0), (0.8, 20.0)), "acceleration": ((-1.0, -50.0), (1.0, 50.0)),
                      "drive_steer": ((-0.2, -30.0), (0.3, 30.0))}[kind]
            self.cmd = Command(kind, self.rng.uniform(lo, hi))
        self.k += 1
        return self.cmd


def run_loop(prepared, law: Controller, duration: float) -> tuple[dict, np.ndarray, np.ndarray]:
    """The project's loop with CarlikeDrive on MuJoCo; returns arrays, measured and commanded steering per step."""
    p = prepared.params[0]
    plant = MujocoPlant(prepared.model, prepared.params)
    measured, commanded = [], []

    def sample(_t: float) -> None:
        drive = loop.banks[0].drive  # the loop's drive of the robot's group
        measured.append(plant.states()[0].steer)
        commanded.append(np.nan if drive.steer_angle is None else drive.steer_angle)

    robot = Robot("c", p, law, CarlikeDrive(p, control_period=PERIOD), Limits(), None)
    loop = Loop([World(scenario(duration), [robot], plant, prepared.reference)], progress=sample)
    [res] = loop.run()
    assert res.status == "ok", res.reason
    return res.arrays, np.array(measured), np.array(commanded)


# ---------------------------------------------------------------- the steering rules


def test_steer_for_yaw_rate_is_the_bicycle_angle() -> None:
    L = 0.25
    assert steer_for_yaw_rate(0.5, 0.5 * np.tan(0.3) / L, L) == pytest.approx(0.3)
    # reversing: the same yaw rate needs the opposite wheel angle (theta' = v tan(delta) / L)
    assert steer_for_yaw_rate(-0.5, 0.5 * np.tan(0.3) / L, L) == pytest.approx(-0.3)
    # low speed: the angle is that of v = V_MIN, bounded and continuous through v = 0
    at_rest = steer_for_yaw_rate(0.0, 0.4, L)
    assert at_rest == pytest.approx(math.atan(0.4 * L / V_MIN))
    assert steer_for_yaw_rate(1e-9, 0.4, L) == pytest.approx(at_rest)
    assert abs(at_rest) < np.pi / 2


def test_slew_moves_at_most_the_rate_and_stays_inside_the_lock() -> None:
    assert slew_steer(0.0, 1.0, 0.6, 2.0, 0.01) == pytest.approx(0.02)
    assert slew_steer(0.59, 1.0, 0.6, 2.0, 0.01) == pytest.approx(0.6)
    assert slew_steer(0.1, 0.105, 0.6, 2.0, 0.01) == pytest.approx(0.105)  # reached within one step
    assert slew_steer(0.0, -5.0, 0.6, 2.0, 1.0) == pytest.approx(-0.6)


@pytest.mark.parametrize("policy", ["direct", "track"])
def test_drive_steering_commands_never_exceed_the_limits(car: RobotParams, policy: str) -> None:
    """Random commands of every kind, far outside the limits: each servo command is within ±steer_limit
    and at most steer_rate_limit · T from the previous one, the first from the measured angle."""
    drive = CarlikeDrive(car, DriveGains(acceleration=policy), control_period=PERIOD)
    rng = np.random.default_rng(4)
    state = RobotState(0.0, 0.0, 0.0, u=0.3, steer=0.25)
    prev = state.steer
    kinds = ("velocity", "acceleration", "drive_steer")
    hit_lock = 0
    for k in range(3000):
        if k % 37 == 0:  # hold each random command for a while, so it can drive the wheel onto the lock
            cmd = Command(kinds[(k // 37) % 3], rng.uniform(-1, 1, 2) * (1.0, 60.0))
        drive.torques(cmd, state)
        angle = drive.steer_angle
        assert abs(angle) <= car.steer_limit
        assert abs(angle - prev) <= car.steer_rate_limit * PERIOD * (1 + 1e-12)
        hit_lock += abs(angle) == car.steer_limit
        prev = angle
    assert hit_lock > 100  # the commands did push against the lock


def test_drive_splits_the_axle_torque_equally(car: RobotParams) -> None:
    drive = CarlikeDrive(car, control_period=PERIOD)
    s = RobotState(0.0, 0.0, 0.0)
    np.testing.assert_allclose(drive.torques(Command("drive_steer", np.array([0.4, 0.0])), s), [0.2, 0.2])
    # velocity command: F = m_e (k_v (v_c - v) + k_i ∫) on the first step, shared by the two rear wheels
    tau = drive.torques(Command("velocity", np.array([0.2, 0.0])), s)
    assert tau[0] == tau[1]
    g = drive.gains[0]
    expected = car.mass_effective * (g.k_v * 0.2 + g.k_i * 0.2 * PERIOD) * car.wheel_radius / 2
    assert tau[0] == pytest.approx(expected)
    with pytest.raises(ValueError, match="cannot take"):
        drive.torques(Command("wrench", np.array([1.0, 0.1])), s)


# ---------------------------------------------------------------- nominal bicycle model


def test_nominal_plant_drives_the_bicycle_circle_and_respects_the_steering_limits(car: RobotParams) -> None:
    plant = NominalPlant([car], np.array([[0.0, 0.0, 0.0]]), timestep=1e-3)
    torque = 0.2  # rear axle [N m]
    poses, steer = [], []
    for _ in range(300):  # 3 s: ask for far more steering rate than allowed
        plant.advance([Command("drive_steer", np.array([torque, 50.0]))], PERIOD)
        steer.append(plant.steer[0])
        poses.append(plant.x[0, :3].copy())
    steer = np.array(steer)
    assert np.max(np.abs(steer)) <= car.steer_limit
    assert np.max(np.abs(np.diff(steer))) <= car.steer_rate_limit * PERIOD * (1 + 1e-9)
    assert steer[-1] == pytest.approx(car.steer_limit)  # on the lock after 0.3 s
    # v' = T / (r_w m_e)
    assert plant.x[0, 3] == pytest.approx(torque / (car.wheel_radius * car.mass_effective) * 3.0, rel=1e-9)
    # then hold the lock at constant speed: the rear-axle midpoint circles at L / tan(delta)
    pts = []
    for _ in range(400):
        plant.advance([Command("drive_steer", np.array([0.0, 0.0]))], PERIOD)
        pts.append(plant.x[0, :2].copy())
    assert kasa_radius(np.array(pts)) == pytest.approx(car.wheelbase / np.tan(car.steer_limit), rel=1e-6)
    assert plant.states()[0].steer == pytest.approx(car.steer_limit)
    assert plant.x[0, 5] == pytest.approx(plant.x[0, 3] * np.tan(car.steer_limit) / car.wheelbase)


def test_nominal_velocity_command_steers_as_the_drive(car: RobotParams) -> None:
    """Velocity (v, omega): the same rate-limited slew toward atan(omega L / v) as CarlikeDrive's servo command."""
    plant = NominalPlant([car], np.array([[0.0, 0.0, 0.0]]), timestep=1e-3)
    drive = CarlikeDrive(car, control_period=PERIOD)
    cmd = Command("velocity", np.array([0.5, 0.5 * np.tan(0.3) / car.wheelbase]))
    for _ in range(30):
        drive.torques(cmd, plant.states()[0])
        plant.advance([cmd], PERIOD)
        assert plant.steer[0] == pytest.approx(drive.steer_angle, abs=1e-12)
    assert plant.steer[0] == pytest.approx(0.3)
    assert plant.x[0, 5] == pytest.approx(cmd.values[1])


# ---------------------------------------------------------------- MuJoCo, through the project's drive and loop


@pytest.mark.parametrize("delta", [0.3, -0.5])
def test_fixed_steering_drives_the_bicycle_circle(prepared, car: RobotParams, delta: float) -> None:
    """0.5 m/s at a fixed steering angle: the radius is within 3 % of L / tan(delta), L from the model.

    README "Measured": +1.0 % at 0.3 rad and +1.6 % at 0.5 rad from tyre slip (understeer).
    """
    arrays, measured, _ = run_loop(prepared, ConstantTurn(car, 0.5, delta), duration=7.0)
    t = arrays["t"]
    late = t >= 3.0
    radius = kasa_radius(arrays["pose"][late, 0, :2])
    assert radius == pytest.approx(car.wheelbase / np.tan(abs(delta)), rel=0.03)
    assert np.mean(arrays["vel"][late, 0, 0]) == pytest.approx(0.5, rel=0.01)  # the drive's speed loop
    assert np.mean(measured[late[1:]]) == pytest.approx(delta, abs=5e-3)
    assert np.sign(np.mean(arrays["vel"][late, 0, 2])) == np.sign(delta)


def test_steering_angle_and_rate_stay_within_their_limits_in_physics(prepared, car: RobotParams) -> None:
    """Wild commands for 6 s. The servo commands obey the limits exactly; the steering joint follows them.

    The measured angle may pass the commanded one by the servo's overshoot: 1.3 mrad at the lock (the
    joint limit is soft, README "Steering servo stiffness"), and per control period up to 5 % more than
    rate_limit · T (measured 2.10 rad/s against 2.0). Tolerances: 3 mrad and 10 %.
    """
    _, measured, commanded = run_loop(prepared, Wild(car, 1), duration=6.0)
    assert np.nanmax(np.abs(commanded)) == pytest.approx(car.steer_limit)  # the lock was reached
    assert np.nanmax(np.abs(commanded)) <= car.steer_limit
    assert np.nanmax(np.abs(np.diff(commanded))) <= car.steer_rate_limit * PERIOD * (1 + 1e-12)
    assert np.max(np.abs(measured)) <= car.steer_limit + 3e-3
    assert np.max(np.abs(np.diff(measured))) <= 1.1 * car.steer_rate_limit * PERIOD
