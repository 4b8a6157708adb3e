"""Scenario text for the file-robot tests: `triangle_line`'s job (a Kanayama leader on a straight
line, two `l_psi_fl` followers at +-120 deg) with every robot from one test robot file."""

from __future__ import annotations

import math
from pathlib import Path

FILES = Path(__file__).parent / "files"
MOTOR = "{{ k = 0.01, resistance = 1.0, gear = {gear}, v_max = 12.0, i_max = 2.0, rotor_inertia = 1e-6 }}"
# the 3.8 kg skid-steer base needs 1 N m per wheel to break its tyres' scrub in a turn (about
# 4 x 9.3 N x 0.1 m = 3.7 N m against 4 x 0.4 / 0.05 x 0.13 = 4.2 N m at gear 20): gear 50
GEAR = {"skid_bot.xml": 50.0}

# robot file -> (left wheel joints, right wheel joints)
ROBOTS = {
    "caster_bot.xml": (["left_hinge"], ["right_hinge"]),
    "skid_bot.xml": (["fl_joint", "rl_joint"], ["fr_joint", "rr_joint"]),
    "urdf_bot.urdf": (["left_wheel_joint"], ["right_wheel_joint"]),
    "sideways_bot.xml": (["jl"], ["jr"]),
}


def robot_keys(file: str) -> str:
    left, right = ROBOTS[file]
    return (f'file = "{(FILES / file).as_posix()}"\ndrive_class = "differential"\n'
            f"wheels = {{ left = {left}, right = {right} }}\nmotor = {MOTOR.format(gear=GEAR.get(file, 20.0))}\n"
            ).replace("'", '"')


def triangle(file: str, slot: float, duration: float = 20.0) -> str:
    """The triangle job with slots at `slot` [m]; followers start on their slots' side of the leader."""
    rows = []
    poses = {"leader": (0.0, 0.0, 0.0), "f1": (slot * math.cos(2.1) - 0.05, slot * math.sin(2.1) + 0.03, 0.2),
             "f2": (slot * math.cos(-2.1) - 0.05, slot * math.sin(-2.1) - 0.03, -0.2)}
    for name, (x, y, yaw) in poses.items():
        rows.append(f'[[robots]]\nname = "{name}"\n{robot_keys(file)}pose = [{x:.4f}, {y:.4f}, {yaw}]\n')
        if name == "leader":
            rows[-1] += 'controller = "kanayama"\n'
        else:
            rows[-1] += (f'controller = "l_psi_fl"\nfollows = "leader"\nl_d = {slot:.4f}\n'
                         f'psi_d_deg = {120.0 if name == "f1" else -120.0}\n')
    return (f"duration_s = {duration}\ntimestep_s = 0.001\ncontrol_period_s = 0.01\nmetrics_from_s = {duration / 2}\n"
            'seed = 0\n[arena]\nhalf_size_m = [5.0, 5.0]\n[reference]\ntype = "line"\nstart = [0.0, 0.0]\n'
            'heading = 0.0\nspeed = 0.1\n' + "\n".join(rows)
            + "[controllers.kanayama]\nk_x = 10.0\nk_y = 64.0\nk_theta = 16.0\n[controllers.l_psi_fl]\nalpha1 = 2.0\n")


def assert_two_worlds_equal_runs_alone(path: Path) -> None:
    """Two worlds of the scenario file step in one Simulation; each ends ok, and a world's
    trajectory equals the run alone, bit for bit."""
    import numpy as np

    from formation_mj.runner import run
    from formation_mj.scenario.schema import load_scenario
    from formation_mj.simulation import Simulation

    sim = Simulation([path, path])
    sim.reset()
    while not sim.done:
        sample = sim.step()
    results = sim.result()
    assert all(r.ok for r in results)
    assert np.isfinite(sample.position_error[:, 1:]).all()
    assert np.array_equal(results[1].trajectory["pose"], run(load_scenario(path)).trajectory["pose"])
