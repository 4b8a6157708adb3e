"""Seed 000's avoidance function (eqs. 6-14) and the omni_planner leader on the nominal plant."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_omni
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_mj.control.base import Observation, Obstacle, ReferenceSample
from formation_mj.control.controllers import get_controller
from formation_mj.control.obstacles import (
    AvoidanceDisc,
    HeadingRateEstimator,
    ReferenceFreeze,
    avoidance_gradient,
    avoidance_hessian,
    avoidance_value,
    collision_radius,
    desired_heading,
    detection_radius,
    distance,
    first_clear_time,
    modified_error,
)
from formation_mj.sim.nominal import NominalPlant

OMEGA_SINE = 2 * np.pi * 0.3 / 4  # seed 000's sine: wavelength 4 m at 0.3 m/s


def sine_reference(t: float) -> ReferenceSample:
    """p_w(t) = (0.3 t, 0.5 sin(2 pi 0.3 t / 4)): tangent heading, speed, yaw rate and their rates."""
    w = OMEGA_SINE
    dp = np.array([0.3, 0.5 * w * np.cos(w * t)])
    ddp = np.array([0.0, -0.5 * w**2 * np.sin(w * t)])
    dddy = -0.5 * w**3 * np.cos(w * t)
    v2 = float(dp @ dp)
    # x is linear in t, so omega = x' y'' / v^2 and its rate follows by the quotient rule.
    return ReferenceSample(
        p=np.array([0.3 * t, 0.5 * np.sin(w * t)]), dp=dp, ddp=ddp, theta=float(np.arctan2(dp[1], dp[0])),
        v=float(np.sqrt(v2)), omega=float(dp[0] * ddp[1] / v2), dv=float(dp @ ddp / np.sqrt(v2)),
        domega=float(dp[0] * (dddy / v2 - 2.0 * ddp[1] * (dp @ ddp) / v2**2)),
    )


def line_reference(t: float) -> ReferenceSample:
    return ReferenceSample(p=np.array([0.3 * t, 0.0]), dp=np.array([0.3, 0.0]), ddp=np.zeros(2), theta=0.0,
                           v=0.3, omega=0.0)


def run_planner(law, pose, reference, obstacles, duration, dt):
    """The planner alone on the nominal plant, with its reference function and the obstacles."""
    plant = NominalPlant([law.params], np.array([pose]), timestep=dt)
    xs, diag = [], []
    for k in range(round(duration / dt) + 1):
        t = k * dt
        s = plant.states()[0]
        obs = Observation(t, s, reference(t), obstacles=obstacles, reference=reference)
        if k == 0:
            law.reset(obs)
        cmd = law.step(obs)
        xs.append([s.x, s.y, s.theta])
        diag.append(law.diagnostics())
        plant.advance([cmd], dt)
    return np.arange(len(xs)) * dt, np.array(xs), diag


discs = st.builds(
    lambda r_c, depth, cx, cy: AvoidanceDisc(np.array([cx, cy]), r_c, r_c + depth),
    st.floats(0.1, 1.0), st.floats(0.1, 1.0), st.floats(-2, 2), st.floats(-2, 2),
)


@settings(max_examples=150, deadline=None)
@given(disc=discs, frac=st.floats(0.03, 0.97), angle=st.floats(-np.pi, np.pi),
       phi=st.tuples(st.floats(0.5, 2.0), st.floats(0.5, 2.0)))
def test_gradient_and_hessian_match_finite_differences(disc, frac, angle, phi):
    # A point inside the band in the phi metric: D = r_c (1.01 + frac) ... < r_b.
    dist = 1.01 * disc.r_c + frac * (disc.r_b - 1.01 * disc.r_c)
    pos = disc.center + dist * np.array([phi[0] * np.cos(angle), phi[1] * np.sin(angle)])
    assert distance(pos, disc.center, phi) == pytest.approx(dist)

    def f(p):
        return avoidance_value(distance(p, disc.center, phi), disc.r_b, disc.r_c)

    h = 1e-6 * disc.r_c
    fd = np.array([(f(pos + h * e) - f(pos - h * e)) / (2 * h) for e in np.eye(2)])
    grad, hit = avoidance_gradient(pos, disc, phi)
    assert not hit
    assert np.allclose(grad, fd, rtol=1e-4, atol=1e-6 * max(1.0, np.abs(fd).max()))
    fd_h = np.array([(avoidance_gradient(pos + h * e, disc, phi)[0] - avoidance_gradient(pos - h * e, disc, phi)[0])
                     / (2 * h) for e in np.eye(2)]).T
    hess = avoidance_hessian(pos, disc, phi)
    assert np.allclose(hess, fd_h, rtol=1e-4, atol=1e-6 * max(1.0, np.abs(fd_h).max()))


@pytest.mark.parametrize("dist_over_rb", [1.0, 1.3, 5.0])
def test_f_and_gradient_vanish_outside_detection_radius(dist_over_rb):
    disc = AvoidanceDisc(np.array([1.0, -2.0]), 0.4, 1.0)
    pos = disc.center + dist_over_rb * disc.r_b * np.array([0.6, 0.8])
    assert avoidance_value(distance(pos, disc.center), disc.r_b, disc.r_c) == 0.0
    grad, hit = avoidance_gradient(pos, disc)
    assert np.all(grad == 0.0) and not hit
    # Just inside the band f is positive: the boundary is where the function switches on.
    inside = disc.center + 0.99 * disc.r_b * np.array([0.6, 0.8])
    assert avoidance_value(distance(inside, disc.center), disc.r_b, disc.r_c) > 0.0


@settings(max_examples=100, deadline=None)
@given(disc=discs, frac=st.floats(0.02, 0.98), angle=st.floats(-np.pi, np.pi),
       ref=st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
def test_modified_error_pushes_away_from_obstacle_in_band(disc, frac, angle, ref):
    radial = np.array([np.cos(angle), np.sin(angle)])
    pos = disc.center + (disc.r_c + frac * (disc.r_b - disc.r_c)) * radial
    e_mod, _ = modified_error(pos, np.array(ref), [disc])
    e = pos - np.array(ref)
    # -E' is the commanded direction: grad f adds an outward (away from the obstacle) part.
    assert -e_mod @ radial > -e @ radial
    # With the reference on the robot, the robot is driven straight outwards.
    e0, _ = modified_error(pos, pos, [disc])
    beta = desired_heading(e0)
    assert np.allclose([np.cos(beta), np.sin(beta)], radial, atol=1e-9)


def test_desired_heading_is_direction_of_minus_modified_error():
    for e_mod in ([1.0, 2.0], [-0.3, 0.1], [0.2, -5.0]):
        b = desired_heading(np.array(e_mod))
        assert np.allclose([np.cos(b), np.sin(b)], -np.array(e_mod) / np.linalg.norm(e_mod))


def test_collision_is_flagged_and_clamped_to_finite_push():
    disc = AvoidanceDisc(np.zeros(2), 0.4, 1.0)
    deep, hit = avoidance_gradient(np.array([0.1, 0.0]), disc)
    rim, rim_hit = avoidance_gradient(np.array([1.01 * 0.4, 0.0]), disc)
    assert hit and not rim_hit
    assert np.all(np.isfinite(deep)) and np.allclose(deep, rim)
    assert deep[0] < 0.0  # still toward the obstacle, so -E' pushes out


def test_collision_radius_covers_obstacle_and_robot():
    params = make_omni()
    gains = {"r_c": 0.05, "r_b": 0.6}
    disc = Obstacle("d", "disc", np.array([0.0, 0.0]), radius=0.3)
    box = Obstacle("b", "box", np.array([0.0, 0.0]), half_size=(0.3, 0.4), yaw=0.7)
    assert collision_radius(disc, params, gains) == pytest.approx(0.3 + params.body_radius + 0.05)
    # A box is replaced by its circumscribed disc, radius hypot(0.3, 0.4) = 0.5 for any yaw.
    assert collision_radius(box, params, gains) == pytest.approx(0.5 + params.body_radius + 0.05)
    assert detection_radius(box, params, gains) == pytest.approx(0.5 + params.body_radius + 0.65)


def test_heading_rate_estimate_matches_rotation_rate():
    est = HeadingRateEstimator(window=0.05)
    rate, dt = 0.7, 1e-3
    out = [est.update(k * dt, 2.0 * np.array([np.cos(rate * k * dt), np.sin(rate * k * dt)])) for k in range(500)]
    # Backward difference over 50 ms of a circle: chord/arc error ~ (rate T)^2/24, here < 1e-4.
    assert out[-1] == pytest.approx(rate, rel=1e-3)


def test_reference_clock_stops_in_band_and_moves_after():
    disc = AvoidanceDisc(np.array([3.0, 0.0]), 0.4, 1.0)
    freeze = ReferenceFreeze([disc], tau0=0.0)
    dt = 0.01
    taus = [freeze.update(np.array([x, 0.5]), dt, None) for x in (1.0, 1.5, 2.5, 2.8, 3.2, 4.5, 5.0)]
    # out, out, in, in, in, out, out (D = 2.06, 1.58, 0.71, 0.54, 0.54, 1.58, 2.06)
    assert np.allclose(np.diff(taus), [dt, dt, 0.0, 0.0, 0.0, dt])


def test_first_clear_time_lies_beyond_the_band():
    disc = AvoidanceDisc(np.array([3.0, 0.05]), 0.4, 1.0)
    tau = first_clear_time(line_reference, 9.0, [disc], margin=0.1, horizon=60.0, step=0.05)
    assert distance(line_reference(tau).p, disc.center) >= disc.r_b + 0.1
    assert distance(line_reference(tau - 0.05).p, disc.center) < disc.r_b + 0.1
    assert line_reference(tau).p[0] > disc.center[0]


def test_planner_tracks_reference_without_obstacles():
    law = get_controller("omni_planner")(make_omni("leader"), control_period=0.01)
    t, x, diag = run_planner(law, [0.08, -0.1, 0.4], sine_reference, (), 10.0, 0.01)
    err = np.array([d["error"] for d in diag])
    assert err[0] > 0.1
    # dE/dt = -k_p E with k_p = 1 s^-1: 0.13 m e^-8 = 4e-5 m, plus the zero-order-hold lag.
    assert err[t > 8.0].max() < 1e-3
    heading = np.array([sine_reference(tt).theta for tt in t])
    assert np.abs(x[t > 8.0, 2] - heading[t > 8.0]).max() < 1e-2


def test_planner_passes_obstacle_on_its_path_and_pauses_reference():
    params = make_omni("leader")
    centre = sine_reference(5.0).p  # on the path, where it bends
    obstacle = Obstacle("post", "disc", centre, radius=0.1)
    law = get_controller("omni_planner")(params, control_period=0.01)
    r_c = collision_radius(obstacle, params, law.gains)
    r_b = detection_radius(obstacle, params, law.gains)
    _, x, diag = run_planner(law, [0.0, 0.0, sine_reference(0.0).theta], sine_reference, (obstacle,), 25.0, 0.01)
    dist = np.linalg.norm(x[:, :2] - centre, axis=1)
    tau = np.array([d["tau"] for d in diag])
    band = dist < r_b
    assert band.any() and not band[-1]
    assert dist.min() > r_c
    assert max(d["collision"] for d in diag) == 0.0
    # The clock stands still inside the band and runs with time outside it.
    both_in, both_out = band[1:] & band[:-1], ~band[1:] & ~band[:-1]
    assert np.all(np.diff(tau)[both_in] == 0.0)
    assert np.allclose(np.diff(tau)[both_out], 0.01)
    # Past the obstacle, tracking the (resumed) reference again.
    assert x[-1, 0] > centre[0] + r_b
    assert diag[-1]["error"] < 1e-3


def test_literal_freeze_deadlocks_when_path_crosses_band():
    # Without skipping the occluded segment the frozen reference sits in the band and the robot
    # rests where -E' = grad f: the descent of |E|^2/2 + f has its minimum inside the band.
    params = make_omni("leader")
    centre = sine_reference(5.0).p
    law = get_controller("omni_planner")(params, {"skip_occluded": False}, control_period=0.01)
    obstacle = Obstacle("post", "disc", centre, radius=0.1)
    _, x, diag = run_planner(law, [0.0, 0.0, sine_reference(0.0).theta], sine_reference, (obstacle,), 25.0, 0.01)
    assert diag[-1]["frozen"] == 1.0
    assert x[-1, 0] < centre[0]


@pytest.mark.parametrize(("k_t", "passes"), [(0.0, False), (0.1, True)])
def test_head_on_saddle_and_circulation(k_t, passes):
    # Head-on, the line through the obstacle is invariant: the descent stops at a saddle unless
    # the optional circulation term k_t S grad f breaks the symmetry.
    law = get_controller("omni_planner")(make_omni("leader"), {"k_t": k_t}, control_period=0.01)
    obstacle = Obstacle("post", "disc", np.array([3.0, 0.0]), radius=0.1)
    _, x, _ = run_planner(law, [0.0, 0.0, 0.0], line_reference, (obstacle,), 25.0, 0.01)
    assert (x[-1, 0] > 5.0) == passes
