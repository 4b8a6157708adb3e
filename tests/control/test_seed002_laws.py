"""Seed 002's sliding-mode followers (sole_smc, ndob_smc, defoort_2smc) on the nominal plant.

Theorem runs use the paper's assumptions (control every 1 ms, no disturbance, unsaturated unless
a test says otherwise) and its task 1: leader q1 = (0.5, 0, pi/2) on v = 0.5 m/s, w = 1 rad/s,
followers q2 = (0.8, -0.4, 0), q3 = (1, 0.5, pi) at rest, slots F2 (0.13, pi/2), F3 (0.26, pi/2).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from helpers import make_diffdrive, make_omni, run_nominal

from formation_mj.control.base import Command, Controller, FormationSlot, Observation, RobotState
from formation_mj.control.controllers import get_controller
from formation_mj.control.geometry import l_psi, wrap
from formation_mj.control.lpsi_dynamics import (
    input_matrix,
    input_matrix_inverse,
    leader_matrix,
    lpsi_state,
    second_order_terms,
)
from formation_mj.sim.nominal import NominalPlant

DT = 1e-3
D = 0.05  # seed 002: look-ahead = robot radius r
BOX = np.array([0.5 * np.pi, 15.0])  # seed 002's input limits |a|, |beta|
V1, W1 = 0.5, 1.0
TASK1_POSES = np.array([[0.5, 0.0, np.pi / 2], [0.8, -0.4, 0.0], [1.0, 0.5, np.pi]])
TASK1_SLOTS = (FormationSlot("leader", 0.13, np.pi / 2), FormationSlot("leader", 0.26, np.pi / 2))

LAWS = {
    "sole_smc": ("sole_smc", {}),
    "ndob_paper": ("ndob_smc", {"surface": "paper"}),
    "ndob_corrected": ("ndob_smc", {"surface": "corrected"}),
    "defoort_literal": ("defoort_2smc", {"variant": "literal"}),
    "defoort_fallback": ("defoort_2smc", {"variant": "fallback"}),
}


class CircleLeader(Controller):
    """The task-1 leader: the nominal plant holds velocity commands exactly, so u_i = 0 throughout."""

    name = "test_circle_leader"
    role = "leader"

    def step(self, obs: Observation) -> Command:
        return Command("velocity", np.array([V1, W1]))


class Harness(Controller):
    """Test-side wrapper around a follower law: input clipping, a launch velocity, an input disturbance.

    launch: (v, w) set kinematically during the first control step (the nominal plant takes
        velocity commands as velocities), the law starts one step later from that motion.
    box: clip the law's command to |a| <= box[0], |beta| <= box[1] and tell the law (`applied`).
    disturbance: constant (a, beta) added to what the plant receives, unknown to the law.
    """

    name = "test_harness"

    def __init__(
        self,
        law: Controller,
        *,
        box: np.ndarray | None = None,
        launch: Sequence[float] | None = None,
        disturbance: Sequence[float] | None = None,
    ):
        super().__init__(law.params, control_period=law.control_period)
        self.law, self.box, self.launch = law, box, launch
        self.disturbance = np.zeros(2) if disturbance is None else np.asarray(disturbance, float)
        self.commands: list[np.ndarray] = []  # what the law saw applied
        self.diags: list[dict[str, float]] = []
        self._started = launch is None

    def reset(self, obs: Observation) -> None:
        if self._started:
            self.law.reset(obs)

    def step(self, obs: Observation) -> Command:
        if not self._started:
            return Command("velocity", np.asarray(self.launch, float))
        if not self.commands and self.launch is not None:
            self.law.reset(obs)
        u = self.law.step(obs).values
        if self.box is not None:
            u = np.clip(u, -self.box, self.box)
        self.law.applied(Command("acceleration", u))
        self.commands.append(u)
        self.diags.append(self.law.diagnostics())
        return Command("acceleration", u + self.disturbance)

    def applied(self, command: Command) -> None:
        self._started = True


def make_law(key: str, **extra: object) -> Controller:
    name, gains = LAWS[key]
    return get_controller(name)(make_diffdrive("f", d=D), {**gains, **extra}, control_period=DT)


def slot_errors(out: dict, j: int, slot: FormationSlot) -> np.ndarray:
    """(n, 2) formation errors (l - l_d, wrap(psi - psi_d)) of robot j against robot 0."""
    lp = np.array([l_psi(p[0], p[j], D)[:2] for p in out["pose"]])
    return np.stack([lp[:, 0] - slot.l_d, wrap(lp[:, 1] - slot.psi_d)], axis=1)


def run_task1(followers: Sequence[Controller], duration: float) -> dict:
    laws = [CircleLeader(make_diffdrive("leader", d=D), control_period=DT), *followers]
    return run_nominal(laws, TASK1_POSES, lambda t, s: [None, *TASK1_SLOTS], duration)


def steady_slot(leader_pose: np.ndarray, slot: FormationSlot, d: float) -> tuple[np.ndarray, float, float]:
    """Follower pose and (v, w) that hold `slot` rigidly while the leader circles at (V1, W1).

    Every point of the formation turns about the circle centre c at W1. The follower's axle
    point p must move along its heading, so (P - c) . e(theta) = d with P = p + d e(theta).
    """
    x, y, th = leader_pose
    centre = np.array([x, y]) + V1 / W1 * np.array([-np.sin(th), np.cos(th)])
    r = np.array([x, y]) + slot.l_d * np.array([np.cos(th + slot.psi_d), np.sin(th + slot.psi_d)]) - centre
    theta = np.arctan2(r[1], r[0]) + np.arccos(d / np.hypot(*r))
    heading = np.array([np.cos(theta), np.sin(theta)])
    p = centre + r - d * heading
    rel = p - centre
    v = W1 * float(heading @ np.array([-rel[1], rel[0]]))
    return np.array([*p, theta]), v, W1


def at_rest(pose: np.ndarray) -> RobotState:
    return RobotState(float(pose[0]), float(pose[1]), float(pose[2]))


def lumped_term(out: dict, j: int, extra_input: np.ndarray | None = None) -> np.ndarray:
    """(n, 2) true d = l-psi_ddot - G u_j of robot j: F + L u_i (+ G extra_input), u_i = 0 here."""
    rows = []
    for pose, vel in zip(out["pose"], out["vel"], strict=True):
        lead = RobotState(*pose[0], u=vel[0, 0], omega=vel[0, 2])
        own = RobotState(*pose[j], u=vel[j, 0], omega=vel[j, 2])
        G, _, F = second_order_terms(lead, own, D)
        rows.append(F if extra_input is None else F + G @ extra_input)
    return np.array(rows)


# --- the second-order l-psi model (lpsi_dynamics) -------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_second_order_terms_match_finite_differences(seed: int) -> None:
    """G u_j + L u_i + F equals the second time derivative of (l, psi) along two accelerating unicycles."""
    rng = np.random.default_rng(seed)
    poses = np.array([[0.0, 0.0, rng.uniform(-np.pi, np.pi)], [*rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi)]])
    poses[1, :2] += 0.4 * np.sign(poses[1, :2])  # keep l away from 0, where G's rows scale with 1/l
    vel = rng.uniform(-0.5, 0.5, (2, 2))
    acc = rng.uniform(-1.0, 1.0, (2, 2))
    params = [make_diffdrive("i", d=D), make_diffdrive("j", d=D)]
    plant = NominalPlant(params, poses, timestep=1e-5)
    plant.x[:, 3], plant.x[:, 5] = vel[:, 0], vel[:, 1]
    cmds = [Command("acceleration", acc[0]), Command("acceleration", acc[1])]
    h, samples = 2e-3, []
    for k in range(3):
        i, j = plant.states()
        st = lpsi_state(i, j, D)
        samples.append((st.l, st.psi, i, j))
        if k < 2:
            plant.advance(cmds, h)
    (l0, p0, _, _), (l1, p1, lead, own), (l2, p2, _, _) = samples
    numeric = np.array([(l2 - 2 * l1 + l0) / h**2, (wrap(p2 - p1) - wrap(p1 - p0)) / h**2])
    G, L, F = second_order_terms(lead, own, D)
    model = G @ acc[1] + L @ acc[0] + F
    np.testing.assert_allclose(model, numeric, rtol=1e-4, atol=1e-4)


def test_input_matrix_inverse_and_determinant() -> None:
    """G^-1 in closed form inverts G, and det G = d / l (G is never singular for d, l > 0)."""
    for l, gamma in [(0.13, 0.3), (0.26, 2.0), (1.0, -2.5)]:
        st = lpsi_state(RobotState(0.0, 0.0, 0.0), RobotState(l - D, 0.0, 0.0), D)._replace(gamma=gamma)
        G = input_matrix(st, D)
        np.testing.assert_allclose(input_matrix_inverse(st, D) @ G, np.eye(2), atol=1e-12)
        assert np.linalg.det(G) == pytest.approx(D / l)
        assert leader_matrix(st)[1, 1] == -1.0  # the leader's yaw acceleration turns psi back one for one


# --- sign conventions -----------------------------------------------------------------------------

DISPLACEMENTS = {"left": (0.0, 1.0), "right": (0.0, -1.0), "ahead": (1.0, 0.0), "behind": (-1.0, 0.0)}


@pytest.mark.parametrize("robot", ["diffdrive", "omni"])
@pytest.mark.parametrize("direction", list(DISPLACEMENTS))
@pytest.mark.parametrize("key", list(LAWS))
def test_first_command_pushes_error_back(key: str, direction: str, robot: str) -> None:
    """At rest (F = 0, u_i = 0) the first command's predicted (l_ddot, psi_ddot) = G u opposes e, channel by channel."""
    name, gains = LAWS[key]
    params = make_diffdrive("f", d=D) if robot == "diffdrive" else make_omni("f")
    d = params.lookahead
    leader = RobotState(0.0, 0.0, 0.0)
    for psi_d in (np.pi / 2, np.pi):
        slot = FormationSlot("leader", 0.3, psi_d)
        look = 0.3 * np.array([np.cos(psi_d), np.sin(psi_d)]) + 0.05 * np.array(DISPLACEMENTS[direction])
        for theta in (0.0, np.pi / 2, np.pi, -np.pi / 4):
            own = at_rest(np.array([*(look - d * np.array([np.cos(theta), np.sin(theta)])), theta]))
            obs = Observation(0.0, own, slot, leader=leader)
            law = get_controller(name)(params, gains, control_period=DT)
            law.reset(obs)
            u = law.step(obs).values
            st = lpsi_state(leader, own, d)
            e = np.array([st.l - slot.l_d, wrap(st.psi - slot.psi_d)])
            e_ddot = input_matrix(st, d) @ u
            moved = np.abs(e) > 1e-9
            assert moved.any()
            assert np.all(e_ddot[moved] * e[moved] < 0.0), (psi_d, theta, e, e_ddot)


# --- closed loops on the nominal plant --------------------------------------------------------------


def report(request: pytest.FixtureRequest, name: str, value: object) -> None:
    """Record a measured number (printed with -s or -rP; in the node's user_properties for reports)."""
    request.node.user_properties.append((name, value))
    print(f"{request.node.name}: {name} = {value}")


def settled_since(t: np.ndarray, err: np.ndarray, tol: np.ndarray) -> float:
    """First time after which |err| stays below tol in every channel (inf if it never does)."""
    bad = np.flatnonzero(np.any(np.abs(err) >= tol, axis=1))
    if len(bad) == 0:
        return float(t[0])
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < len(t) else np.inf


@pytest.mark.slow
@pytest.mark.parametrize("key", list(LAWS))
def test_task1_reaches_formation(key: str, request: pytest.FixtureRequest) -> None:
    """Theorem check, task 1 unsaturated at 1 ms: |l - l_d| < 1 mm and |psi - psi_d| < 1 mrad from 15 s on."""
    followers = [make_law(key), make_law(key)]
    out = run_task1(followers, 20.0)
    for j, slot in enumerate(TASK1_SLOTS, start=1):
        e = slot_errors(out, j, slot)
        t_in = settled_since(out["t"], e, np.array([1e-3, 1e-3]))
        report(request, f"f{j + 1}_settled_s", t_in)
        assert t_in <= 15.0, (key, j, t_in, np.abs(e[-1]))


def test_ndob_smc_reduces_to_smc_in_steady_formation() -> None:
    """C002-6: in a steady formation (leader at constant v, w, so L u_i + F = -G u_j = 0) d stays 0,
    d_hat(0) = 0 keeps d_hat ~ 0, and ndob_smc gives the sole SMC's commands at the same kappa."""
    slot = TASK1_SLOTS[0]
    pose, v, w = steady_slot(TASK1_POSES[0], slot, D)
    runs = {}
    for key, extra in (("ndob_paper", {}), ("sole_smc", {"kappa": 2.0})):
        h = Harness(make_law(key, **extra), launch=(v, w))
        laws = [CircleLeader(make_diffdrive("leader", d=D), control_period=DT), h]
        out = run_nominal(laws, np.array([TASK1_POSES[0], pose]), lambda t, s: [None, slot], 2.0)
        runs[key] = (h, slot_errors(out, 1, slot))
    ndob, sole = runs["ndob_paper"][0], runs["sole_smc"][0]
    d_hat = np.array([[q["dhat1"], q["dhat2"]] for q in ndob.diags])
    assert np.abs(d_hat).max() < 1e-4
    for _, e in runs.values():
        assert np.abs(e).max() < 1e-4  # the formation is held to the sampled-sgn chattering floor
    differ = np.abs(np.array(ndob.commands) - np.array(sole.commands)).max(axis=1) > 1e-3
    assert differ.mean() < 0.05  # the same law, up to rare sgn flips where |s| < |d_hat|


@pytest.mark.parametrize("surface", ["corrected", pytest.param("paper", marks=pytest.mark.slow)])
def test_ndob_smc_estimates_constant_input_disturbance(surface: str) -> None:
    """A constant (a, beta) disturbance on the follower's input: d_hat -> d = G delta (+ F), and the error
    settles at 0 with the corrected surface, at -J^-1 d with the paper's (s = 0 gives J e = -d_hat)."""
    slot, delta = TASK1_SLOTS[0], np.array([0.1, 1.0])
    pose, v, w = steady_slot(TASK1_POSES[0], slot, D)
    duration = 8.0 if surface == "corrected" else 16.0
    h = Harness(make_law(f"ndob_{surface}"), launch=(v, w), disturbance=delta)
    laws = [CircleLeader(make_diffdrive("leader", d=D), control_period=DT), h]
    out = run_nominal(laws, np.array([TASK1_POSES[0], pose]), lambda t, s: [None, slot], duration)
    d_true = lumped_term(out, 1, delta)[1:]
    d_hat = np.array([[q["dhat1"], q["dhat2"]] for q in h.diags])
    e = slot_errors(out, 1, slot)[1:]
    last = slice(-1000, None)  # the last second, averaging the sgn chattering of d through F
    d_end, e_end = d_true[last].mean(axis=0), e[last].mean(axis=0)
    assert np.linalg.norm(d_hat[last].mean(axis=0) - d_end) < 0.02 * np.linalg.norm(d_end)
    if surface == "corrected":
        assert np.linalg.norm(d_hat[-1] - d_true[-1]) < 0.01 * np.linalg.norm(d_true[-1])
        assert np.all(np.abs(e_end) < 1e-3)
    else:
        offset = -d_end / 2.0  # J = diag(2, 2)
        assert abs(offset[1]) > 0.3  # a large, visible bearing offset
        np.testing.assert_allclose(e_end, offset, rtol=0.05)


@pytest.mark.slow
def test_defoort_variants_under_input_limits(request: pytest.FixtureRequest) -> None:
    """Under |a| <= 0.5 pi, |beta| <= 15 the fallback still reaches the formation; the literal twisting on e
    (docs/models.md §4.4 predicts it fails) is recorded and must at least stay bounded."""
    for key in ("defoort_literal", "defoort_fallback"):
        followers = [Harness(make_law(key), box=BOX), Harness(make_law(key), box=BOX)]
        out = run_task1(followers, 20.0)
        for j, slot in enumerate(TASK1_SLOTS, start=1):
            e = slot_errors(out, j, slot)
            late = np.abs(e[out["t"] >= 15.0]).max(axis=0)
            report(request, f"{key}_f{j + 1}_late_max_err", late.tolist())
            assert np.all(np.isfinite(e)) and np.abs(e[:, 0]).max() < 2.0
            if key == "defoort_fallback":
                assert np.all(late < 1e-3), (j, late)


def test_defoort_reports_its_variant() -> None:
    """The default variant is the fallback (docs/seed002.md §5); the `variant` signal says which ran."""
    cls = get_controller("defoort_2smc")
    assert cls.defaults["variant"] == "fallback" and "fallback" in cls.description
    obs = Observation(0.0, at_rest(TASK1_POSES[1]), TASK1_SLOTS[0], leader=at_rest(TASK1_POSES[0]))
    for variant, flag in (("literal", 0.0), ("fallback", 1.0)):
        law = cls(make_diffdrive("f", d=D), {"variant": variant}, control_period=DT)
        law.reset(obs)
        law.step(obs)
        assert law.diagnostics()["variant"] == flag


def input_statistics(u: np.ndarray, duration: float) -> dict[str, np.ndarray]:
    """Per channel: total variation per second, sign changes per second, fraction of time at the limit."""
    return {
        "tv_per_s": np.abs(np.diff(u, axis=0)).sum(axis=0) / duration,
        "sign_changes_per_s": (np.diff(np.sign(u), axis=0) != 0).sum(axis=0) / duration,
        "saturated": (np.abs(u) >= BOX * (1 - 1e-12)).mean(axis=0),
    }


@pytest.mark.slow
def test_c002_2_input_chattering_under_limits(request: pytest.FixtureRequest) -> None:
    """C002-2 is reported, not asserted: TV/s of (a, beta) for ndob_smc vs sole_smc under the paper's limits.

    Asserted: the clipped commands stay in the box, and the NDOB, fed the *applied* input, sees
    d = F + L u_i (u_i = 0) so its error obeys e_d_dot = d_dot - H e_d whatever the clipping: after
    the transient it stays below C002-4's 0.3. (Fed the unclipped command instead, the observer
    integrates the clipped-off part as disturbance and winds up: |e_d| ~ 1e10 in 10 s.)
    """
    duration = 20.0
    for key in ("ndob_paper", "sole_smc"):
        followers = [Harness(make_law(key), box=BOX), Harness(make_law(key), box=BOX)]
        out = run_task1(followers, duration)
        for j, h in enumerate(followers, start=1):
            u = np.array(h.commands)
            assert np.all(np.abs(u) <= BOX)
            for stat, value in input_statistics(u, duration).items():
                report(request, f"{key}_f{j + 1}_{stat}", np.round(value, 3).tolist())
            if key == "ndob_paper":
                d_hat = np.array([[q["dhat1"], q["dhat2"]] for q in h.diags])
                e_d = lumped_term(out, j) - d_hat
                late = np.abs(e_d[out["t"] >= 5.0]).max(axis=0)
                report(request, f"{key}_f{j + 1}_max_ed_after_5s", late.tolist())
                assert np.all(late < 0.3)
