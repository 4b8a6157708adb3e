"""The heading-aware pair barrier of unicycles (docs/safety-filter.md §2a): it keeps the chassis
apart while giving the filter the steering that a barrier point ahead of the axle brings, and it
does not count the point's look-ahead twice for robots that drive side by side (formations).
Its rows are the derivatives of its h along unicycle motion (finite differences); and two
robots side by side at seed 002's slot spacing are inside the look-ahead discs but outside this
barrier."""

from __future__ import annotations

import numpy as np
import pytest

from formation_mj.cbf.barriers import world_rows
from formation_mj.cbf.points import cover_radius, point
from tests.helpers import make_diffdrive

D = 0.05  # the point ahead [m], seed 002's look-ahead
GAIN = 2.0


def _safe(p, margin: float = 0.01) -> np.ndarray:
    dist = 2 * cover_radius(p, D) + margin
    return np.array([[np.nan, dist], [dist, np.nan]])


def _rows(p, kind: str, states: np.ndarray):
    """The one pair row of two robots of `kind` at states (x, y, theta, v, omega) each."""
    rows = np.column_stack([states[:, :3], states[:, 3], np.zeros(2), states[:, 4]])
    pts = [point(p, kind, 2, rows[i], D) for i in range(2)]
    r = world_rows(pts, _safe(p), GAIN, np.zeros((2, 2)), [], None, np.zeros(2))
    assert r.G.shape[0] == 1
    return r


def _unicycle(states: np.ndarray, u: np.ndarray, kind: str, dt: float) -> np.ndarray:
    """One step of exact-enough unicycle motion (RK4) under velocity or acceleration commands."""
    def f(s: np.ndarray) -> np.ndarray:
        out = np.zeros_like(s)
        v, om = (u[:, 0], u[:, 1]) if kind == "velocity" else (s[:, 3], s[:, 4])
        out[:, 0], out[:, 1], out[:, 2] = v * np.cos(s[:, 2]), v * np.sin(s[:, 2]), om
        if kind == "acceleration":
            out[:, 3], out[:, 4] = u[:, 0], u[:, 1]
        return out
    k1 = f(states)
    k2 = f(states + dt / 2 * k1)
    k3 = f(states + dt / 2 * k2)
    k4 = f(states + dt * k3)
    return states + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("seed", range(5))
def test_first_order_row_is_h_dot(seed: int) -> None:
    """Velocity commands: G u + b + gamma h is h' (the row's constant parts moved back), against a
    central difference of h along the motion, from random poses and turning commands."""
    rng = np.random.default_rng(seed)
    p = make_diffdrive()
    s = np.column_stack([rng.uniform(-0.2, 0.2, (2, 2)), rng.uniform(-np.pi, np.pi, 2), np.zeros((2, 2))])
    u = np.column_stack([rng.uniform(-0.5, 0.5, 2), rng.uniform(-2, 2, 2)])
    s[:, 3:] = u  # the velocities are the commands
    dt = 1e-5
    r0 = _rows(p, "velocity", s)
    hp = _rows(p, "velocity", _unicycle(s, u, "velocity", dt)).h[0]
    hm = _rows(p, "velocity", _unicycle(s, u, "velocity", -dt)).h[0]
    assert np.isclose((hp - hm) / (2 * dt), r0.G[0] @ u.reshape(-1) - r0.b[0] - GAIN * r0.h[0], rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("seed", range(5))
def test_second_order_row_is_h_ddot(seed: int) -> None:
    """Acceleration commands: G u - b - 2 gamma h' - gamma^2 h is h'' (second central difference)."""
    rng = np.random.default_rng(seed)
    p = make_diffdrive()
    s = np.column_stack([rng.uniform(-0.2, 0.2, (2, 2)), rng.uniform(-np.pi, np.pi, 2),
                         rng.uniform(-0.5, 0.5, 2), rng.uniform(-2, 2, 2)])
    u = np.column_stack([rng.uniform(-1, 1, 2), rng.uniform(-10, 10, 2)])
    dt = 1e-4
    r0 = _rows(p, "acceleration", s)
    hp = _rows(p, "acceleration", _unicycle(s, u, "acceleration", dt)).h[0]
    hm = _rows(p, "acceleration", _unicycle(s, u, "acceleration", -dt)).h[0]
    hdot = (hp - hm) / (2 * dt)
    hddot = (hp - 2 * r0.h[0] + hm) / dt**2
    lhs = r0.G[0] @ u.reshape(-1) - r0.b[0]
    assert np.isclose(hddot + 2 * GAIN * hdot + GAIN**2 * r0.h[0], lhs, rtol=1e-4, atol=1e-6)


def test_side_by_side_at_the_slot_spacing_is_inside_the_barrier_only_with_the_look_ahead_discs() -> None:
    """Seed 002's string: robots of radius 0.05 m side by side 0.13 m apart (30 mm between chassis).
    The look-ahead discs (0.1 m radius) overlap there; the heading-aware barrier is positive, by
    the 10 mm margin less than the 30 mm gap, and it goes to zero as the chassis meet the margin."""
    p = make_diffdrive()
    side = np.array([[0.0, 0.0, 0.3, 0.0, 0.0], [0.0, 0.13, 0.3, 0.0, 0.0]])
    side[:, :2] = side[:, :2] @ np.array([[np.cos(0.3), np.sin(0.3)], [-np.sin(0.3), np.cos(0.3)]])
    r = _rows(p, "acceleration", side)
    look_ahead = 0.13**2 - _safe(p)[0, 1] ** 2
    assert look_ahead < 0 < r.h[0]
    touching = side.copy()
    touching[1, :2] = touching[0, :2] + (side[1, :2] - side[0, :2]) * (0.11 + 0.005) / 0.13
    assert abs(_rows(p, "acceleration", touching).h[0]) < 1e-9
    # head-on (opposite headings), the discs about the points are what keeps the chassis apart
    nose = np.array([[0.0, 0.0, 0.0, 0.0, 0.0], [0.2, 0.0, np.pi, 0.0, 0.0]])
    ahead = 0.2 - 2 * D  # between the points
    assert _rows(p, "acceleration", nose).h[0] <= ahead**2 - _safe(p)[0, 1] ** 2


@pytest.mark.parametrize("seed", range(5))
def test_a_mixed_pairs_second_order_row_holds_the_turning_partner_on_its_turn(seed: int) -> None:
    """A follower on acceleration commands and a leader on velocity commands turning at a steady
    rate (seed 002 task 1's leader on its circle): the follower's row is h'' + 2 gamma h' + gamma^2 h
    of the true motion, the leader's centripetal acceleration included (held at constant velocity
    instead, the row is off by 2 dp . a_leader)."""
    rng = np.random.default_rng(seed)
    p = make_diffdrive()
    s = np.column_stack([rng.uniform(-0.3, 0.3, (2, 2)), rng.uniform(-np.pi, np.pi, 2),
                         [rng.uniform(-0.5, 0.5), 0.5], [rng.uniform(-2, 2), 1.0]])
    u = np.array([rng.uniform(-1, 1), rng.uniform(-10, 10)])
    lead = s[1, 3:].copy()  # the leader holds its (v, omega)

    def rows(st: np.ndarray):
        r = np.column_stack([st[:, :3], st[:, 3], np.zeros(2), st[:, 4]])
        pts = [point(p, "acceleration", 2, r[0], D), point(p, "velocity", 2, r[1], D)]
        out = world_rows(pts, _safe(p), GAIN, np.zeros((2, 2)), [], None, np.zeros(2))
        return out, [k for k, lv in enumerate(pt.level for pt in pts)]

    def step(st: np.ndarray, dt: float) -> np.ndarray:
        acc = _unicycle(st[:1], u[None], "acceleration", dt)
        vel = _unicycle(st[1:], lead[None], "velocity", dt)
        return np.vstack([acc, vel])

    dt = 1e-4
    r0, _ = rows(s)
    second = int(np.argmax(r0.G[:, 0] != 0.0))  # the follower's row (its columns come first)
    h = [rows(step(s, x))[0].h[second] for x in (-dt, 0.0, dt)]
    hdot, hddot = (h[2] - h[0]) / (2 * dt), (h[2] - 2 * h[1] + h[0]) / dt**2
    lhs = r0.G[second] @ np.concatenate([u, lead]) - r0.b[second]
    assert np.isclose(hddot + 2 * GAIN * hdot + GAIN**2 * h[1], lhs, rtol=1e-4, atol=1e-6)
