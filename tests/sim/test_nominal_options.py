"""The nominal plant runs the papers' experiments: the options of their model (external loads,
mass and inertia errors) act on it through the same option objects as in MuJoCo, and the
options it has no part for are refused, never ignored."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomllib

from formation_mj.cli import main
from formation_mj.control.base import Command, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE
from formation_mj.runner import prepare, run
from formation_mj.scenario.options import Options
from formation_mj.scenario.schema import load_scenario, parse_scenario
from formation_mj.sim.perturb import chassis_inertials

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TASK1 = SCENARIOS / "seed002_task1_string_circle.toml"


@register_controller("test_nominal_open_loop")
class OpenLoop(Controller):
    """Open loop: a constant wheel torque (`tau`, 0: the motors pass no torque) or, with `accel`
    set, a constant forward acceleration command; an omni robot is commanded no acceleration."""

    role = "leader"
    kinds = (UNICYCLE, OMNIDIRECTIONAL)
    defaults = {"tau": 0.0, "accel": 0.0}

    def step(self, obs):
        if self.gains["accel"]:
            return Command("acceleration", np.array([self.gains["accel"], 0.0]))
        if self.params.holonomic:  # no acceleration, on all three body axes
            return Command("acceleration", np.zeros(3))
        return Command("wheel_torque", np.full(self.params.n_wheels, self.gains["tau"]))


def _at_rest(extra: dict, *, plant: str = "nominal", robot: str = "diffdrive", heading: float = 0.0,
             gains: dict | None = None, duration: float = 0.2, period: float = 0.01):
    sc = parse_scenario({
        "duration_s": duration, "control_period_s": period, "plant": plant,
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "r", "type": robot, "pose": [0, 0, heading], "controller": "test_nominal_open_loop"}],
        "controllers": {"test_nominal_open_loop": gains or {}},
        **extra,
    })
    return run(sc)


def _force(fx: float, fy: float = 0.0, torque: float = 0.0) -> dict:
    return {"disturbances": {"force": [{"kind": "constant", "robots": "all", "force": [fx, fy], "torque": torque}]}}


def _slope(res, column: int) -> float:
    """The fitted rate of body velocity `column` (u, w, omega) over the run [per s]."""
    t, v = res.trajectory["t"], res.trajectory["vel"][:, 0, column]
    return float(np.polyfit(t, v, 1)[0])


def _initial_rate(res, column: int) -> float:
    """Body velocity `column` after the first control period over that period (a rate from rest,
    before the velocity-coupling terms of the model have grown)."""
    return float(res.trajectory["vel"][1, 0, column] / res.trajectory["t"][1])


def test_seed002_task1_nominal_changes_with_its_uncertainty_and_disturbances():
    """The paper's own experiment (Section V: eq. 26 variation, eq. 27 disturbances) is not the
    undisturbed run: on 43cd681 both were bit-identical on the nominal plant."""
    sc = load_scenario(TASK1)
    with_options = run(sc, plant="nominal", duration=0.5).trajectory["pose"]
    without = run(replace(sc, options=Options()), plant="nominal", duration=0.5).trajectory["pose"]
    only_disturbances = run(replace(sc, options=replace(sc.options, uncertainty=None)), plant="nominal",
                            duration=0.5).trajectory["pose"]
    assert not np.array_equal(with_options, without)
    assert not np.array_equal(with_options, only_disturbances)  # the mass and inertia errors act too
    assert not np.array_equal(only_disturbances, without)


def test_a_constant_force_on_a_unicycle_at_rest_gives_f_over_m_e():
    res = _at_rest(_force(0.3))
    p = res.params[0]
    assert _slope(res, 0) == pytest.approx(0.3 / p.mass_effective, rel=1e-9)  # RK4 is exact on a ramp
    # a lateral force: the wheels take it; it acts at the chassis' centre of mass, x_c off the
    # axle, so it starts the robot turning at x_c F / I_e (and only then has a forward part)
    side = _at_rest(_force(0.0, 0.3))
    x_c = float(chassis_inertials(side.model, side.params).x[0])
    vel = side.trajectory["vel"][:, 0]
    assert abs(x_c) > 1e-3
    assert _initial_rate(side, 2) == pytest.approx(x_c * 0.3 / p.inertia_effective, rel=1e-3)
    assert abs(vel[1, 0]) < 1e-3 * abs(vel[1, 2]) and np.all(vel[:, 1] == 0.0)


def test_a_world_frame_force_acts_along_the_heading_it_finds():
    """Heading pi/2: an x force is lateral to a unicycle (it does not roll it forward); on an
    omni robot it pushes sideways at F / m_e."""
    ahead, side = _at_rest(_force(0.3)), _at_rest(_force(0.3), heading=np.pi / 2)
    assert abs(side.trajectory["vel"][1, 0, 0]) < 1e-3 * ahead.trajectory["vel"][1, 0, 0]
    omni = _at_rest(_force(0.3), robot="omni", heading=np.pi / 2)
    assert _slope(omni, 1) == pytest.approx(-0.3 / omni.params[0].mass_effective, rel=1e-9)


def test_a_sine_disturbance_is_mass_times_its_acceleration_held_over_each_period():
    """Seed 002 eq. 27 as applied: F = m a sin(2 pi f t) with m the robot's mass, held over each
    control period; from rest, u(t_k) = m a / m_e * T * sum_j<k sin(2 pi f t_j) (the held load's
    exact integral), close to m a / m_e (1 - cos 2 pi f t) / (2 pi f)."""
    sine = {"disturbances": {"force": [{"kind": "sine", "robots": "all", "accel": [0.5, 0.0, 0.0], "freq_hz": 1.0}]}}
    res = _at_rest(sine, duration=1.0, period=0.001)
    p, t, u = res.params[0], res.trajectory["t"], res.trajectory["vel"][:, 0, 0]
    gain = p.mass * 0.5 / p.mass_effective
    held = gain * 0.001 * np.concatenate([[0.0], np.cumsum(np.sin(2 * np.pi * t[:-1]))])
    assert np.allclose(u, held, rtol=0, atol=1e-6 * gain)  # the heading stays 0: all of it is forward
    assert np.allclose(u, gain * (1 - np.cos(2 * np.pi * t)) / (2 * np.pi), rtol=0, atol=2e-3 * gain)
    assert u.max() > 0.3 * gain  # moved: the load is not lost


def test_a_torque_turns_the_robot_at_m_over_i_e():
    res = _at_rest(_force(0.0, torque=0.002))
    assert _initial_rate(res, 2) == pytest.approx(0.002 / res.params[0].inertia_effective, rel=1e-6)


def test_the_nominal_response_to_a_force_matches_mujoco():
    """The same option on both plants: the only difference is the physics. MuJoCo's robot loses
    4 % of F / m_e to its tyres, caster and the motors' back-EMF over each held voltage (measured:
    0.401 against 0.419 m/s^2 at a 1 ms control period; 0.377 at 10 ms, where the hold is longer)."""
    nominal = _slope(_at_rest(_force(0.3), period=0.001), 0)
    mujoco = _slope(_at_rest(_force(0.3), plant="mujoco", period=0.001), 0)
    assert 0.94 * nominal < mujoco < nominal


def test_a_mass_error_scales_the_response_as_the_chassis_mass():
    """fixed mass x 1.15 on the chassis: a = F / (m_e + 0.15 m_chassis), as in MuJoCo; the
    acceleration command keeps its nominal meaning (the drive's m_e a) on the heavier body."""
    p = _at_rest({}).params[0]
    res = _at_rest({**_force(0.3), "uncertainty": {"fixed": {"mass": 1.15}}})
    m_c = float(chassis_inertials(res.model, res.params).mass[0])
    heavier = p.mass_effective + 0.15 * m_c
    assert _slope(res, 0) == pytest.approx(0.3 / heavier, rel=1e-9)
    cmd = _at_rest({"uncertainty": {"fixed": {"mass": 1.15}}}, gains={"accel": 0.2})
    assert _slope(cmd, 0) == pytest.approx(0.2 * p.mass_effective / heavier, rel=1e-9)
    torque = _at_rest({**_force(0.0, torque=0.002), "uncertainty": {"fixed": {"inertia": 1.2}}})
    i_c = float(chassis_inertials(torque.model, torque.params).inertia_z[0])
    assert _initial_rate(torque, 2) == pytest.approx(0.002 / (p.inertia_effective + 0.2 * i_c), rel=1e-6)


def test_the_nominal_uncertainty_is_a_random_element_drawn_per_seed():
    sc = load_scenario(TASK1)
    no_dist = replace(sc, options=replace(sc.options, disturbances=()))
    assert "uncertainty" in no_dist.options.random_elements("nominal")
    a = run(no_dist, plant="nominal", duration=0.3).trajectory["pose"]
    b = run(no_dist, plant="nominal", duration=0.3, seed=1).trajectory["pose"]
    again = run(no_dist, plant="nominal", duration=0.3).trajectory["pose"]
    assert not np.array_equal(a, b)
    assert np.array_equal(a, again)
    step = replace(no_dist, options=replace(no_dist.options, uncertainty=replace(sc.options.uncertainty,
                                                                                 resample="step")))
    assert not np.array_equal(run(step, plant="nominal", duration=0.3).trajectory["pose"], a)


def test_chassis_inertials_add_up_to_the_robot_inertials():
    """The chassis' part is part of the whole robot (RobotParams): mass, and yaw inertia about the origin."""
    prep = prepare(load_scenario(TASK1))
    c = chassis_inertials(prep.model, prep.params)
    for i, p in enumerate(prep.params):
        assert 0 < c.mass[i] < p.mass
        assert 0 < c.inertia_z[i] + c.mass[i] * (c.x[i] ** 2 + c.y[i] ** 2) < p.inertia_z


REFUSED = [
    ("[uncertainty]\nfriction = 0.1\n", "uncertainty.friction"),
    ("[uncertainty]\nmotor_k = 0.1\n", "uncertainty.motor_k"),
    ("[uncertainty]\nmotor_r = 0.1\n", "uncertainty.motor_r"),
    ("[uncertainty.fixed]\nfriction = 0.8\n", "uncertainty.fixed.friction"),
    ("[disturbances.wheels]\nfrictionloss = 0.001\n", "disturbances.wheels"),
    ("[[disturbances.floor_patch]]\npos = [0.0, 0.0]\nhalf_size = [1.0, 1.0]\nfriction = 0.1\n",
     "disturbances.floor_patch"),
    ('[[faults.motor]]\nrobot = "r"\nwheel = 0\nt_s = 0.1\nkind = "weak"\n', "faults.motor[0]"),
    ('[leader_failure]\nt_s = 0.1\nmode = "stop"\n', "leader_failure.mode"),
]

BASE = """duration_s = 0.05
control_period_s = 0.01
[reference]
type = "line"
start = [0.0, 0.0]
heading = 0.0
speed = 0.1
[[robots]]
name = "r"
type = "diffdrive"
pose = [0.0, 0.0, 0.0]
controller = "kanayama"
"""


@pytest.mark.parametrize(("table", "key"), REFUSED)
def test_an_option_the_nominal_model_lacks_is_refused_naming_the_key(tmp_path, capsys, table, key):
    path = tmp_path / "s.toml"
    path.write_text(BASE + table)
    assert main(["run", str(path), "--plant", "nominal", "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f": {key}: the nominal plant cannot apply this option" in err[0], err
    sc = parse_scenario(tomllib.loads(BASE + table))
    assert sc.options.refused_on("mujoco") is None  # MuJoCo has the tyres, floor and motors
    assert sc.options.refused_on("nominal")[0] == key


def test_nominal_worlds_with_loads_in_one_batch_are_each_the_run_alone():
    """The loads of several nominal worlds are computed as one array (Disturbances): each world's
    rows are those it has alone, bit for bit."""
    from formation_mj.runner import run_worlds

    sc = load_scenario(TASK1)
    scs = [replace(sc, seed=s, plant="nominal") for s in (0, 1)]
    together = run_worlds(scs, duration=0.2)
    for s, res in zip(scs, together, strict=True):
        assert np.array_equal(res.trajectory["pose"], run(s, duration=0.2).trajectory["pose"])
    assert not np.array_equal(together[0].trajectory["pose"], together[1].trajectory["pose"])
