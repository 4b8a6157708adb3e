"""The effort, chattering, saturation-duty and scene-wide metrics against closed forms on
synthetic trajectories (no simulation)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from formation_mj.metrics import extra_metrics, formation_metrics, sign_changes_per_s, total_variation_per_s
from formation_mj.scenario.schema import ObstacleSpec

T = 0.01


def _traj(n: int = 201, robots: int = 1, wheels: int = 2) -> dict[str, np.ndarray]:
    nan = lambda *s: np.full(s, np.nan)  # noqa: E731
    return {
        "t": np.arange(n) * T, "pose": np.zeros((n, robots, 3)), "command": nan(n, robots, 3),
        "torque_delivered": nan(n, robots, wheels), "voltage": nan(n, robots, wheels),
        "wheel_rate": np.zeros((n, robots, wheels)), "input_saturated": np.zeros((n, robots), bool),
        "voltage_limit": np.full(robots, 12.0), "torque_limit": np.full(robots, 1.0),
        "body_radius": np.full(robots, 0.1), "robot_contacts": np.zeros(n, int), "obstacle_contacts": np.zeros(n, int),
    }


def test_control_effort_of_constant_torques_is_their_squared_norm_times_time():
    tr = _traj()
    tr["torque_delivered"][:-1, 0] = [0.3, -0.4]  # |tau| = 0.5 N m; the last sample has no step
    tr["voltage"][:] = 1.0
    m = extra_metrics(tr, ["r"], 0.0)["r"]
    assert m["control_effort_n2m2s"] == pytest.approx(0.25 * 2.0)  # 0.25 N^2 m^2 for 200 steps of 10 ms
    assert m["torque_tv_per_s"] == pytest.approx(0.0)


def test_total_variation_and_sign_changes_of_a_sine():
    # A sin(2 pi f t) over whole periods: TV = 4 A per period, 2 sign changes per period
    t = np.arange(0, 2.0 + 1e-9, 1e-4)
    A, f = 0.7, 5.0
    u = A * np.sin(2 * np.pi * f * t + 0.1)
    assert total_variation_per_s(t, u) == pytest.approx(4 * A * f, rel=1e-3)
    assert sign_changes_per_s(t, u) == pytest.approx(2 * f, abs=0.5)


def test_exact_zeros_are_not_sign_changes():
    t = np.arange(6.0)
    assert sign_changes_per_s(t, np.array([0.0, 1.0, 0.0, -1.0, 0.0, 1.0])) == pytest.approx(2 / 5)
    assert sign_changes_per_s(t, np.zeros(6)) == 0.0


def test_chattering_is_measured_in_the_window_only():
    tr = _traj()
    k = np.arange(201)
    tr["command"][:, 0, 0] = np.where(k < 100, (-1.0) ** k, 0.25)  # bang-bang, then constant
    tr["command"][:, 0, 1] = 0.0
    early = extra_metrics(tr, ["r"], 0.0)["r"]
    late = extra_metrics(tr, ["r"], 1.0)["r"]
    # 99 reversals among the first 100 samples, one more onto +0.25, over 2 s
    assert early["command0_sign_changes_per_s"] == pytest.approx(100 / 2.0)
    assert late["command0_sign_changes_per_s"] == 0.0
    assert late["command0_tv_per_s"] == 0.0
    assert "command2_tv_per_s" not in early  # a channel the law never fills has no entry


def test_wheel_saturation_duty_counts_voltage_and_current_limits():
    tr = _traj()
    tr["torque_delivered"][:-1, 0] = 0.1
    tr["voltage"][:-1, 0] = 3.0
    tr["voltage"][:50, 0, 0] = -12.0  # 50 of 200 steps at the voltage limit
    tr["torque_delivered"][150:180, 0, 1] = 1.0  # 30 steps at the current limit
    m = extra_metrics(tr, ["r"], 0.0)["r"]
    assert m["wheel0_saturation_fraction"] == pytest.approx(50 / 200)
    assert m["wheel1_saturation_fraction"] == pytest.approx(30 / 200)


@dataclass
class _Limits:
    a_max: float = 1.5
    beta_max: float = 15.0
    v_max: float = float("inf")
    omega_max: float = float("inf")


def test_command_saturation_duty_per_channel_from_the_limits():
    tr = _traj()
    tr["command"][:, 0, 0] = 0.5
    tr["command"][:, 0, 1] = 3.0
    tr["command"][20:60, 0, 1] = -15.0  # clipped to -beta_max for 40 steps
    tr["input_saturated"][20:60, 0] = True
    m = extra_metrics(tr, ["r"], 0.0, limits=[_Limits()])["r"]
    assert m["command0_saturation_fraction"] == 0.0
    assert m["command1_saturation_fraction"] == pytest.approx(40 / 200)
    # the same values without a cut are not saturation (the law happened to output the bound)
    tr["input_saturated"][:] = False
    m = extra_metrics(tr, ["r"], 0.0, limits=[_Limits()])["r"]
    assert m["command1_saturation_fraction"] == 0.0
    assert "command1_saturation_fraction" not in extra_metrics(tr, ["r"], 0.0)["r"]


def test_torque_metrics_are_undefined_without_torques():
    m = extra_metrics(_traj(), ["r"], 0.0)["r"]  # the nominal plant records none
    assert np.isnan(m["control_effort_n2m2s"])
    assert np.isnan(m["wheel0_saturation_fraction"])


def test_interrobot_gap_is_between_footprints_and_clearance_to_obstacles():
    tr = _traj(n=3, robots=2)
    tr["body_radius"] = np.array([0.1, 0.2])
    tr["pose"][:, 0, :2] = [0.0, 0.0]
    tr["pose"][:, 1, :2] = [[1.0, 0.0], [0.6, 0.0], [0.0, 0.25]]  # closest: 0.25 m, overlapping by 0.05 m
    tr["robot_contacts"][:] = [0, 2, 1]
    f = formation_metrics(tr, [ObstacleSpec("post", "cylinder", (2.0, 0.0), radius=0.5)])
    assert f["min_interrobot_distance_m"] == pytest.approx(0.25 - 0.3)
    assert f["robot_contacts"] == 2  # control instants with a contact, not contact points
    assert f["min_obstacle_clearance_m"] == pytest.approx(2.0 - 1.0 - 0.2 - 0.5)
    assert formation_metrics(tr)["min_obstacle_clearance_m"] is None


def test_clearance_to_a_box_is_to_its_sides_not_to_the_circle_around_it():
    tr = _traj(n=2, robots=1)
    tr["body_radius"] = np.array([0.1])
    tr["pose"][:, 0, :2] = [[0.0, 0.3], [1.5, 0.5]]  # beside the middle of a 4 m wall, then near its end
    wall = ObstacleSpec("wall", "box", (0.0, 0.0), half_size=(2.0, 0.01, 0.1), yaw=0.0)
    assert formation_metrics(tr, [wall])["min_obstacle_clearance_m"] == pytest.approx(0.3 - 0.01 - 0.1)
    turned = ObstacleSpec("wall", "box", (0.0, 0.0), half_size=(0.01, 2.0, 0.1), yaw=math.pi / 2)
    assert formation_metrics(tr, [turned])["min_obstacle_clearance_m"] == pytest.approx(0.3 - 0.01 - 0.1)
    assert float(wall.gap((0.0, 0.005))) == pytest.approx(-0.005)  # inside: negative
