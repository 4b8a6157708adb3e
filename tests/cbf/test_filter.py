"""The safety filter (docs/safety-filter.md): two robots driven head-on stop short of contact with
it and touch without it, on both plants; a safe command passes bit for bit; an infeasible
program brakes and is counted; the barrier's constraint matches finite differences of h along
the recorded trajectory; a filtered world in a batch is the world alone, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj import Simulation
from formation_mj.cbf.barriers import world_rows
from formation_mj.cbf.points import FIRST, cover_radius, point
from formation_mj.cbf.world_filter import WorldFilter
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import parse_scenario
from tests.helpers import make_diffdrive

SPEED = {"velocity": 0.3, "acceleration": 0.3}  # m/s; m/s^2


def head_on(kind: str, *, filtered: bool, gap: float = 1.2, y: float = 0.02, **settings) -> dict:
    """Two external diff-drive robots facing each other `gap` apart (centres)."""
    data = {"name": "head_on", "duration_s": 4.0, "arena": {"half_size_m": [3.0, 3.0]},
            "robots": [{"name": "a", "type": "diffdrive", "pose": [-gap / 2, 0.0, 0.0], "controller": "external",
                        "gains": {"command": kind}},
                       {"name": "b", "type": "diffdrive", "pose": [gap / 2, y, np.pi], "controller": "external",
                        "gains": {"command": kind}}]}
    if filtered:
        data["safety"] = {"filter": {"margin_m": 0.01, **settings}}
    return data


def drive(data: dict, plant: str, commands: dict | None = None, seeds: list[int] | None = None):
    """Run with each robot commanded forward (its kind's SPEED) every step."""
    kind = data["robots"][0]["gains"]["command"]
    commands = commands or {r["name"]: [SPEED[kind], 0.0] for r in data["robots"]}
    sim = Simulation(parse_scenario(data, name=data["name"]), plant=plant, seeds=seeds)
    sim.reset()
    while not sim.done:
        sim.step(commands)
    return sim.result()


@pytest.mark.parametrize("plant", ["nominal", "mujoco"])
@pytest.mark.parametrize("kind", ["velocity", "acceleration"])
def test_head_on_pair_stops_short_with_the_filter_and_touches_without(plant: str, kind: str) -> None:
    [free] = drive(head_on(kind, filtered=False), plant)
    assert free.metrics["collision"], "the test law must drive the pair into each other"
    [safe] = drive(head_on(kind, filtered=True, point_ahead_m=0.0), plant)
    assert safe.ok, safe.reason
    assert not safe.metrics["collision"]
    clearance = np.nanmin(safe.trajectory["min_clearance_m"])
    assert 0.0 < clearance < 0.06  # the margin (10 mm) and what is left of the approach: it stops, it does not flee
    assert safe.trajectory["filter_changed"].any() and not safe.trajectory["filter_fallback"].any()


def test_a_safe_command_passes_bit_for_bit() -> None:
    """Robots driven apart never meet a barrier: the filtered run is the unfiltered run, bit for bit,
    and the filter changed nothing (cost 0)."""
    away = {"a": [-0.2, 0.1], "b": [-0.2, -0.1]}  # each backs away from the other
    [free] = drive(head_on("velocity", filtered=False), "mujoco", away)
    [safe] = drive(head_on("velocity", filtered=True), "mujoco", away)
    for key in ("pose", "vel", "command", "torque_request", "voltage"):
        assert np.array_equal(free.trajectory[key], safe.trajectory[key], equal_nan=True), key
    assert not safe.trajectory["filter_changed"].any()
    assert safe.trajectory["filter_deviation"].sum() == 0.0


def test_an_infeasible_program_brakes_and_is_counted() -> None:
    """Robots that start inside each other's safety radius with a speed limit too tight to leave it
    in time: the program is infeasible, the filter brakes (v = omega = 0) and counts it."""
    data = head_on("velocity", filtered=True, gap=0.4, margin_m=0.5)
    for r in data["robots"]:
        r["limits"] = {"v_max": 0.01, "omega_max": 0.01}
    [res] = drive(data, "nominal")
    traj = res.trajectory
    assert traj["filter_fallback"][:-1].all()
    assert np.array_equal(traj["command"][:-1, :, :2], np.zeros_like(traj["command"][:-1, :, :2]))
    assert np.allclose(traj["pose"][-1, :, :2], traj["pose"][0, :, :2])  # braked: stayed put


def test_fallback_decelerates_within_the_torque_limits() -> None:
    """An acceleration-commanded robot whose program has no solution: the brake opposes its motion and
    its wheel torques stay within what the motors deliver."""
    p = make_diffdrive("a")
    safe = np.array([[np.nan, 10.0], [10.0, np.nan]])  # 10 m apart required: already violated
    f = WorldFilter([p, p], np.zeros(2), np.ones(2, bool), safe, [], None, np.zeros(2), 2.0, 0.01)
    rows = np.array([[0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0, 0], [0.5, 0.0, np.pi, 0.2, 0.0, 0.0, 0, 0]])
    box = (np.full(2, -np.inf), np.full(2, np.inf))
    out = f.filter(["acceleration"] * 2, [np.array([1.0, 0.0])] * 2, rows, [np.zeros(2)] * 2, [box, box])
    assert out.failed and out.fallback.all()
    pt = point(p, "acceleration", 2, rows[0], 0.0)
    tau = pt.T @ out.commands[0] + pt.t0
    assert out.commands[0][0] < 0 and np.all(np.abs(tau) <= p.motor.torque_limit + 1e-12)


def test_the_barrier_row_is_the_derivative_of_h_along_the_trajectory() -> None:
    """On the nominal plant (velocity commands set the velocities) the constraint's left side, the
    row G times the applied command, is h' (central differences of the recorded h), and it holds
    G u >= b at every step the filter acted."""
    data = head_on("velocity", filtered=True)
    sc = parse_scenario(data, name="head_on")
    [res] = drive(data, "nominal")
    traj, period, gain = res.trajectory, sc.control_period, sc.safety_filter.gain
    p = res.params[0]
    d = p.lookahead  # the filter's default barrier point
    dist = 2 * cover_radius(p, d) + sc.safety_filter.margin
    safe = np.array([[np.nan, dist], [dist, np.nan]])
    hs, lhs, rhs = [], [], []
    for k in range(len(traj["t"]) - 1):
        rows = np.column_stack([traj["pose"][k], traj["vel"][k]])
        pts = [point(p, "velocity", 2, rows[i], d) for i in range(2)]
        r = world_rows(pts, safe, gain, np.zeros(2), [], None, np.zeros(2))
        u = traj["command"][k, :, :2].reshape(-1)
        hs.append(r.h[0]), lhs.append(float(r.G[0] @ u)), rhs.append(r.b[0])
    hs, lhs, rhs = map(np.array, (hs, lhs, rhs))
    fd = np.diff(hs) / period  # over the period command k is held
    assert pts[0].level == FIRST
    assert np.allclose(fd, lhs[:-1], rtol=0.02, atol=1e-4)
    acted = traj["filter_changed"][:-1].any(axis=1)
    assert acted.sum() > 10
    assert (lhs[acted] >= rhs[acted] - 1e-9).all() and (hs > 0).all()


def test_a_filtered_world_in_a_batch_is_the_world_alone() -> None:
    data = head_on("acceleration", filtered=True)
    data["start_jitter"] = {"position_m": 0.02}
    batch = drive(data, "mujoco", seeds=[0, 1, 2])
    for j, res in enumerate(batch):
        [alone] = drive(data, "mujoco", seeds=[j])
        for key in ("pose", "command", "filter_deviation", "filter_changed"):
            assert np.array_equal(res.trajectory[key], alone.trajectory[key], equal_nan=True), (j, key)
    again = drive(data, "mujoco", seeds=[0, 1, 2])
    assert all(np.array_equal(a.trajectory["pose"], b.trajectory["pose"]) for a, b in zip(batch, again, strict=True))


@pytest.mark.parametrize(("settings", "message"), [
    ({"gain": 1.0}, "safety.filter.gain: unknown key"),
    ({"margin_m": -0.1}, "safety.filter.margin_m: expected a non-negative number"),
    ({"robots": ["c"]}, "safety.filter.robots: unknown robot 'c'"),
    ({"type": "apf"}, "safety.filter.type: unknown value 'apf'"),
    ({"obstacles": "all"}, "safety.filter.obstacles: expected a list of obstacle names or true/false"),
    ({"form": "central"}, "safety.filter.form: unknown value 'central'"),
    ({"turn_deg": 90}, r"safety.filter.turn_deg: expected a turn in \[0, 90\) degrees, got 90"),
])
def test_bad_filter_settings_name_the_key(settings: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(head_on("velocity", filtered=True, **settings), name="head_on")


def test_the_right_hand_rule_lets_a_symmetric_pair_pass_without_contact() -> None:
    """Exactly head-on, the barrier alone holds the pair nose to nose (a deadlock); turning the target
    clockwise (turn_deg) lets them pass each other, still without contact."""
    data = head_on("velocity", filtered=True, y=0.0)
    data["duration_s"] = 8.0
    [stuck] = drive(data, "nominal")
    x = stuck.trajectory["pose"][:, :, 0]
    assert (x[:, 0] < x[:, 1]).all() and not stuck.metrics["collision"]
    data["safety"]["filter"]["turn_deg"] = 15.0
    [passed] = drive(data, "nominal")
    x = passed.trajectory["pose"][:, :, 0]
    assert x[-1, 0] > x[-1, 1] and not passed.metrics["collision"]
    assert np.nanmin(passed.trajectory["min_clearance_m"]) > 0.0


@pytest.mark.parametrize("plant", ["nominal", "mujoco"])
def test_the_decentralised_form_stops_the_pair_short_of_contact(plant: str) -> None:
    """Each robot solves its own program with half of each pair's barrier (h' >= -gamma h / 2 each):
    a robot that stands still keeps its half by standing still, so only the one driving at it is
    held back, at half the rate of the centralised barrier, and it stops short of contact."""
    data = head_on("velocity", filtered=True, point_ahead_m=0.0, form="decentralised")
    [res] = drive(data, plant, {"a": [0.3, 0.0], "b": [0.0, 0.0]})
    assert res.ok and not res.metrics["collision"]
    assert np.nanmin(res.trajectory["min_clearance_m"]) > 0.0
    assert not res.trajectory["filter_changed"][:, 1].any() and res.trajectory["filter_changed"][:, 0].any()
    assert res.trajectory["vel"][-1, 0, 0] < 0.15  # a is held back from its 0.3 m/s
    data["safety"]["filter"]["form"] = "centralised"  # there b backs off too, and a keeps more speed
    [joint] = drive(data, plant, {"a": [0.3, 0.0], "b": [0.0, 0.0]})
    assert joint.trajectory["filter_changed"][:, 1].any() and joint.trajectory["vel"][-1, 0, 0] > res.trajectory["vel"][-1, 0, 0]
    assert res.metrics["safety_filter"]["settings"]["form"] == "decentralised"


@pytest.mark.parametrize(("kind", "plant"), [  # one case in the default suite, the others slow
    ("velocity", "mujoco"), *(pytest.param(k, p, marks=pytest.mark.slow)
                              for k, p in [("velocity", "nominal"), ("acceleration", "nominal"), ("acceleration", "mujoco")])])
def test_a_robot_driven_at_an_obstacle_and_at_a_wall_stops_short(plant: str, kind: str) -> None:
    """Robot a drives at a cylinder, robot b at the arena's wall (+x): both stop short with the filter,
    and both touch without it."""
    def data(filtered: bool) -> dict:
        d = head_on(kind, filtered=filtered, point_ahead_m=0.0)
        d["arena"] = {"half_size_m": [1.0, 1.5], "walls": True}
        d["robots"][0]["pose"] = [-0.5, -0.5, 0.0]
        d["robots"][1]["pose"] = [0.4, 0.5, 0.0]
        d["obstacles"] = [{"name": "post", "shape": "cylinder", "pos": [0.2, -0.5], "radius": 0.1}]
        return d

    [free] = drive(data(False), plant)
    [safe] = drive(data(True), plant)
    assert free.metrics["collision"] and free.metrics["contacts"]["robot_obstacle"]["steps"] > 0
    assert free.metrics["contacts"]["robot_wall"]["steps"] > 0
    assert not safe.metrics["collision"], safe.metrics["contacts"]
    assert 0.0 < np.nanmin(safe.trajectory["min_clearance_m"]) < 0.06
