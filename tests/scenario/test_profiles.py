"""Leader references: geometry, exact derivatives, closed-form unicycle poses and key-path errors."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.profiles import REFERENCE_TYPES, Reference, build_reference

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DOCS = Path(__file__).resolve().parents[2] / "docs" / "references.md"
SEMI_R = math.sqrt(0.3649)

# (spec, start_pose, times at which every field is smooth: away from knots, stops and jumps)
SMOOTH_CASES: dict[str, tuple[dict[str, Any], tuple[float, float, float] | None, np.ndarray]] = {
    "line": ({"type": "line", "start": [1.0, -2.0], "heading_deg": 30.0, "speed": 0.7}, None, np.linspace(0.1, 9, 7)),
    "circle_ccw": (
        {"type": "circle", "center": [0.5, -1.0], "radius": 0.5, "speed": 0.5, "start_angle_deg": 40.0},
        None, np.linspace(0.1, 20, 23),
    ),
    "circle_cw": ({"type": "circle", "center": [0, 0], "radius": 2.0, "speed": -1.2}, None, np.linspace(0.1, 20, 23)),
    "sinusoid": (
        {"type": "sinusoid", "start": [0.2, 0.1], "heading_deg": 120.0, "speed": 0.3, "amplitude": 0.5,
         "wavelength": 4.0},
        None, np.linspace(0.05, 40, 31),
    ),
    "graph_line": ({"type": "graph", "shape": "line", "slope": 0.4, "a": 0.5, "period": 20.0}, None,
                   np.linspace(0.13, 39.7, 29)),
    "graph_cubic": ({"type": "graph", "shape": "cubic", "a": 0.5, "period": 20.0, "origin": [1.0, 2.0]}, None,
                    np.linspace(0.13, 39.7, 29)),
    # the semicircle's curvature jumps at x = 0 (t = 0, P/2, P): keep 0.1 s clear of those
    "graph_semicircle": ({"type": "graph", "shape": "semicircle", "a": 0.5, "period": 20.0}, None,
                         np.concatenate([np.linspace(0.1, 9.9, 15), np.linspace(10.1, 19.9, 15)])),
    "arc": (
        {"type": "arc", "center": [0, 1], "radius": 1.0, "start_angle_deg": -90, "sweep_deg": -200, "duration": 8},
        None, np.linspace(0.05, 7.9, 17),
    ),
    "waypoints": (
        {"type": "waypoints", "points": [[0, 0], [1, 0], [1.5, 1], [1, 2]], "times": [0, 4, 7, 12]},
        None, np.array([0.3, 1.1, 2.9, 3.7, 4.3, 5.5, 6.6, 7.4, 9.1, 11.2, 11.9]),
    ),
    "velocity_all_terms": (
        {"type": "velocity",
         "v": [0.2, {"type": "ramp", "slope": 0.05, "t0": 1.0}, {"type": "sine", "amplitude": 0.1, "freq_hz": 0.5},
               {"type": "rational", "a": 0.0, "b": 10.0},
               {"type": "piecewise", "times": [0, 3, 6], "values": [0, 0.3, -0.1], "interpolation": "linear"}],
         "omega": [{"type": "sine", "amplitude": 0.8, "period": 5.0, "phase_deg": 30, "offset": 0.1},
                   {"type": "piecewise", "times": [2.0, 4.0], "values": [0.0, -0.4]}]},
        (1.0, 2.0, 0.5), np.array([0.35, 0.77, 1.5, 2.5, 3.3, 4.5, 5.2, 6.7, 9.4, 13.3, 17.9]),
    ),
    "velocity_reversing": ({"type": "velocity", "start_deg": [0, 0, 45], "v": -0.3, "omega": 0.2}, None,
                           np.linspace(0.1, 9, 9)),
}


def _ref(name: str) -> tuple[Reference, np.ndarray]:
    spec, start_pose, times = SMOOTH_CASES[name]
    return build_reference(spec, start_pose=start_pose, duration=20.0), times


def _central(ref: Reference, t: np.ndarray, field: str, h: float = 1e-5) -> np.ndarray:
    hi, lo = ref.sample_many(t + h)[field], ref.sample_many(t - h)[field]
    if field == "theta":
        return np.angle(np.exp(1j * (hi - lo))) / (2 * h)
    return (hi - lo) / (2 * h)


@pytest.mark.parametrize("name", list(SMOOTH_CASES))
def test_derivatives_are_consistent(name: str) -> None:
    ref, t = _ref(name)
    s = ref.sample_many(t)
    np.testing.assert_allclose(s["dp"], _central(ref, t, "p"), rtol=0, atol=1e-6)
    np.testing.assert_allclose(s["ddp"], _central(ref, t, "dp"), rtol=0, atol=1e-6)
    np.testing.assert_allclose(s["omega"], _central(ref, t, "theta"), rtol=0, atol=1e-6)
    np.testing.assert_allclose(s["dv"], _central(ref, t, "v"), rtol=0, atol=1e-6)
    np.testing.assert_allclose(s["domega"], _central(ref, t, "omega"), rtol=0, atol=1e-5)
    # the unicycle constraint holds for forward, reversing and velocity references alike
    e = np.stack([np.cos(s["theta"]), np.sin(s["theta"])], axis=1)
    np.testing.assert_allclose(s["v"][:, None] * e, s["dp"], rtol=0, atol=1e-12)
    assert np.all((s["theta"] > -np.pi) & (s["theta"] <= np.pi))


@pytest.mark.parametrize("name", ["line", "circle_ccw", "circle_cw", "sinusoid", "arc", "waypoints"])
def test_forward_paths_drive_forwards(name: str) -> None:
    ref, t = _ref(name)
    s = ref.sample_many(t)
    np.testing.assert_allclose(s["v"], np.hypot(s["dp"][:, 0], s["dp"][:, 1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["theta"], np.arctan2(s["dp"][:, 1], s["dp"][:, 0]), rtol=0, atol=1e-12)


def test_sample_matches_sample_many() -> None:
    ref, t = _ref("velocity_all_terms")
    many = ref.sample_many(t)
    for i, ti in enumerate(t):
        one = ref.sample(float(ti))
        np.testing.assert_array_equal(one.p, many["p"][i])
        assert (one.theta, one.v, one.omega, one.dv, one.domega) == tuple(
            float(many[k][i]) for k in ("theta", "v", "omega", "dv", "domega")
        )
    assert ref(float(t[0])).v == many["v"][0]  # callable, so it can stand as Observation.reference


def test_negative_or_nonfinite_times_are_rejected() -> None:
    ref, _ = _ref("line")
    for bad in (-1e-9, math.nan, math.inf):
        with pytest.raises(ValueError):
            ref.sample(bad)


# ---------------------------------------------------------------------------------------------
# Geometry of each path type


def test_line_direction_and_distance() -> None:
    ref, t = _ref("line")
    s = ref.sample_many(t)
    d = s["p"] - [1.0, -2.0]
    np.testing.assert_allclose(d, 0.7 * t[:, None] * [math.cos(math.pi / 6), math.sin(math.pi / 6)], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["omega"], 0.0, rtol=0, atol=1e-15)


def test_line_defaults_to_the_leader_start_pose() -> None:
    ref = build_reference({"type": "line", "speed": 0.5}, start_pose=(1.0, 2.0, math.pi / 2))
    s = ref.sample(2.0)
    np.testing.assert_allclose(s.p, [1.0, 3.0], rtol=0, atol=1e-12)
    assert s.theta == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(("name", "center", "radius", "speed"), [
    ("circle_ccw", (0.5, -1.0), 0.5, 0.5), ("circle_cw", (0.0, 0.0), 2.0, -1.2),
])
def test_circle_radius_speed_and_turn_direction(name: str, center: tuple, radius: float, speed: float) -> None:
    ref, t = _ref(name)
    s = ref.sample_many(t)
    np.testing.assert_allclose(np.hypot(*(s["p"] - center).T), radius, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["v"], abs(speed), rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["omega"], speed / radius, rtol=0, atol=1e-12)
    # heading is tangent: perpendicular to the radius, turning left (CCW) or right (CW)
    r = s["p"] - center
    e = np.stack([np.cos(s["theta"]), np.sin(s["theta"])], axis=1)
    np.testing.assert_allclose(np.sign(r[:, 0] * e[:, 1] - r[:, 1] * e[:, 0]), np.sign(speed))


def test_circle_seed002_start() -> None:
    ref = build_reference({"type": "circle", "center": [0, 0], "radius": 0.5, "speed": 0.5})
    s = ref.sample(0.0)
    np.testing.assert_allclose(s.p, [0.5, 0.0], rtol=0, atol=1e-15)
    assert (s.theta, s.v, s.omega) == pytest.approx((math.pi / 2, 0.5, 1.0))


def test_sinusoid_is_seed000_p_w() -> None:
    ref = build_reference({"type": "sinusoid", "start": [0, 0], "heading": 0.0, "speed": 0.3, "amplitude": 0.5,
                           "wavelength": 4.0})
    t = np.linspace(0, 40, 81)
    np.testing.assert_allclose(ref.sample_many(t)["p"], np.stack([0.3 * t, 0.5 * np.sin(2 * np.pi * 0.3 * t / 4)], 1),
                               rtol=0, atol=1e-12)


def test_rotated_sinusoid_in_axis_coordinates() -> None:
    ref, t = _ref("sinusoid")
    d = ref.sample_many(t)["p"] - [0.2, 0.1]
    c, s = math.cos(math.radians(120)), math.sin(math.radians(120))
    along, lateral = d @ [c, s], d @ [-s, c]
    np.testing.assert_allclose(along, 0.3 * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lateral, 0.5 * np.sin(2 * np.pi * along / 4.0), rtol=0, atol=1e-12)


GRAPH_F = {
    "line": lambda x: 0.4 * x,
    "cubic": lambda x: x**3,
    "semicircle": lambda x: np.sign(x) * (np.sqrt(0.3649 - (np.abs(x) - 0.57) ** 2) - 0.2),
}


@pytest.mark.parametrize("shape", list(GRAPH_F))
def test_graph_lies_on_y_of_x_and_reverses_at_the_ends(shape: str) -> None:
    spec = {"type": "graph", "shape": shape, "a": 0.5, "period": 20.0}
    if shape == "line":
        spec["slope"] = 0.4
    ref = build_reference(spec)
    t = np.linspace(0, 40, 4001)
    s = ref.sample_many(t)
    x, y = s["p"].T
    np.testing.assert_allclose(x, 0.5 * np.sin(2 * np.pi * t / 20.0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(y, GRAPH_F[shape](x), rtol=0, atol=1e-12)
    assert np.all(np.abs(s["theta"]) < np.pi / 2)  # never turns round
    # x_d stops at +a (t = 5, 25) and -a (t = 15, 35): v changes sign there, omega stays finite
    for t_stop, sign_before in ((5.0, 1), (15.0, -1), (25.0, 1), (35.0, -1)):
        around = ref.sample_many(np.array([t_stop - 0.01, t_stop, t_stop + 0.01]))
        assert np.sign(around["v"][0]) == sign_before and np.sign(around["v"][2]) == -sign_before
        assert abs(around["v"][1]) < 1e-15 and abs(around["omega"][1]) < 1e-15
        assert np.all(np.isfinite(around["omega"])) and np.all(np.isfinite(around["domega"]))
    assert np.all(np.isfinite(s["omega"])) and np.all(np.isfinite(s["domega"]))
    # the reversal is backwards driving, not a turn: v < 0 exactly while x_d decreases
    moving = np.abs(np.cos(2 * np.pi * t / 20.0)) > 1e-9
    np.testing.assert_array_equal(np.sign(s["v"][moving]), np.sign(s["dp"][moving, 0]))


def test_semicircle_passes_the_paper_points() -> None:
    ref = build_reference({"type": "graph", "shape": "semicircle", "a": 0.5, "period": 20.0})
    s = ref.sample_many(np.array([0.0, 5.0, 10.0, 15.0]))
    np.testing.assert_allclose(s["p"], [[0, 0], [0.5, 0.4], [0, 0], [-0.5, -0.4]], rtol=0, atol=1e-12)
    # y' = 2.85 at the origin (docs/models.md §6.2): the heading is continuous across x = 0
    assert math.tan(s["theta"][0]) == pytest.approx(0.57 / 0.2, rel=1e-9)
    left, right = ref.sample_many(np.array([10.0 - 1e-6, 10.0 + 1e-6]))["theta"]
    assert abs(left - right) < 1e-4


def test_graph_origin_offsets_the_path() -> None:
    base = build_reference({"type": "graph", "shape": "cubic", "a": 0.5, "period": 20.0})
    moved = build_reference({"type": "graph", "shape": "cubic", "a": 0.5, "period": 20.0, "origin": [1.0, 2.0]})
    t = np.linspace(0, 20, 11)
    np.testing.assert_allclose(moved.sample_many(t)["p"] - base.sample_many(t)["p"], np.tile([1.0, 2.0], (11, 1)))


def test_arc_sweeps_then_rests() -> None:
    ref, t = _ref("arc")
    s = ref.sample_many(t)
    np.testing.assert_allclose(np.hypot(s["p"][:, 0], s["p"][:, 1] - 1.0), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["v"], 1.0 * math.radians(200) / 8, rtol=0, atol=1e-12)
    end_angle = math.radians(-90 - 200)
    end = ref.sample_many(np.array([8.0, 9.0, 50.0]))
    end_point = [math.cos(end_angle), 1 + math.sin(end_angle)]
    np.testing.assert_allclose(end["p"], np.tile(end_point, (3, 1)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(end["v"], 0.0)
    np.testing.assert_array_equal(end["omega"], 0.0)
    just_before = ref.sample(8.0 - 1e-9).theta
    np.testing.assert_allclose(end["theta"], just_before, rtol=0, atol=1e-8)  # the last heading holds


def test_waypoints_interpolate_c1_and_rest_at_the_ends() -> None:
    points, times = np.array([[0, 0], [1, 0], [1.5, 1], [1, 2]], float), np.array([0, 4, 7, 12], float)
    ref = build_reference({"type": "waypoints", "points": points.tolist(), "times": times.tolist()})
    np.testing.assert_allclose(ref.sample_many(times)["p"], points, rtol=0, atol=1e-12)
    # continuous velocity through the interior points, equal to the Catmull-Rom tangent
    for i in (1, 2):
        m = (points[i + 1] - points[i - 1]) / (times[i + 1] - times[i - 1])
        side = ref.sample_many(np.array([times[i] - 1e-7, times[i] + 1e-7]))["dp"]
        np.testing.assert_allclose(side, [m, m], rtol=0, atol=1e-6)
    ends = ref.sample_many(np.array([0.0, 12.0, 13.0, 100.0]))
    np.testing.assert_array_equal(ends["v"], 0.0)
    np.testing.assert_array_equal(ends["dp"], 0.0)
    np.testing.assert_allclose(ends["p"][1:], np.tile(points[-1], (3, 1)))
    # at rest the heading keeps the last direction of motion (from the first motion at t = 0)
    np.testing.assert_allclose(ends["theta"][1:], ref.sample(12.0 - 1e-6).theta, rtol=0, atol=1e-5)
    assert ends["theta"][0] == pytest.approx(ref.sample(1e-6).theta, abs=1e-5)


def test_waypoints_stop_at_a_revisited_point_keeps_the_arrival_heading() -> None:
    ref = build_reference({"type": "waypoints", "points": [[0, 0], [1, 0], [0, 0]], "times": [0, 2, 4]})
    s = ref.sample_many(np.array([2.0 - 1e-6, 2.0, 2.0 + 1e-6]))
    assert s["v"][1] == 0.0
    assert s["theta"][0] == pytest.approx(0.0, abs=1e-9) and s["theta"][1] == pytest.approx(0.0, abs=1e-9)
    assert abs(s["theta"][2]) == pytest.approx(math.pi, abs=1e-9)  # forward path: turns round on the spot


# ---------------------------------------------------------------------------------------------
# The velocity type against closed forms


def _simpson_pose(v, theta, t_end: float, start: tuple[float, float], n: int = 200_000) -> np.ndarray:
    """Independent check: composite Simpson of v e(theta) on [0, t_end] (n even intervals)."""
    t = np.linspace(0.0, t_end, n + 1)
    f = v(t)[:, None] * np.stack([np.cos(theta(t)), np.sin(theta(t))], 1)
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return np.array(start) + (t_end / n) / 3.0 * (w[:, None] * f).sum(axis=0)


def test_constant_velocity_gives_the_exact_circle_beyond_the_precomputed_horizon() -> None:
    x0, y0, th0, v, w = 1.0, -2.0, 0.3, 0.5, 1.0
    ref = build_reference({"type": "velocity", "v": v, "omega": w}, start_pose=(x0, y0, th0), duration=5.0)
    t = np.linspace(0, 60, 601)  # 12x the horizon: the pose table is extended lazily
    s = ref.sample_many(t)
    th = th0 + w * t
    exact = np.stack([x0 + v / w * (np.sin(th) - math.sin(th0)), y0 - v / w * (np.cos(th) - math.cos(th0))], 1)
    np.testing.assert_allclose(s["p"], exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (s["theta"] - th))), 0.0, rtol=0, atol=1e-12)


def test_extending_the_pose_table_does_not_change_samples() -> None:
    spec = {"type": "velocity", "v": 0.5, "omega": {"type": "sine", "amplitude": 1.0, "period": 2 * math.pi}}
    short = build_reference(spec, start_pose=(0, 0, 0), duration=1.0)
    long = build_reference(spec, start_pose=(0, 0, 0), duration=100.0)
    t = np.linspace(0, 30, 97)
    np.testing.assert_allclose(short.sample_many(t)["p"], long.sample_many(t)["p"], rtol=0, atol=1e-12)


def test_seed002_task4_sine_yaw_rate() -> None:
    """v = 0.5, omega = sin t: theta = 1 - cos t exactly; the pose repeats its drift each period."""
    spec = {"type": "velocity", "start": [0, 0, 0], "v": 0.5, "omega": {"type": "sine", "amplitude": 1.0,
                                                                          "period": 2 * math.pi}}
    ref = build_reference(spec, duration=20.0)
    t = np.linspace(0, 20, 201)
    s = ref.sample_many(t)
    np.testing.assert_allclose(np.angle(np.exp(1j * (s["theta"] - (1 - np.cos(t))))), 0.0, rtol=0, atol=1e-12)
    for t_end in (2.0, 2 * math.pi, 17.3):
        expected = _simpson_pose(lambda x: np.full_like(x, 0.5), lambda x: 1 - np.cos(x), t_end, (0.0, 0.0))
        np.testing.assert_allclose(ref.sample(t_end).p, expected, rtol=0, atol=1e-9)
    period = ref.sample_many(2 * math.pi * np.arange(4))["p"]
    np.testing.assert_allclose(period, np.arange(4)[:, None] * period[1], rtol=0, atol=1e-9)


def test_fast_yaw_oscillation_pose() -> None:
    """A 3 Hz, 6 rad/s yaw wobble: the quadrature knots must follow the fastest sine term."""
    spec = {"type": "velocity", "start": [0, 0, 0], "v": 1.0,
            "omega": {"type": "sine", "amplitude": 6.0, "freq_hz": 3.0}}
    ref = build_reference(spec, duration=4.0)
    w = 2 * math.pi * 3.0
    expected = _simpson_pose(lambda x: np.ones_like(x), lambda x: 6.0 / w * (1 - np.cos(w * x)), 4.0, (0.0, 0.0),
                             n=400_000)
    np.testing.assert_allclose(ref.sample(4.0).p, expected, rtol=0, atol=1e-9)


def test_seed001_spiral_speed_and_pose() -> None:
    ref = build_reference({"type": "velocity", "v": [1.5, {"type": "rational", "a": 0.0, "b": 10.0}], "omega": 1.0},
                          start_pose=(0.0, -1.5, 0.0), duration=30.0)
    t = np.array([0.0, 5.0, 10.0, 30.0])
    s = ref.sample_many(t)
    np.testing.assert_allclose(s["v"], 1.5 + t / (t + 10), rtol=0, atol=1e-15)
    np.testing.assert_allclose(s["dv"], 10 / (t + 10) ** 2, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(s["domega"], 0.0)
    expected = _simpson_pose(lambda x: 1.5 + x / (x + 10), lambda x: x, 30.0, (0.0, -1.5))
    np.testing.assert_allclose(s["p"][-1], expected, rtol=0, atol=1e-9)
    assert ref.peak_speed(30.0) == pytest.approx((2.25, 1.0), abs=1e-12)


def test_piecewise_turn_is_straight_arc_straight() -> None:
    """omega steps 0 -> 0.5 -> 0 with v = 0.4: a 0.8 m-radius arc of 1.5 rad between two lines.

    The steps sit off the 0.01 s quadrature grid, so this fails unless they become knots.
    """
    t1, t2 = 5.0037, 8.0037
    ref = build_reference({"type": "velocity", "v": 0.4,
                           "omega": {"type": "piecewise", "times": [0.0, t1, t2], "values": [0.0, 0.5, 0.0]}},
                          start_pose=(0.0, 0.0, 0.0), duration=10.0)
    arc_end = np.array([0.4 * t1 + 0.8 * math.sin(1.5), 0.8 * (1 - math.cos(1.5))])
    exact = arc_end + 0.4 * (10.0 - t2) * np.array([math.cos(1.5), math.sin(1.5)])
    s = ref.sample_many(np.array([t1, t1 + 1.5, t2, 10.0]))
    np.testing.assert_allclose(s["p"][0], [0.4 * t1, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["p"][2], arc_end, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["p"][3], exact, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["theta"], [0.0, 0.75, 1.5, 1.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["omega"], [0.5, 0.5, 0.0, 0.0])


def test_ramp_and_linear_piecewise_values() -> None:
    ref = build_reference({"type": "velocity", "start": [0, 0, 0], "omega": 0.0,
                           "v": [{"type": "ramp", "slope": 0.1, "t0": 1.0, "value": 0.05},
                                 {"type": "piecewise", "times": [0, 2], "values": [0, 1], "interpolation": "linear"}]})
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    s = ref.sample_many(t)
    ramp = 0.05 + 0.1 * np.maximum(0, t - 1)
    lin = np.clip(t / 2, 0, 1)
    np.testing.assert_allclose(s["v"], ramp + lin, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s["dv"], [0.5, 0.5, 0.6, 0.1, 0.1], rtol=0, atol=1e-15)  # right derivatives at kinks
    x = 0.05 * t + 0.05 * np.maximum(0, t - 1) ** 2 + np.where(t <= 2, t**2 / 4, 1 + (t - 2))
    np.testing.assert_allclose(s["p"][:, 0], x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s["p"][:, 1], 0.0, rtol=0, atol=1e-15)


def test_reversing_velocity_profile_drives_backwards() -> None:
    ref = build_reference({"type": "velocity", "start_deg": [1, 1, 90], "v": -0.3, "omega": 0.0})
    s = ref.sample(10.0)
    np.testing.assert_allclose(s.p, [1.0, -2.0], rtol=0, atol=1e-12)
    assert s.v == -0.3 and s.theta == pytest.approx(math.pi / 2)


# ---------------------------------------------------------------------------------------------
# Peak speeds


def test_peak_speed_graph_and_circle() -> None:
    semi = build_reference({"type": "graph", "shape": "semicircle", "a": 0.5, "period": 20.0})
    v_peak, w_peak = semi.peak_speed(40.0)
    assert v_peak == pytest.approx(2 * math.pi * 0.5 / 20 * math.sqrt(1 + (0.57 / 0.2) ** 2), rel=1e-9)
    # |omega| is largest just off the origin, where |f''| = r_s^2 / 0.2^3 and x_dot is at its peak
    assert w_peak == pytest.approx(0.3649 / 0.008 * (math.pi / 20) / (1 + 2.85**2), rel=1e-3)
    circle = build_reference({"type": "circle", "center": [0, 0], "radius": 2.0, "speed": -1.2})
    assert circle.peak_speed(10.0) == pytest.approx((1.2, 0.6), rel=1e-12)
    with pytest.raises(ValueError):
        circle.peak_speed(-1.0)


# ---------------------------------------------------------------------------------------------
# The documented examples


def _doc_examples() -> list[dict[str, Any]]:
    blocks = re.findall(r"```toml\n(.*?)```", DOCS.read_text(encoding="utf-8"), flags=re.S)
    return [tomllib.loads(b)["reference"] for b in blocks]


def test_every_documented_example_builds_and_every_type_is_documented() -> None:
    examples = _doc_examples()
    # the built-in vocabulary; plugins registered by other tests in this process are documented elsewhere
    assert {e["type"] for e in examples} == {name for name, rt in REFERENCE_TYPES.items() if not rt.plugin}
    for spec in examples:
        ref = build_reference(spec, start_pose=(0.0, 0.0, 0.0), duration=5.0)
        s = ref.sample_many(np.linspace(0, 5, 11))
        assert all(np.all(np.isfinite(a)) for a in s.values())


# ---------------------------------------------------------------------------------------------
# Malformed specs: each raises ScenarioError at the right key path

V = {"type": "velocity", "start": [0, 0, 0], "v": 0.5, "omega": 0.0}
C = {"type": "circle", "center": [0, 0], "radius": 1.0, "speed": 1.0}
G = {"type": "graph", "shape": "semicircle", "a": 0.5, "period": 20.0}
W = {"type": "waypoints", "points": [[0, 0], [1, 0], [1, 1]], "times": [0, 1, 2]}
SINE = {"type": "sine", "amplitude": 1.0, "freq_hz": 1.0}
PW = {"type": "piecewise", "times": [0, 1, 2], "values": [0, 1, 0]}
BAD: list[tuple[Any, str, str]] = [
    (3, "reference", "expected a table"),
    ({}, "reference.type", "missing"),
    ({"type": "spline"}, "reference.type", "unknown value 'spline'"),
    ({**V, "omgea": 1}, "reference.omgea", "unknown key"),
    ({k: V[k] for k in ("type", "start", "v")}, "reference.omega", "missing"),
    ({k: V[k] for k in ("type", "v", "omega")}, "reference.start", "missing"),
    ({**V, "start": [0, 0]}, "reference.start", "expected 3 numbers"),
    ({**V, "v": [0.5, {**SINE, "amplitude": "x"}]}, "reference.v[1].amplitude",
     "expected a number, got the string 'x'"),
    ({**V, "v": "fast"}, "reference.v", "expected a number or a term table"),
    ({**V, "v": []}, "reference.v", "at least one term"),
    ({**V, "v": [True]}, "reference.v[0]", "got a boolean"),
    ({**V, "v": {"type": "cosine"}}, "reference.v.type", "unknown value"),
    ({**V, "omega": {**SINE, "amplitud": 1}}, "reference.omega.amplitud", "unknown key"),
    ({**V, "v": {**SINE, "period": 2.0}}, "reference.v.period", "not both"),
    ({**V, "v": {"type": "sine", "amplitude": 1.0}}, "reference.v.freq_hz", "missing"),
    ({**V, "v": {"type": "sine", "amplitude": 1.0, "period": 0}}, "reference.v.period", "positive"),
    ({**V, "v": {**SINE, "phase": 1, "phase_deg": 2}}, "reference.v.phase_deg", "not both"),
    ({**V, "v": {"type": "ramp"}}, "reference.v.slope", "missing"),
    ({**V, "v": {"type": "rational", "a": 1.5, "b": 0}}, "reference.v.b", "positive"),
    ({**V, "omega": {**PW, "times": [0, 2, 1]}}, "reference.omega.times[2]", "increasing"),
    ({**V, "omega": {**PW, "values": [0, 1]}}, "reference.omega.values", "expected 3 values"),
    ({**V, "omega": {**PW, "interpolation": "cubic"}}, "reference.omega.interpolation", "unknown value"),
    ({**V, "omega": {**PW, "times": [0], "values": [1], "interpolation": "linear"}}, "reference.omega.times",
     "at least 2"),
    ({"type": "line", "start": [0, 0], "heading": 0, "speed": -1}, "reference.speed", "positive"),
    ({"type": "line", "start": [0, 0], "speed": 1}, "reference.heading", "missing"),
    ({"type": "line", "start": [0, 0], "heading": 0, "heading_deg": 0, "speed": 1}, "reference.heading_deg",
     "not both"),
    ({**C, "radius": 0}, "reference.radius", "positive"),
    ({**C, "radius": True}, "reference.radius", "got a boolean"),
    ({**C, "speed": 0}, "reference.speed", "non-zero"),
    ({**C, "center": "origin"}, "reference.center", "expected an array"),
    ({**C, "center": [0, "y"]}, "reference.center[1]", "got the string 'y'"),
    ({**C, "start_angle": "north"}, "reference.start_angle", "expected a number"),
    ({"type": "sinusoid", "start": [0, 0], "heading": 0, "speed": 1, "amplitude": 1, "wavelength": -4},
     "reference.wavelength", "positive"),
    ({**G, "shape": "ellipse"}, "reference.shape", "unknown value"),
    ({**G, "a": 0}, "reference.a", "positive"),
    ({**G, "period": -20}, "reference.period", "positive"),
    ({**G, "shape": "cubic", "slope": 1.0}, "reference.slope", "unknown key"),
    ({**G, "a": 1.2}, "reference.a", "a < a_s + r_s"),
    ({**G, "b_s": 0.0}, "reference.b_s", "jumps at x = 0"),
    ({**G, "r_s": 0.5}, "reference.r_s", "r_s > |a_s|"),
    ({**G, "origin": [0, 0, 0]}, "reference.origin", "expected 2 numbers"),
    ({"type": "arc", "center": [0, 0], "radius": 1, "sweep": 0, "duration": 1}, "reference.sweep", "non-zero"),
    ({"type": "arc", "center": [0, 0], "radius": 1, "sweep": 1, "duration": 0}, "reference.duration", "positive"),
    ({**W, "points": [[0, 0]], "times": [0]}, "reference.points", "at least 2"),
    ({**W, "points": "abc"}, "reference.points", "expected an array"),
    ({**W, "points": [[0, 0], [1, 0, 0], [1, 1]]}, "reference.points[1]", "expected 2 numbers"),
    ({**W, "points": [[0, 0], ["x", 0], [1, 1]]}, "reference.points[1][0]", "got the string 'x'"),
    ({**W, "times": [0, 1]}, "reference.times", "expected 3 times"),
    ({**W, "times": [0, 0, 2]}, "reference.times[1]", "increasing"),
]


@pytest.mark.parametrize(("spec", "key", "fragment"), BAD, ids=[f"{i}:{b[1]}" for i, b in enumerate(BAD)])
def test_malformed_spec_names_the_key(spec: Any, key: str, fragment: str) -> None:
    with pytest.raises(ScenarioError) as info:
        build_reference(spec)
    assert info.value.key == key
    assert fragment in info.value.message


def test_error_path_follows_the_table_path() -> None:
    with pytest.raises(ScenarioError) as info:
        build_reference({**C, "radius": -1}, path="robots[0].reference")
    assert info.value.key == "robots[0].reference.radius"
