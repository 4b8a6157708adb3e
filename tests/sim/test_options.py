"""Uncertainty, disturbances, noise, communication and faults act on the simulated physics only."""

from pathlib import Path

import numpy as np
import pytest

from formation_mj.control.base import Command, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE
from formation_mj.runner import run
from formation_mj.scenario.schema import load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
TRIANGLE = (SCENARIOS / "triangle_line.toml").read_text()


@register_controller("test_constant_torque")
class ConstantTorque(Controller):
    """Open loop: the same torque on every wheel."""

    role = "leader"
    kinds = (UNICYCLE, OMNIDIRECTIONAL)
    defaults = {"tau": 0.01}

    def step(self, obs):
        return Command("wheel_torque", np.full(self.params.n_wheels, self.gains["tau"]))


def _open_loop(extra: dict) -> tuple[float, object]:
    sc = parse_scenario({
        "duration_s": 0.3, "control_period_s": 0.01,
        "reference": {"type": "line", "start": [0, 0], "heading": 0, "speed": 0.1},
        "robots": [{"name": "r", "type": "diffdrive", "pose": [0, 0, 0], "controller": "test_constant_torque"}],
        **extra,
    })
    res = run(sc)
    t, u = res.trajectory["t"], res.trajectory["vel"][:, 0, 0]
    a = np.polyfit(t[5:20], u[5:20], 1)[0]  # 0.05-0.2 s: motors far from their speed limit
    return a, res


def test_mass_variation_changes_the_open_loop_acceleration_by_the_expected_ratio():
    a0, res = _open_loop({})
    a1, _ = _open_loop({"uncertainty": {"fixed": {"mass": 1.15}}})
    p = res.params[0]
    chassis_mass = float(res.model.body_mass[res.model.body("r/chassis").id])
    expected = p.mass_effective / (p.mass_effective + 0.15 * chassis_mass)  # a = F / m_e
    assert a1 / a0 == pytest.approx(expected, rel=0.01)
    assert a1 / a0 < 0.95  # the change is not lost in the tolerance


def test_options_that_are_off_change_nothing_bit_for_bit():
    base = run(load_scenario(SCENARIOS / "triangle_line.toml"), duration=1.0).trajectory
    off = TRIANGLE + """
[uncertainty]
mass = 0.0
inertia = 0.0
[sensors]
position_noise_m = 0.0
[communication]
delay_s = 0.0
[disturbances]
force = [{kind = "sine", accel = [0.0, 0.0, 0.0], freq_hz = 1.0, robots = "all"}]
"""
    sc = parse_scenario(__import__("tomllib").loads(off), name="triangle_line", text=off)
    other = run(sc, duration=1.0).trajectory
    for key in base:
        assert np.array_equal(base[key], other[key], equal_nan=base[key].dtype.kind == "f"), key


def test_delay_and_packet_loss_keep_the_triangle():
    sc = parse_scenario(__import__("tomllib").loads(TRIANGLE + "\n[communication]\ndelay_s = 0.1\npacket_loss = 0.2\n"))
    res = run(sc)
    traj = res.trajectory
    window = traj["t"] >= res.scenario.metrics_from
    for i in (1, 2):
        rms = np.sqrt(np.mean(traj["position_error"][window, i] ** 2))
        assert rms <= 0.02
    assert traj["robot_contacts"].max() == 0
    # the delay is real: with a 0.1 m/s leader the followers lag by about v * delay = 10 mm
    assert 0.005 < np.sqrt(np.mean(traj["position_error"][window, 1] ** 2)) < 0.015


def test_packet_loss_draws_are_reproducible_and_seeded():
    text = TRIANGLE + "\n[communication]\ndelay_s = 0.05\njitter_s = 0.05\npacket_loss = 0.3\n"
    a = run(parse_scenario(__import__("tomllib").loads(text)), duration=1.0).trajectory["pose"]
    b = run(parse_scenario(__import__("tomllib").loads(text)), duration=1.0).trajectory["pose"]
    c = run(parse_scenario(__import__("tomllib").loads(text.replace("seed = 0", "seed = 1"))), duration=1.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c.trajectory["pose"])


def test_leader_failure_fallback_engages_on_time_and_formation_holds():
    text = TRIANGLE + "\n[leader_failure]\nt_s = 10.0\nmode = \"silent\"\ntimeout_s = 0.2\n"
    res = run(parse_scenario(__import__("tomllib").loads(text)))
    traj = res.trajectory
    t, fb = traj["t"], traj["fallback_active"]
    for i in (1, 2):
        first = t[np.argmax(fb[:, i])]
        assert fb[:, i].any()
        assert 10.2 - 1e-9 <= first <= 10.2 + res.scenario.control_period + 1e-9
        assert not fb[t < 10.2 - 1e-9, i].any()
    assert traj["robot_contacts"].max() == 0
    after = t > 10.5
    assert np.nanmax(traj["position_error"][after, 1:]) < 0.03  # the extrapolated leader is good on a line


def test_leader_stop_followers_stop_without_collision():
    text = TRIANGLE + "\n[leader_failure]\nt_s = 10.0\nmode = \"stop\"\n"
    res = run(parse_scenario(__import__("tomllib").loads(text)))
    traj = res.trajectory
    assert res.ok
    assert abs(traj["vel"][-1, 0, 0]) < 1e-3  # the leader coasted to a stop
    assert traj["robot_contacts"].max() == 0
    assert np.nanmax(np.abs(traj["vel"][-1, 1:, 0])) < 5e-3  # followers stopped in formation
    assert np.nanmax(traj["position_error"][-1, 1:]) < 0.01


def test_weak_and_stuck_motor_faults():
    text = TRIANGLE + '\n[[faults.motor]]\nrobot = "f1"\nwheel = 0\nt_s = 5.0\nkind = "stuck"\n'
    traj = run(parse_scenario(__import__("tomllib").loads(text)), duration=8.0).trajectory
    k = traj["t"] > 5.5
    assert np.max(np.abs(traj["wheel_rate"][k, 1, 0])) < 1e-2  # the wheel no longer turns
    assert np.max(np.abs(traj["wheel_rate"][~k, 1, 0])) > 1.0
    weak = TRIANGLE + '\n[[faults.motor]]\nrobot = "f1"\nwheel = 0\nt_s = 0.0\nkind = "weak"\ntorque_loss = 0.5\n'
    tr = run(parse_scenario(__import__("tomllib").loads(weak)), duration=0.5).trajectory
    ratio = tr["torque_delivered"][1:30, 1, 0] / tr["torque_request"][1:30, 1, 0]
    # the drive does not know the motor is weak: it gets half the torque it asks for
    assert np.median(ratio) == pytest.approx(0.5, abs=0.05)


def test_wheel_bearing_losses_slow_an_open_loop_robot():
    a0, _ = _open_loop({})
    a1, res = _open_loop({"disturbances": {"wheels": {"frictionloss": 0.002, "damping": 0.0}}})
    p = res.params[0]
    # dry friction 0.002 N m per wheel opposes the 0.01 N m drive torque: a = 2 (tau - f) / (r m_e)
    assert a1 / a0 == pytest.approx((0.01 - 0.002) / 0.01, rel=0.03)
    assert p.motor.torque_limit > 0.01  # the drive torque itself is not limited


def test_a_slippery_floor_patch_makes_the_wheels_spin():
    torque = {"controllers": {"test_constant_torque": {"tau": 0.01}}}
    _, dry = _open_loop(torque)
    _, ice = _open_loop({**torque, "disturbances": {"floor_patch": [
        {"pos": [0.0, 0.0], "half_size": [1.0, 1.0], "friction": 0.05}]}})
    for res, slipping in ((dry, False), (ice, True)):
        traj, p = res.trajectory, res.params[0]
        rim = np.mean(traj["wheel_rate"][-1, 0, :2]) * p.wheel_radius
        slip = (rim - traj["vel"][-1, 0, 0]) / rim
        # mu = 0.05 carries ~0.05 x 2.4 N x 0.02 m = 2.4 mN m of the 10 mN m asked: the wheels spin;
        # mu = 1 carries ~48 mN m: they roll
        assert (slip > 0.5) if slipping else (abs(slip) < 0.05), slip
