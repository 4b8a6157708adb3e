"""Seed 000's followers (rbf_dsmc_omni, apf, consensus) on the nominal plant.

The leader is the exact seed-000 sine reference p_w(t) = (0.3 t, 0.5 sin(2 pi 0.3 t / 4)) (an
omni leader that tracks it perfectly: heading on the tangent, w = 0), or a straight line where a
test checks a theorem's rate. Followers are seed-000 omni robots (make_omni: 20 kg, D = 0.2 m,
l_c = 0.2 m) unless a test says otherwise. Sliding-mode runs use a 2 ms control period (docs/models.md's
1 ms halves the chattering but doubles the run time; neither changes the assertions).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np
import pytest
from helpers import make_diffdrive, make_omni
from test_obstacles import line_reference, sine_reference

from formation_mj.control.base import Command, FormationSlot, Observation, Obstacle, ReferenceSample, RobotState
from formation_mj.control.controllers import all_controllers, get_controller
from formation_mj.control.geometry import rot, slot_position
from formation_mj.control.laws.apf import point_velocity_commands, slot_states
from formation_mj.control.obstacles import collision_radius
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE
from formation_mj.params import RobotParams
from formation_mj.sim.nominal import NominalPlant, wrench_to_acceleration

WEDGE = {"f1": FormationSlot("leader", 1.0, 3 * np.pi / 4), "f2": FormationSlot("leader", 1.0, -3 * np.pi / 4)}
K_W = 20.0  # lateral-hold gain of the omni drive layer (docs/models.md §7.2)


@dataclass(frozen=True)
class _CachedParams(RobotParams):
    """RobotParams whose effective mass and inertia are computed once: the nominal plant asks for
    them four times per robot per step, and each np.cross costs about 0.1 ms."""

    @cached_property
    def mass_effective(self) -> float:
        return super().mass_effective

    @cached_property
    def inertia_effective(self) -> float:
        return super().inertia_effective


def cached(params: RobotParams) -> RobotParams:
    return _CachedParams(**{f.name: getattr(params, f.name) for f in fields(params)})


def omni(name: str) -> RobotParams:
    return cached(make_omni(name))


def leader_on(reference: Callable[[float], ReferenceSample]) -> Callable[[float], RobotState]:
    def state(t: float) -> RobotState:
        r = reference(t)
        return RobotState(r.p[0], r.p[1], r.theta, u=r.v, omega=r.omega, a=r.dv, alpha=r.domega, stamp=t)

    return state


def with_lateral_hold(params: RobotParams, state: RobotState, cmd: Command) -> Command:
    """What the omni drive layer does with a unicycle wrench: F_w = m_e (omega u - k_w w) (docs/models.md §7.2)."""
    if params.robot_type == "omni" and cmd.kind == "wrench" and len(cmd.values) == 2:
        f_w = params.mass_effective * (state.omega * state.u - K_W * state.w)
        return Command("wrench", np.array([cmd.values[0], f_w, cmd.values[1]]))
    return cmd


def pose_at_slot(leader: RobotState, slot: FormationSlot, d: float, error: np.ndarray | None = None) -> np.ndarray:
    """A follower pose on the leader's heading whose look-ahead point sits `error` (world) off its slot."""
    p = slot_position(np.array([leader.x, leader.y, leader.theta]), slot.l_d, slot.psi_d)
    if error is not None:
        p = p + error
    return np.array([p[0] - d * np.cos(leader.theta), p[1] - d * np.sin(leader.theta), leader.theta])


def run_followers(
    laws: Sequence, poses: np.ndarray, slots: Sequence[FormationSlot], duration: float, dt: float,
    leader: Callable[[float], RobotState], *, obstacles: tuple[Obstacle, ...] = (),
    disturbance: Callable[[float, Command], Command] | None = None, velocities: np.ndarray | None = None,
) -> dict:
    """Followers on the nominal plant behind a prescribed leader; every follower sees the others.

    `velocities` (n, 3) are initial body velocities (u, w, omega); the plant starts at rest otherwise.
    """
    plant = NominalPlant([law.params for law in laws], poses, timestep=dt)
    if velocities is not None:
        plant.x[:, 3:6] = velocities
    names = [law.params.name for law in laws]
    slot_of = dict(zip(names, slots, strict=True))
    prev, out = None, {"t": [], "lead": [], "pose": [], "diag": []}
    for k in range(round(duration / dt) + 1):
        t = k * dt
        states = plant.states()
        if prev is not None:
            states = [RobotState(s.x, s.y, s.theta, s.u, s.w, s.omega, (s.u - q.u) / dt, (s.omega - q.omega) / dt,
                                 stamp=t) for s, q in zip(states, prev, strict=True)]
        prev = states
        lead = leader(t)
        by_name = dict(zip(names, states, strict=True))
        obs = [
            Observation(t, s, slot_of[n], leader=lead, neighbours={m: x for m, x in by_name.items() if m != n},
                        neighbour_slots={m: x for m, x in slot_of.items() if m != n}, obstacles=obstacles)
            for n, s in by_name.items()
        ]
        if k == 0:
            for law, o in zip(laws, obs, strict=True):
                law.reset(o)
        cmds = [with_lateral_hold(law.params, s, law.step(o)) for law, s, o in zip(laws, states, obs, strict=True)]
        if disturbance is not None:
            cmds = [disturbance(t, c) for c in cmds]
        out["t"].append(t)
        out["lead"].append([lead.x, lead.y, lead.theta])
        out["pose"].append([[s.x, s.y, s.theta] for s in states])
        out["diag"].append([law.diagnostics() for law in laws])
        plant.advance(cmds, dt)
    out = {k: np.array(v) if k != "diag" else v for k, v in out.items()}
    return out


def slot_errors(run: dict, laws: Sequence, slots: Sequence[FormationSlot]) -> np.ndarray:
    """(n_steps, n_followers) world-frame look-ahead-point errors P_k - slot_k."""
    lead = run["lead"]
    errs = []
    for i, (law, slot) in enumerate(zip(laws, slots, strict=True)):
        x, y, th = run["pose"][:, i].T
        d = law.params.lookahead
        big_p = np.stack([x + d * np.cos(th), y + d * np.sin(th)], axis=1)
        ang = lead[:, 2] + slot.psi_d
        s = lead[:, :2] + slot.l_d * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        errs.append(big_p - s)
    return np.stack(errs, axis=1)


def test_laws_are_registered_with_their_roles():
    laws = all_controllers()
    assert laws["omni_planner"].role == "leader" and laws["omni_planner"].kinds == (OMNIDIRECTIONAL,)
    for name in ("rbf_dsmc_omni", "apf", "consensus"):
        assert laws[name].role == "follower"
        assert set(laws[name].kinds) == {OMNIDIRECTIONAL, UNICYCLE}
    assert set(laws["rbf_dsmc_omni"].signals) >= {"U1", "U2", "sigma1", "sigma2", "weight_norm"}


def test_consensus_listens_to_followers_of_the_same_leader_by_default():
    law = get_controller("consensus")(make_omni("f1"), control_period=0.01)
    slots = {"f2": FormationSlot("leader", 1.0, 2.0), "f3": FormationSlot("f2", 1.0, 3.0),
             "f4": FormationSlot("leader", 2.0, 3.1), "f1": WEDGE["f1"]}
    obs = Observation(0.0, RobotState(0.0, 0.0, 0.0), WEDGE["f1"], leader=RobotState(1.0, 0.0, 0.0),
                      neighbour_slots=slots)
    assert law.listens_to(obs) == ["f2", "f4"]
    chosen = get_controller("consensus")(make_omni("f1"), {"neighbours": ["f3", "f1"]}, control_period=0.01)
    assert chosen.listens_to(obs) == ["f3"]


FOLLOWERS = [("rbf_dsmc_omni", {"variant": "A"}), ("rbf_dsmc_omni", {"variant": "B"}), ("apf", {}), ("consensus", {})]
DISPLACEMENTS = {"ahead": (1.0, 0.0), "behind": (-1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}


@pytest.mark.parametrize(("law_name", "gains"), FOLLOWERS, ids=["rbf_A", "rbf_B", "apf", "consensus"])
@pytest.mark.parametrize("robot", ["omni", "diffdrive"])
@pytest.mark.parametrize("where", list(DISPLACEMENTS))
def test_first_command_moves_follower_back(law_name, gains, robot, where):
    params = make_omni("f1") if robot == "omni" else make_diffdrive("f1", d=0.05)
    lead = RobotState(0.5, -0.3, 0.3, u=0.3)
    slot = WEDGE["f1"]
    offset = 0.1 * rot(lead.theta) @ np.array(DISPLACEMENTS[where])  # leader-frame direction
    x, y, th = pose_at_slot(lead, slot, params.lookahead, offset)
    own = RobotState(x, y, th, u=0.3)  # moving with its slot, so only the command can close the gap
    law = get_controller(law_name)(params, gains, control_period=1e-3)
    obs = Observation(0.0, own, slot, leader=lead)
    law.reset(obs)
    cmd = law.step(obs)
    e, e_perp = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    d = params.lookahead
    if cmd.kind == "velocity":
        v = cmd.values
        body = (v[0], v[1], v[2]) if len(v) == 3 else (v[0], 0.0, v[1])
        # P velocity relative to the slot, which moves with the leader at 0.3 m/s.
        rate = rot(th) @ np.array(body[:2]) + d * body[2] * e_perp - 0.3 * np.array([np.cos(0.3), np.sin(0.3)])
    else:
        assert cmd.kind == "wrench"
        du, dw, dom = wrench_to_acceleration(params, with_lateral_hold(params, own, cmd).values if robot == "omni"
                                             else np.array([cmd.values[0], 0.0, cmd.values[1]]), own.u, 0.0, 0.0)
        rate = du * e + dw * e_perp + d * dom * e_perp  # P acceleration (the slot's is zero)
    cos = rate @ offset / (np.linalg.norm(rate) * np.linalg.norm(offset))
    # Within 60 deg of straight back: sgn(U) of a channel whose error is zero up to round-off
    # may fire at full sigma, which tilts the sliding-mode laws' first push by up to 45 deg.
    assert cos < -0.5, f"{law_name} {where}: P moves along {rate}, displaced by {offset}"


@pytest.mark.parametrize(
    ("law_name", "gains", "robot", "dt"),
    [
        pytest.param("rbf_dsmc_omni", {"variant": "A"}, "omni", 2e-3, id="rbf_A_omni"),
        pytest.param("rbf_dsmc_omni", {"variant": "B"}, "omni", 2e-3, id="rbf_B_omni", marks=pytest.mark.slow),
        pytest.param("rbf_dsmc_omni", {"variant": "A"}, "diffdrive", 2e-3, id="rbf_A_diffdrive",
                     marks=pytest.mark.slow),
        pytest.param("consensus", {}, "omni", 5e-3, id="consensus"),
        pytest.param("apf", {}, "omni", 5e-3, id="apf"),
    ],
)
def test_formation_error_converges_on_sine(law_name, gains, robot, dt):
    # d = 0.1 m (seed 001's d1) on the diffdrive: with 0.05 m the yaw channel starts at U2 = 2.2 rad/s,
    # outside the RBF nodes (|a| <= 1), and sigma2 stays near 0 for 5 s (docs/seed000.md §2.3).
    make = omni if robot == "omni" else (lambda n: cached(make_diffdrive(n, d=0.1)))
    leader = leader_on(sine_reference)
    names = ("f1", "f2") if law_name != "rbf_dsmc_omni" else ("f1",)
    laws = [get_controller(law_name)(make(n), gains, control_period=dt) for n in names]
    slots = [WEDGE[n] for n in names]
    starts = [np.array([0.08, -0.08]), np.array([-0.1, -0.06])]
    poses = np.array([pose_at_slot(leader(0.0), s, law.params.lookahead, e0)
                      for law, s, e0 in zip(laws, slots, starts, strict=False)])
    run = run_followers(laws, poses, slots, 7.0, dt, leader)
    err = np.linalg.norm(slot_errors(run, laws, slots), axis=2)
    assert err[0].min() >= 0.1
    # K_e = 1 s^-1 (rbf) and lambda_min(L + B) k_c = 1 s^-1 (consensus, apf): 0.11 m e^-6 = 0.3 mm.
    assert err[run["t"] > 6.0].max() < 1e-3


def laplacian_plus_pinning(laws: Sequence) -> np.ndarray:
    """L + B of the graph the laws' gains describe (a_kj = 1 where k listens to j)."""
    names = [law.params.name for law in laws]
    m = np.zeros((len(laws), len(laws)))
    for k, law in enumerate(laws):
        for j in law.gains["neighbours"]:
            m[k, names.index(j)] -= 1.0
            m[k, k] += 1.0
        m[k, k] += law.gains["pinned"]
    return m


@pytest.mark.parametrize(
    "graph",
    [
        {"f1": (["f2"], 1.0), "f2": (["f1", "f3"], 0.0), "f3": (["f2"], 0.0)},  # path, pinned at one end
        {"f1": (["f2"], 1.0), "f2": (["f1"], 0.0)},  # pair, one pinned
    ],
    ids=["path3", "pair"],
)
def test_consensus_rate_is_smallest_eigenvalue_of_laplacian_plus_pinning(graph):
    # Theorem (straight-line leader, kinematic plant): d eps/dt = -k_c ((L + B) (x) I2) eps, so
    # |eps| decays at k_c lambda_min(L + B) once the faster modes have died out.
    dt, k_c = 0.01, 1.0
    slots = {"f1": WEDGE["f1"], "f2": WEDGE["f2"], "f3": FormationSlot("leader", 2.0, np.pi)}
    laws = [get_controller("consensus")(omni(n), {"neighbours": nb, "pinned": b, "k_c": k_c}, control_period=dt)
            for n, (nb, b) in graph.items()]
    leader = leader_on(line_reference)
    rng = np.random.default_rng(0)
    poses = np.array([pose_at_slot(leader(0.0), slots[n], 0.2, rng.uniform(-0.2, 0.2, 2)) for n in graph])
    run = run_followers(laws, poses, [slots[n] for n in graph], 15.0, dt, leader)
    norm = np.linalg.norm(slot_errors(run, laws, [slots[n] for n in graph]).reshape(len(run["t"]), -1), axis=1)
    lam = np.linalg.eigvals(laplacian_plus_pinning(laws))
    fast = np.sort(lam.real)[1]
    window = run["t"] > 6.0 / fast + 1.0  # the faster modes have decayed by more than e^-6
    rate = -np.polyfit(run["t"][window], np.log(norm[window]), 1)[0]
    expected = k_c * lam.real.min()
    # The zero-order hold adds dt lambda / 2 (0.1-0.2 % here); 2 % is well inside the 10 % asked for.
    assert rate == pytest.approx(expected, rel=0.02)


def test_rbf_gain_grows_past_an_injected_disturbance():
    # A constant disturbance of 1 m/s^2 (1 rad/s^2) in both channels from t = 2 s: the sliding
    # condition needs sigma_i > 1, so the RBF gain must climb above it, and U then returns to 0.
    dt, t_on, size = 2e-3, 2.0, 1.0
    params = omni("f1")
    law = get_controller("rbf_dsmc_omni")(params, control_period=dt)
    leader = leader_on(sine_reference)

    def disturbance(t: float, cmd: Command) -> Command:
        if t < t_on:
            return cmd
        push = size * np.array([params.mass_effective, 0.0, params.inertia_effective])
        return Command(cmd.kind, cmd.values + push)

    # Start on the slot and moving with it, so sigma is at rest before the disturbance.
    pose = pose_at_slot(leader(0.0), WEDGE["f1"], 0.2)
    lead, slot = leader(0.0), WEDGE["f1"]
    _, slot_velocity = slot_states(np.array([[lead.x, lead.y, lead.theta, lead.u, lead.w, lead.omega, 0.0, 0.0]]),
                                   np.array([[slot.l_d, slot.psi_d, slot.dl_d, slot.dpsi_d]]))
    own = np.array([[*pose, 0.0, 0.0, 0.0, 0.0, 0.0]])
    start = point_velocity_commands(np.array([params.lookahead]), params.holonomic, own, slot_velocity, np.zeros(1))[0]
    run = run_followers([law], np.array([pose]), [WEDGE["f1"]], 6.0, dt, leader, disturbance=disturbance,
                        velocities=np.array([[start[0], 0.0, start[1]]]))
    t = run["t"]
    sigma = np.array([[d[0]["sigma1"], d[0]["sigma2"]] for d in run["diag"]])
    err = np.linalg.norm(slot_errors(run, [law], [WEDGE["f1"]])[:, 0], axis=1)
    before = sigma[t < t_on].max(axis=0)
    assert np.all(before < size)
    assert np.all(sigma[-1] > size)
    peak = err[t > t_on].max()
    assert peak > 10 * err[t < t_on].max()
    assert err[-1] < 0.2 * peak


@pytest.mark.slow
def test_rbf_weights_stay_bounded_over_60_s():
    # Once sliding, a sampled sgn keeps |U_i| within one step's change, sigma_i dt, so the weights
    # can only creep at varsigma |U_i| <= varsigma sigma_i dt per second: bounded growth, well
    # inside the projection bound, with the formation error held below 1 mm.
    dt = 2e-3
    law = get_controller("rbf_dsmc_omni")(omni("f1"), control_period=dt)
    leader = leader_on(sine_reference)
    pose = pose_at_slot(leader(0.0), WEDGE["f1"], 0.2, np.array([0.1, -0.1]))
    run = run_followers([law], np.array([pose]), [WEDGE["f1"]], 60.0, dt, leader)
    t = run["t"]
    surface = np.array([[d[0]["U1"], d[0]["U2"]] for d in run["diag"]])
    sigma = np.array([[d[0]["sigma1"], d[0]["sigma2"]] for d in run["diag"]])
    late = t > 30.0
    assert np.all(np.abs(surface[late]).max(axis=0) < 1.2 * sigma.max(axis=0) * dt)
    norm = np.array([d[0]["weight_norm"] for d in run["diag"]])
    creep = norm[-1] - norm[late][0]
    # Each weight gains at most varsigma * 1.2 sigma_max dt per second (B <= 1); the norm sqrt(n) times that.
    bound = law.gains["rate"] * 1.2 * float(sigma.max()) * dt * 30.0 * np.sqrt(law.rbf_weights.size)
    assert 0.0 <= creep < bound
    assert np.all(np.isfinite(law.rbf_weights)) and law.rbf_weights.max() < law.gains["weight_bound"]
    err = np.linalg.norm(slot_errors(run, [law], [WEDGE["f1"]])[:, 0], axis=1)
    assert err[late].max() < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["A", "B"])
def test_follower_goes_round_obstacle_on_its_slot_path(variant):
    # The leader passes 0.8 m beside a post; the follower's slot runs over it (0.1 m off centre so
    # the approach is not the symmetric saddle). Its centre must stay outside r_c and rejoin.
    dt = 2e-3
    params = omni("f1")
    law = get_controller("rbf_dsmc_omni")(params, {"variant": variant}, control_period=dt)
    slot = WEDGE["f1"]
    leader = leader_on(line_reference)
    post = Obstacle("post", "disc", np.array([2.0, slot.offset[1] + 0.1]), radius=0.1)
    run = run_followers([law], np.array([pose_at_slot(leader(0.0), slot, 0.2)]), [slot], 20.0, dt, leader,
                        obstacles=(post,))
    gap = np.linalg.norm(run["pose"][:, 0, :2] - post.center, axis=1)
    assert any(d[0]["in_band"] for d in run["diag"])
    assert gap.min() > collision_radius(post, params, law.gains)
    assert np.linalg.norm(slot_errors(run, [law], [slot])[-1, 0]) < 1e-3
