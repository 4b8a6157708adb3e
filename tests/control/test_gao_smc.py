"""Seed 001's sliding-mode follower: model derivatives, the reaching law, signs and the paper's experiment."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from helpers import make_diffdrive, run_nominal

from formation_mj.control.base import Command, Controller, FormationSlot, Observation, RobotState
from formation_mj.control.controllers import get_controller
from formation_mj.control.geometry import leader_frame_offset

DT = 1e-3
D1 = 0.1  # seed 001's look-ahead distance d1 [m]
SLOT = FormationSlot("leader", float(np.hypot(2.8, 0.6)), float(np.arctan2(0.6, 2.8)))  # l* = (2.8, 0.6) m
FOLLOWER0 = np.array([2.2, -1.8, np.pi / 2])


def v_leader(t: float | np.ndarray) -> float | np.ndarray:
    """Seed 001's leader speed 1.5 + t / (t + 10) m/s (with w = 1 rad/s, from (0, -1.5, 0))."""
    return 1.5 + t / (t + 10.0)


def seed001_leader(duration: float) -> Callable[[float], RobotState]:
    """The leader's exact motion on the control grid: theta = t, position by Simpson quadrature of v e(t)."""
    tk = np.arange(round(duration / DT) + 2) * DT

    def vel(t: np.ndarray) -> np.ndarray:
        return np.stack([v_leader(t) * np.cos(t), v_leader(t) * np.sin(t)], axis=1)

    inc = DT / 6.0 * (vel(tk[:-1]) + 4.0 * vel(tk[:-1] + DT / 2) + vel(tk[1:]))
    pos = np.vstack([[0.0, -1.5], np.array([0.0, -1.5]) + np.cumsum(inc, axis=0)])

    def state(t: float) -> RobotState:
        x, y = pos[round(t / DT)]
        return RobotState(x, y, t, u=v_leader(t), omega=1.0, a=10.0 / (t + 10.0) ** 2, alpha=0.0, stamp=t)

    return state


class LeaderProfile(Controller):
    """Drives the plant's robot 0 with the leader's velocity profile (the follower reads the exact states)."""

    name = "seed001_leader_profile"
    role = "leader"

    def step(self, obs: Observation) -> Command:
        return Command("velocity", np.array([v_leader(obs.t), 1.0]))


def seed001_run(duration: float, **gains: float) -> dict[str, np.ndarray]:
    law = get_controller("gao_smc")(make_diffdrive("f", d=D1), gains, control_period=DT)
    leader = LeaderProfile(make_diffdrive("leader", d=D1), control_period=DT)
    out = run_nominal(
        [leader, law],
        np.array([[0.0, -1.5, 0.0], FOLLOWER0]),
        lambda t, s: [SLOT, SLOT],
        duration,
        leader_states=seed001_leader(duration),
    )
    sig = {k: np.array([d[1][k] for d in out["diag"]]) for k in ("s1", "s2", "e1", "e2")}
    return {"t": out["t"], "s": np.stack([sig["s1"], sig["s2"]], 1), "e": np.stack([sig["e1"], sig["e2"]], 1)}


def reaching_times(t: np.ndarray, s: np.ndarray, tol: float) -> np.ndarray:
    return np.array(
        [t[np.argmax(np.abs(s[:, i]) < tol)] if np.any(np.abs(s[:, i]) < tol) else np.inf for i in range(2)]
    )


def check_theorem(out: dict[str, np.ndarray], f: float) -> None:
    """s_dot = -f sgn(s) until s = 0 (paper eq. 9), then e -> 0 at rate k: the reaching times are |s(0)| / f."""
    t, s, e = out["t"], out["s"], out["e"]
    predicted = np.abs(s[0]) / f
    reached = reaching_times(t, s, f * DT)
    assert reached == pytest.approx(predicted, rel=0.1)
    for i in range(2):
        before = t < reached[i]
        assert np.abs(s[before, i] - (s[0, i] - np.sign(s[0, i]) * f * t[before])).max() < 0.01 * abs(s[0, i])
        # It stays on the surface, within the one-sample overshoot f dt of a sampled sgn.
        assert np.abs(s[t >= reached[i], i]).max() < 2.0 * f * DT
    assert np.abs(e[t >= reached.max() + 0.5]).max() < 1e-3


def test_seed001_initial_errors_and_surfaces() -> None:
    law = get_controller("gao_smc")(make_diffdrive("f", d=D1), control_period=DT)
    lead = seed001_leader(0.0)(0.0)
    own = RobotState(*FOLLOWER0)
    law.step(Observation(0.0, own, SLOT, leader=lead))
    diag = law.diagnostics()
    assert (diag["e1"], diag["e2"]) == pytest.approx((0.6, 0.8), abs=1e-12)  # docs/models.md §3.4: e(0) = (0.6, 0.8)
    geom = np.array([2.8, 0.6]) - leader_frame_offset(np.array([0.0, -1.5, 0.0]), FOLLOWER0, D1)
    assert geom == pytest.approx([0.6, 0.8], abs=1e-12)
    # The follower is at rest, so e_dot = -d l / dt comes from the leader's motion alone: check it numerically.
    h = 1e-6
    lead_h = np.array([v_leader(0.0) * h, -1.5, h])  # first order in h is all the difference quotient needs
    e_dot = (np.array([2.8, 0.6]) - leader_frame_offset(lead_h, FOLLOWER0, D1) - geom) / h
    assert (diag["s1"], diag["s2"]) == pytest.approx(e_dot + 12.0 * geom, abs=1e-4)


def random_pair(rng: np.random.Generator) -> tuple[RobotState, RobotState]:
    lead = RobotState(
        *rng.uniform(-1, 1, 2),
        rng.uniform(-np.pi, np.pi),
        u=rng.uniform(0.2, 1.5),
        omega=rng.uniform(-1, 1),
        a=rng.uniform(-0.5, 0.5),
        alpha=rng.uniform(-0.5, 0.5),
    )
    own = RobotState(*rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi), u=rng.uniform(-1, 1), omega=rng.uniform(-1, 1))
    return lead, own


def advance(r: RobotState, acc: tuple[float, float], h: float, n: int = 20) -> RobotState:
    """Exact-enough unicycle motion under constant (a, beta) for a time h (RK4, n substeps)."""
    x = np.array([r.x, r.y, r.theta, r.u, r.omega])

    def f(z: np.ndarray) -> np.ndarray:
        return np.array([z[3] * np.cos(z[2]), z[3] * np.sin(z[2]), z[4], acc[0], acc[1]])

    dt = h / n
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return RobotState(*x[:3], u=x[3], omega=x[4], a=acc[0], alpha=acc[1])


@pytest.mark.parametrize("seed", range(8))
def test_surface_rate_is_the_reaching_law(seed: int) -> None:
    # Along the true motion of both robots, with the follower applying the law's own (v_dot, w_dot), the
    # surfaces must move as s_dot = -G sgn(s): this checks the model e_dot and the complete drift h together.
    rng = np.random.default_rng(seed)
    lead, own = random_pair(rng)
    slot = FormationSlot("leader", rng.uniform(0.3, 1.5), rng.uniform(-np.pi, np.pi))
    law = get_controller("gao_smc")(make_diffdrive("f", d=D1), {"f1": 0.7, "f2": 0.3}, control_period=DT)
    mu_dot = law.step(Observation(0.0, own, slot, leader=lead)).values
    s0 = np.array([law.diagnostics()["s1"], law.diagnostics()["s2"]])
    h = 1e-5  # central difference: error h^2 s_ddd / 6, and s_ddd reaches ~1e5 for the wilder random states
    s = []
    for sign in (1.0, -1.0):
        lead_h = advance(lead, (lead.a, lead.alpha), sign * h)
        own_h = advance(own, tuple(mu_dot), sign * h)
        law.step(Observation(sign * h, own_h, slot, leader=lead_h))
        s.append([law.diagnostics()["s1"], law.diagnostics()["s2"]])
    s_dot = (np.array(s[0]) - np.array(s[1])) / (2 * h)
    assert s_dot == pytest.approx(-np.array([0.7, 0.3]) * np.sign(s0), abs=1e-5)


DISPLACED = {"left": (0.0, 0.05), "right": (0.0, -0.05), "ahead": (0.05, 0.0), "behind": (-0.05, 0.0)}


@pytest.mark.parametrize("where", DISPLACED)
def test_displaced_follower_is_pulled_back(where: str) -> None:
    # Leader along +x at 0.5 m/s; slot 0.5 m straight behind (psi_d = pi); follower moving with the leader, so
    # e_dot(0) = 0 and only the displacement drives s = k e. Hold the first command and let both robots move.
    # A 1e-3 boundary layer keeps the undisplaced surface, zero up to rounding, from switching at full gain
    # (pure sgn would act on s = 1e-16); the displaced surface, |s| = 0.6, sees sgn either way.
    dx, dy = DISPLACED[where]
    lead = RobotState(0.0, 0.0, 0.0, u=0.5)
    own = RobotState(-0.5 - D1 + dx, dy, 0.0, u=0.5)
    slot = FormationSlot("leader", 0.5, np.pi)
    law = get_controller("gao_smc")(make_diffdrive("f", d=D1), {"boundary_layer": 1e-3}, control_period=DT)
    mu_dot = law.step(Observation(0.0, own, slot, leader=lead)).values
    e0 = np.array([law.diagnostics()["e1"], law.diagnostics()["e2"]])
    assert e0 == pytest.approx([-dx, -dy], abs=1e-12)
    i = 0 if dx else 1
    h = 0.01  # short enough that the turn's third-order effect on e2 (v w_dot h^3 / 6) stays below 2 %
    lead_h, own_h = advance(lead, (0.0, 0.0), h), advance(own, tuple(mu_dot), h)
    e_h = slot.offset - leader_frame_offset(
        np.array([lead_h.x, lead_h.y, lead_h.theta]), np.array([own_h.x, own_h.y, own_h.theta]), D1
    )
    assert abs(e_h[i]) < abs(e0[i])  # the displaced component shrinks...
    assert abs(e_h[i] - e0[i]) == pytest.approx(0.5 * 0.5 * h**2, rel=0.05)  # ...at e_ddot = -f sgn(s)
    assert abs(e_h[1 - i]) < 1e-4  # ...without pushing the other one off


@pytest.mark.parametrize("boundary_layer", [0.0, 0.01])
def test_seed001_experiment_time_compressed(boundary_layer: float) -> None:
    # Seed 001's set-up with f = 5 instead of 0.5: the same theorem, reaching times ten times shorter.
    f = 5.0
    out = seed001_run(3.2, f1=f, f2=f, boundary_layer=boundary_layer)
    assert out["e"][0] == pytest.approx([0.6, 0.8], abs=1e-12)
    check_theorem(out, f)


@pytest.mark.slow
def test_seed001_experiment() -> None:
    # The paper's gains f = 0.5: s(0) = (8.9, 11.8) from rest, so s reaches 0 near 17.8 s and 23.6 s (docs/models.md §3.5).
    out = seed001_run(26.5)
    assert out["e"][0] == pytest.approx([0.6, 0.8], abs=1e-12)
    check_theorem(out, 0.5)
