"""Seed 003 (Shojaei 2017) reconstruction: output map, RBFNN, observers, both laws and the chain.

Closed loops run on `NominalPlant` with Fukao-sized robots (docs/models.md §5.1, docs/seed003.md)
behind an exact unicycle virtual leader v_d = 0.5 m/s, ω_d = 0.05 rad/s, at the paper's 20 ms. The
laws drive each robot's look-ahead point P = p + d e(θ) onto its l-ψ slot p_L + l_d e(θ_L + ψ_d)
(docs/seed003.md §2), so every error below is P - slot, the loop's recorded position error.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import make_diffdrive

from formation_mj.control.base import Command, FormationSlot, Observation, RobotState
from formation_mj.control.chain import chain_reference_point
from formation_mj.control.controllers import get_controller
from formation_mj.control.geometry import rot, slot_position
from formation_mj.control.laws.hgo_nn_backstepping import HGONNBackstepping
from formation_mj.control.laws.shojaei_nn_of import ShojaeiNNOF, slot_reference
from formation_mj.control.nn import RBFNetwork, grid_centres, update_box
from formation_mj.control.observers import HighGainObserver, SaturatedVelocityObserver
from formation_mj.control.output import (
    CarLikeOutput,
    DiffDriveOutput,
    OmniOutput,
    UnicycleDynamics,
    reference_point,
)
from formation_mj.kinds import CAR_LIKE, UNICYCLE
from formation_mj.params import MotorParams, RobotParams
from formation_mj.scenario.profiles import build_reference
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.states import leader_state_from_reference

L = 0.5  # the paper's look-ahead L_i (docs/models.md §5.5), the Fukao robot's d
DT = 0.02
V_D, W_D = 0.5, 0.05
# Note §5.5's V, ρ = (0, 2, 2, 4, 4), φ = (0, ±π/6, ±π/6) in the follower frame, as l-ψ slots:
# l_d = ρ, ψ_d = φ + π (docs/seed003.md §2): a V behind the virtual leader.
V_LD = (0.0, 2.0, 2.0, 4.0, 4.0)
V_PSI = (0.0, -5 * np.pi / 6, 5 * np.pi / 6, -5 * np.pi / 6, 5 * np.pi / 6)
# A 10 N m current limit, so the laws' own 5 N m saturation is the one that acts.
MOTOR = MotorParams(k=0.05, resistance=1.0, gear=20.0, v_max=48.0, i_max=10.0, rotor_inertia=0.0)


def seed003_robot(name: str = "r") -> RobotParams:
    """Fukao et al. 2000 parameters (docs/models.md §5.1): m = m_c + 2 m_w, I about the axle midpoint."""
    m_c, m_w, d_c, b = 30.0, 1.0, 0.3, 0.75
    inertia = m_c * d_c**2 + 2 * m_w * b**2 + 15.625 + 2 * 0.0025
    return RobotParams(
        name=name, robot_type="diffdrive", kind=UNICYCLE, mass=m_c + 2 * m_w, inertia_z=inertia,
        com_offset=m_c * d_c / (m_c + 2 * m_w), wheel_radius=0.15,
        wheel_positions=np.array([[0.0, b], [0.0, -b]]), wheel_axes=np.array([[1.0, 0.0], [1.0, 0.0]]),
        wheel_spin_inertia=0.005, lookahead=L, body_radius=1.0, motor=MOTOR,
    )


def virtual_leader(t: float, v: float = V_D, w: float = W_D) -> RobotState:
    """Exact unicycle from (0, 0, 0) at constant v, w."""
    if w == 0.0:
        return RobotState(v * t, 0.0, 0.0, u=v)
    return RobotState(v / w * np.sin(w * t), v / w * (1 - np.cos(w * t)), w * t, u=v, omega=w)


def slot_point(lead: RobotState, l_d: float, psi_d: float) -> np.ndarray:
    return slot_position(np.array([lead.x, lead.y, lead.theta]), l_d, psi_d)


def run_formation(
    law: str, l_ds, psi_ds, *, duration: float, noise: float = 0.0, disturbance: float = 0.0,
    offset: float = 1.0, heading_offset: float = 0.3, w: float = W_D, gains: dict | None = None, control_period: float = DT,
) -> dict[str, np.ndarray]:
    """Look-ahead points start `offset` m off their slots (directions 0.7 + 2πi/n), headings ±`heading_offset`
    off the leader's, at rest; poses-only observations.

    The plant receives τ + disturbance·sin(t)(1, 1) (unknown to the laws); the laws get (x, y) with
    Gaussian noise of std `noise`. Returns t, true error e = P - slot (n, R, 2), true Ṗ, torques, diagnostics.
    """
    rng = np.random.default_rng(3)
    n = len(l_ds)
    lead0 = virtual_leader(0.0, w=w)
    ang = 0.7 + 2 * np.pi * np.arange(n) / n
    poses = []
    for i, (l_d, psi_d, a) in enumerate(zip(l_ds, psi_ds, ang, strict=True)):
        th = lead0.theta + heading_offset * (-1) ** i
        p0 = slot_point(lead0, l_d, psi_d) + offset * np.array([np.cos(a), np.sin(a)]) - L * np.array([np.cos(th), np.sin(th)])
        poses.append([p0[0], p0[1], th])
    params = [seed003_robot(f"r{i}") for i in range(n)]
    plant = NominalPlant(params, np.array(poses), timestep=control_period)  # RK4 per control period: smooth, non-stiff dynamics
    laws = [get_controller(law)(p, gains, control_period=control_period) for p in params]
    slots = [FormationSlot("virtual", l_d, psi_d) for l_d, psi_d in zip(l_ds, psi_ds, strict=True)]
    steps = round(duration / control_period)
    log: dict[str, list] = {"t": [], "e": [], "h_dot": [], "tau": [], "diag": []}
    for k in range(steps + 1):
        t = k * control_period
        lead = virtual_leader(t, w=w)
        x = plant.x
        meas = x[:, :2] + noise * rng.standard_normal((n, 2))
        obs = [Observation(t, RobotState(*meas[i], x[i, 2]), slots[i], leader=lead) for i in range(n)]
        if k == 0:
            for lw, o in zip(laws, obs, strict=True):
                lw.reset(o)
        cmds = [lw.step(o) for lw, o in zip(laws, obs, strict=True)]
        for lw, c in zip(laws, cmds, strict=True):
            lw.applied(c)
        rots = [rot(th) for th in x[:, 2]]
        log["t"].append(t)
        log["e"].append([x[i, :2] + rots[i] @ (L, 0.0) - slot_point(lead, sl.l_d, sl.psi_d)
                         for i, sl in enumerate(slots)])
        log["h_dot"].append([rots[i] @ (x[i, 3], L * x[i, 5]) for i in range(n)])
        log["tau"].append([c.values for c in cmds])
        log["diag"].append([lw.diagnostics() for lw in laws])
        if k < steps:
            d = disturbance * np.sin(t)
            plant.advance([Command("wheel_torque", c.values + d) for c in cmds], control_period)
    out = {k: np.array(v) for k, v in log.items() if k != "diag"}
    out["diag"] = log["diag"]
    out["law"] = laws
    return out


def error_norm(res: dict) -> np.ndarray:
    return np.linalg.norm(res["e"], axis=2)


def saturation_duty(res: dict, tau_max: float = 5.0) -> np.ndarray:
    """Fraction of control steps with a wheel at ±τ_max, per robot."""
    return np.mean(np.any(np.abs(res["tau"]) >= tau_max - 1e-9, axis=2), axis=0)


# ---------------------------------------------------------------- output map (eq. 7) and G_h


def _fd_rate(f, q: np.ndarray, q_dot: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    return (f(q + eps * q_dot) - f(q - eps * q_dot)) / (2 * eps)


@pytest.mark.parametrize(("rho", "phi"), [(0.0, 0.0), (2.0, np.pi / 6), (4.0, -2.5), (1.0, np.pi / 2)])
def test_diffdrive_jacobian_is_the_derivative_of_h(rho: float, phi: float) -> None:
    out = DiffDriveOutput(reference_point(L, rho, phi))
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-3, 3, 3)
        v, om = rng.uniform(-1, 1, 2)
        q_dot = np.array([v * np.cos(q[2]), v * np.sin(q[2]), om])
        np.testing.assert_allclose(out.jacobian(q[2]) @ (v, om), _fd_rate(out.h, q, q_dot), atol=1e-8)
        np.testing.assert_allclose(np.linalg.det(out.jacobian(q[2])), L + rho * np.cos(phi), atol=1e-12)
        phi_dot = _fd_rate(lambda s: out.jacobian(s[2]), q, q_dot)
        np.testing.assert_allclose(out.jacobian_rate(q[2], om), phi_dot, atol=1e-8)
        np.testing.assert_allclose(out.velocity(q[2], out.jacobian(q[2]) @ (v, om)), (v, om), atol=1e-12)


def test_singular_reference_point_is_rejected() -> None:
    with pytest.raises(ValueError, match="nonzero"):
        DiffDriveOutput(reference_point(L, 0.5, np.pi))  # L + ρ cos φ = 0


def test_omni_jacobian_is_the_rotation_offset_map() -> None:
    out = OmniOutput(reference_point(L, 2.0, 0.4))
    q, nu = np.array([0.3, -1.0, 2.0]), np.array([0.4, -0.2, 0.7])
    c, s = np.cos(q[2]), np.sin(q[2])
    q_dot = np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])
    np.testing.assert_allclose(out.jacobian(q[2]) @ nu, _fd_rate(out.h, q, q_dot), atol=1e-8)
    np.testing.assert_allclose(np.linalg.det(out.jacobian(q[2])), 1.0, atol=1e-12)
    np.testing.assert_allclose(out.velocity(q[2], out.jacobian(q[2]) @ nu), nu, atol=1e-12)
    phi_dot = _fd_rate(lambda z: out.jacobian(z[2]), q, q_dot)
    np.testing.assert_allclose(out.jacobian_rate(q[2], nu[2]), phi_dot, atol=1e-8)


@pytest.mark.parametrize("rho", [0.0, 1.5])
def test_carlike_jacobian_includes_the_steering_angle(rho: float) -> None:
    wb, l_s, phi = 0.3, 0.2, 0.5
    out = CarLikeOutput(reference_point(wb, rho, phi), wb, l_s)
    q, beta = np.array([0.5, 0.2, -0.8]), 0.35
    v, w_s = 0.7, -0.4
    q_dot = np.array([v * np.cos(q[2]), v * np.sin(q[2]), v * np.tan(beta) / wb, w_s])
    numeric = _fd_rate(lambda z: out.h(z[:3], z[3]), np.append(q, beta), q_dot)
    phi_m = out.jacobian(q[2], beta)
    np.testing.assert_allclose(phi_m @ (v, w_s), numeric, atol=1e-8)
    pbx, pby = reference_point(wb, rho, phi)
    det = l_s * (np.cos(beta) + np.tan(beta) * (pbx * np.sin(beta) - pby * np.cos(beta)) / wb)
    np.testing.assert_allclose(np.linalg.det(phi_m), det, atol=1e-12)
    if rho == 0.0:  # docs/models.md's l_s / cos β
        np.testing.assert_allclose(det, l_s / np.cos(beta), atol=1e-12)


def test_decoupling_matrix_is_the_nominal_plants_input_map() -> None:
    """ḧ of NominalPlant under wheel torques equals f_h + Ĝ_h τ (derived in docs/seed003.md §1)."""
    p = seed003_robot()
    dyn = UnicycleDynamics(p)
    out = DiffDriveOutput(reference_point(L, 4.0, np.pi / 6))
    tau = np.array([-0.7, 1.5])  # left, right
    dt = 1e-3
    plant = NominalPlant([p], np.array([[0.3, -0.2, 0.7]]), timestep=dt / 10)
    plant.x[0, 3], plant.x[0, 5] = 0.4, 0.3
    hs, mid = [], None
    for k in range(3):
        if k == 1:
            mid = plant.x[0].copy()
        hs.append(out.h(plant.x[0, :3]))
        plant.advance([Command("wheel_torque", tau)], dt)
    h_ddot = (hs[2] - 2 * hs[1] + hs[0]) / dt**2
    nu = mid[[3, 5]]
    predicted = dyn.drift(out, mid[2], nu) + dyn.decoupling_matrix(out, mid[2]) @ tau
    np.testing.assert_allclose(h_ddot, predicted, atol=2e-5)
    # The drift in the body frame is a function of ν alone (why the NN takes ν̂ as input).
    np.testing.assert_allclose(dyn.drift(out, mid[2], nu), rot(mid[2]) @ dyn.body_drift(out, nu))


def test_carlike_jacobian_rate_is_the_derivative_along_the_motion() -> None:
    wb, l_s = 0.25, 0.3
    out = CarLikeOutput(reference_point(0.0, 0.0, 0.0), wb, l_s)
    q, beta, v, w_s = np.array([0.5, 0.2, -0.8]), 0.35, 0.7, -0.4
    z_dot = np.array([v * np.cos(q[2]), v * np.sin(q[2]), v * np.tan(beta) / wb, w_s])
    numeric = _fd_rate(lambda z: out.jacobian(z[2], z[3]), np.append(q, beta), z_dot)
    np.testing.assert_allclose(out.jacobian_rate(q[2], beta, v, w_s), numeric, atol=1e-8)
    h_dot = out.jacobian(q[2], beta) @ (v, w_s)
    np.testing.assert_allclose(out.velocity(q[2], beta, h_dot), (v, w_s), atol=1e-12)


def test_carlike_output_is_the_lookahead_point_when_driving_straight() -> None:
    """h = p + (d - l_s) e(θ) + l_s e(θ + β_s): P itself at β_s = 0, and l_s |e(θ + β) - e(θ)| off it otherwise."""
    p = replace(make_diffdrive(d=0.3), robot_type="carlike", kind=CAR_LIKE, wheelbase=0.25, steer_limit=0.6, steer_rate_limit=2.0)
    law = ShojaeiNNOF(p, {"steer_arm": 0.2}, control_period=DT)
    own = RobotState(1.0, -0.5, 0.7)
    np.testing.assert_allclose(law.channel.h(own), own.lookahead_point(0.3), atol=1e-12)
    turned = replace(own, steer=0.3)
    assert np.linalg.norm(law.channel.h(turned) - own.lookahead_point(0.3)) == pytest.approx(2 * 0.2 * np.sin(0.15))
    with pytest.raises(ValueError, match="steer_arm"):  # p_bx < 0: det Φ vanishes inside the lock
        ShojaeiNNOF(p, {"steer_arm": 0.5}, control_period=DT)


def test_slot_reference_is_the_slot_point_and_its_derivatives() -> None:
    """ḣ_d, ḧ_d of p_L + l_d e(θ_L + ψ_d) from the leader's (v, ω, a, α), against finite differences of
    the slot point along a leader whose v and ω both vary (analytic reference, docs/references.md)."""
    ref = build_reference({"type": "velocity", "start": [0.3, -0.2, 0.4],
                           "v": [0.5, {"type": "sine", "amplitude": 0.2, "period": 3.0}],
                           "omega": {"type": "sine", "amplitude": 0.6, "period": 5.0}}, duration=10.0)
    slot = FormationSlot("virtual", 2.0, -5 * np.pi / 6)
    step = 1e-4
    for t in (1.0, 2.7, 6.1):
        h = [slot_reference(leader_state_from_reference(ref.sample(s), s), slot)[0] for s in (t - step, t, t + step)]
        h_d, hd_dot, hd_ddot = slot_reference(leader_state_from_reference(ref.sample(t), t), slot)
        lead = ref.sample(t)
        np.testing.assert_allclose(h_d, slot_position(np.array([*lead.p, lead.theta]), slot.l_d, slot.psi_d))
        np.testing.assert_allclose(hd_dot, (h[2] - h[0]) / (2 * step), atol=1e-7)
        np.testing.assert_allclose(hd_ddot, (h[2] - 2 * h[1] + h[0]) / step**2, atol=1e-4)


@pytest.mark.parametrize("heading_error", [0.0, 0.4])
def test_body_frame_reading_a_is_the_slot_when_the_headings_agree(heading_error: float) -> None:
    """Eq. 7 reading A drives h_A = P + ρ e(θ + φ) onto the leader; the slot convention drives P onto
    p_L + l_d e(θ_L + ψ_d). With l_d = ρ, ψ_d = φ + π they are one point iff θ = θ_L; otherwise they are
    2 ρ sin(|θ - θ_L|/2) apart (docs/seed003.md §2)."""
    rho, phi = 2.0, np.pi / 6
    lead = np.array([1.0, 2.0, 0.3])
    theta = lead[2] + heading_error
    out_a = DiffDriveOutput(reference_point(L, rho, phi))
    # the robot pose that puts reading A's point exactly on the leader
    p = lead[:2] - rot(theta) @ out_a.p_b
    pose = np.array([*p, theta])
    np.testing.assert_allclose(out_a.h(pose), lead[:2], atol=1e-12)
    lookahead = p + L * np.array([np.cos(theta), np.sin(theta)])
    gap = np.linalg.norm(lookahead - slot_position(lead, rho, phi + np.pi))
    assert gap == pytest.approx(2 * rho * np.sin(heading_error / 2), abs=1e-12)


# ---------------------------------------------------------------- RBF network and projections


def test_rbf_features_are_gaussians_of_the_distance_to_each_centre() -> None:
    net = RBFNetwork(grid_centres((-1, -1), (1, 1), (3, 3)), 0.5, n_out=2)
    assert net.n_nodes == 9
    np.testing.assert_allclose(net.centres[4], [0.0, 0.0])
    phi = net.features((0.0, 0.0))
    assert phi[4] == pytest.approx(1.0)
    np.testing.assert_allclose(phi[[1, 3, 5, 7]], np.exp(-1.0 / 0.25))  # unit distance, σ = 0.5
    np.testing.assert_allclose(phi[[0, 2, 6, 8]], np.exp(-2.0 / 0.25))  # the corners, distance √2


def test_projection_keeps_the_weights_in_the_frobenius_ball() -> None:
    net = RBFNetwork(grid_centres((-1, -1), (1, 1), (3, 3)), 1.0, n_out=2)
    free = RBFNetwork(net.centres, 1.0, n_out=2)
    rng = np.random.default_rng(1)
    phi, r = net.features((0.2, 0.1)), np.array([3.0, -2.0])
    for _ in range(500):
        noisy_r = r + 0.1 * rng.standard_normal(2)
        net.update_projection(phi, noisy_r, gamma=10.0, w_max=2.0, dt=0.02)
        free.update_projection(phi, noisy_r, gamma=10.0, w_max=np.inf, dt=0.02)
    assert net.norm <= 2.0 + 1e-12
    assert net.norm == pytest.approx(2.0)  # pushed onto the boundary, and held there
    assert free.norm > 20.0  # the same excitation without the bound grows without limit


def test_box_projection_keeps_the_adaptive_gains_in_range() -> None:
    a = np.zeros(2)
    for k in range(200):  # 150 steps of ±0.1 per step push both ends against the box, then 50 back
        a = update_box(a, np.array([5.0, -5.0]) * (1 if k < 150 else -1), a_max=10.0, dt=0.02)
        assert np.all((a >= 0.0) & (a <= 10.0))
    np.testing.assert_allclose(a, [5.0, 5.0])


# ---------------------------------------------------------------- observers


def _sine(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h = (sin t, 0.5 cos 2t) and its first two derivatives."""
    return (np.array([np.sin(t), 0.5 * np.cos(2 * t)]), np.array([np.cos(t), -np.sin(2 * t)]),
            np.array([-np.sin(t), -2 * np.cos(2 * t)]))


def test_saturated_observer_converges_with_an_exact_model() -> None:
    """Started 1 m/s and 0.5 m off; with the exact ḧ as model the residual is explicit Euler's, O(dt)."""

    def residual(dt: float) -> float:
        obs = SaturatedVelocityObserver(1.0, 10.0, 0.05)
        obs.reset(np.zeros(2))
        n = round(10.0 / dt)
        errs = []
        for k in range(n):
            h, h_dot, h_ddot = _sine(k * dt)
            errs.append(np.linalg.norm(obs.z_hat - h_dot))
            obs.step(h, h_ddot, dt)
        return max(errs[n // 2 :])

    coarse, fine = residual(DT), residual(DT / 2)
    assert coarse < 0.03
    assert fine / coarse == pytest.approx(0.5, abs=0.05)  # first order in the step


def test_saturated_observer_does_not_peak_but_the_high_gain_observer_does() -> None:
    """A 1 m output step: the saturated injection bounds ż by k_o2, the HGO's estimate peaks ~1/(e ε)."""
    sat, hgo = SaturatedVelocityObserver(1.0, 10.0, 0.05), HighGainObserver(0.05, 2.0)
    sat.reset(np.zeros(2))
    hgo.reset(np.zeros(2))
    h = np.array([1.0, 0.0])
    peak_sat = peak_hgo = 0.0
    for _ in range(100):
        sat.step(h, np.zeros(2), DT)
        hgo.step(h, DT)
        peak_sat, peak_hgo = max(peak_sat, abs(sat.z_hat[0])), max(peak_hgo, abs(hgo.h_dot[0]))
    # ẑ rises at most k_o2 per second until ĥ catches up; ĥ̇ ≤ ẑ + k_o1, so ẑ stays of order sqrt(2 k_o2).
    assert peak_sat < np.sqrt(2 * 10.0) + 1.0
    assert peak_hgo > 0.8 / (np.e * 0.05)  # the linear HGO: π₂/ε peaks at (1/ε) e⁻¹ for a unit step


def test_high_gain_observer_lag_matches_its_transfer_function() -> None:
    """ĥ̇ = s/((εs)² + λ₁εs + 1) h: for h = sin t the error amplitude is ≈ |1 - 1/(1 + 2jε - ε²)| ≈ 2ε."""
    eps = 0.05
    hgo = HighGainObserver(eps, 2.0)
    hgo.reset(np.zeros(2))
    errs = []
    for k in range(600):
        h, h_dot, _ = _sine(k * DT)
        hgo.step(h, DT)
        errs.append(abs(hgo.h_dot[0] - h_dot[0]))
    predicted = abs(1 - 1 / (1 + 2j * eps - eps**2))
    assert max(errs[300:]) == pytest.approx(predicted, rel=0.15)  # the sample hold shifts it by ≈ dt/2


# ---------------------------------------------------------------- the laws on the nominal plant


@pytest.mark.parametrize("law", [ShojaeiNNOF, HGONNBackstepping])
def test_law_never_reads_own_velocities(law) -> None:
    """Identical torques whether obs.own carries true or NaN velocities: poses only."""
    p = seed003_robot()
    a, b = law(p, control_period=DT), law(p, control_period=DT)
    slot = FormationSlot("virtual", 2.0, np.pi / 6)
    plant = NominalPlant([p], np.array([[-3.0, 0.5, 0.2]]), timestep=DT)
    nan = np.nan
    for k in range(50):
        t = k * DT
        x = plant.x[0]
        lead = virtual_leader(t)
        true = RobotState(x[0], x[1], x[2], u=x[3], w=0.0, omega=x[5], a=0.1, alpha=0.1, wheel_rates=np.ones(2))
        blind = RobotState(x[0], x[1], x[2], u=nan, w=nan, omega=nan, a=nan, alpha=nan,
                           wheel_rates=np.full(2, nan))
        oa, ob = Observation(t, true, slot, leader=lead), Observation(t, blind, slot, leader=lead)
        if k == 0:
            a.reset(oa)
            b.reset(ob)
        ca, cb = a.step(oa), b.step(ob)
        a.applied(ca)
        b.applied(cb)
        assert cb.kind == "wheel_torque"
        assert np.all(np.isfinite(cb.values))
        np.testing.assert_array_equal(ca.values, cb.values)
        plant.advance([ca], DT)


def test_torque_limit_follows_the_motor_when_it_is_below_5_nm() -> None:
    small = make_diffdrive()  # current-limited at N K I_max = 0.1 N m
    assert ShojaeiNNOF(small, control_period=DT).tau_max == pytest.approx(small.motor.torque_limit)
    assert ShojaeiNNOF(seed003_robot(), control_period=DT).tau_max == 5.0
    law = HGONNBackstepping(small, control_period=DT)
    o = Observation(0.0, RobotState(-20.0, 0.0, 0.0), FormationSlot("virtual", 0.0, 0.0), leader=virtual_leader(0.0))
    law.reset(o)
    assert np.max(np.abs(law.step(o).values)) == pytest.approx(small.motor.torque_limit)


@pytest.fixture(scope="module")
def two_robot_run() -> dict:
    """l_d = 0 and the V's far wing (l_d = 4, ψ_d = -5π/6), 1 m / 0.3 rad off, at rest, σ = 2 mm output noise."""
    return run_formation("shojaei_nn_of", (0.0, 4.0), (0.0, -5 * np.pi / 6), duration=15.0, noise=0.002)


def test_shojaei_reaches_a_centimetre_ball_with_bounded_adaptation(two_robot_run: dict) -> None:
    res = two_robot_run
    e, t = error_norm(res), res["t"]
    assert np.all(e[0] > 0.5)
    assert np.max(e[t >= 10.0]) < 0.01
    for law, d in zip(res["law"], res["diag"][-1], strict=True):
        assert 0.0 < d["W_norm"] < law.gains["W_max"]
        assert 0.0 < max(d["a1"], d["a2"]) < law.gains["a_max"]
    assert not np.any(np.abs(res["tau"][t >= 10.0]) >= 5.0 - 1e-9)  # no saturation after the transient


def test_velocity_observer_on_the_nominal_plant_with_output_noise(two_robot_run: dict) -> None:
    """RMS ‖ẑ - ḣ‖ over [2 s, end] below 5 % of the peak output speed."""
    res = two_robot_run
    t = res["t"]
    z_hat = np.array([[[d["zhat1"], d["zhat2"]] for d in row] for row in res["diag"]])
    err = np.linalg.norm(z_hat - res["h_dot"], axis=2)
    peak = np.max(np.linalg.norm(res["h_dot"], axis=2), axis=0)
    rms = np.sqrt(np.mean(err[t >= 2.0] ** 2, axis=0))
    assert np.all(rms < 0.05 * peak)


def test_shojaei_works_at_a_faster_control_period() -> None:
    res = run_formation("shojaei_nn_of", (0.0, 4.0), (0.0, -5 * np.pi / 6), duration=12.0, control_period=0.01)
    assert np.max(error_norm(res)[res["t"] >= 8.0]) < 0.01


def test_hgo_backstepping_converges_on_the_nominal_case() -> None:
    res = run_formation("hgo_nn_backstepping", (0.0, 4.0), (0.0, -5 * np.pi / 6), duration=15.0, noise=0.002)
    t = res["t"]
    assert np.max(error_norm(res)[t >= 10.0]) < 0.02
    # (1 + K1 K2) ‖z1‖ ≈ 5 m/s² at 1 m exceeds the ≈ 2 m/s² that 5 N m gives this 32 kg robot.
    assert np.all(saturation_duty(res) > 0.0)
    assert all(d["W_norm"] < 10.0 for d in res["diag"][-1])


@pytest.mark.slow
def test_example2_v_formation_with_disturbance_and_noise() -> None:
    """Seed 003 example 2 (structure [P], numbers [T]): five robots, τ_d = 0.5 sin t, σ = 2 mm, 60 s.

    Claims C003-1 (RMS over the last 20 s < 5 cm), C003-2 (no saturation after the transient),
    C003-4 (‖Ŵ‖_F, â bounded inside their projection sets).
    """
    res = run_formation("shojaei_nn_of", V_LD, V_PSI, duration=60.0, noise=0.002, disturbance=0.5)
    t, e = res["t"], error_norm(res)
    late = t >= 40.0
    assert np.all(np.sqrt(np.mean(e[late] ** 2, axis=0)) < 0.05)
    assert np.max(e[late]) < 0.02
    assert not np.any(np.abs(res["tau"][late]) >= 5.0 - 1e-9)
    for law, d in zip(res["law"], res["diag"][-1], strict=True):
        assert d["W_norm"] < law.gains["W_max"]
        assert max(d["a1"], d["a2"]) < law.gains["a_max"]


@pytest.mark.slow
def test_v_formation_of_five_robots_reaches_the_centimetre_ball() -> None:
    res = run_formation("shojaei_nn_of", V_LD, V_PSI, duration=30.0)
    assert np.max(error_norm(res)[res["t"] >= 20.0]) < 0.01


@pytest.mark.slow
def test_comparison_hgo_saturates_more_than_shojaei() -> None:
    """Claim C003-5 on the comparison case (straight line, 3 m / 0.8 rad off): the HGO backstepping
    spends more of the run at ±τ_max than the saturated design (numbers in docs/seed003.md §6)."""
    kw = dict(duration=25.0, noise=0.002, w=0.0, offset=3.0, heading_offset=0.8)
    ours = run_formation("shojaei_nn_of", V_LD, V_PSI, **kw)
    hgo = run_formation("hgo_nn_backstepping", V_LD, V_PSI, **kw)
    assert np.max(error_norm(ours)[ours["t"] >= 20.0]) < 0.01
    assert np.mean(saturation_duty(ours)) < np.mean(saturation_duty(hgo))


# ---------------------------------------------------------------- chain of ranges and bearings (eq. 40)


def test_chain_reference_point_matches_a_hand_computation() -> None:
    # Two unit links: turn left 90°, then back right 90°, from (0.5, 0): up 1, then forward 1.
    np.testing.assert_allclose(chain_reference_point([1.0, 1.0], [np.pi / 2, -np.pi / 2], base=(0.5, 0.0)),
                               [1.5, 1.0], atol=1e-12)
    # Three links 2, 1, 1 at absolute headings 30°, 90°, 180°: (√3, 1) + (0, 1) + (-1, 0).
    np.testing.assert_allclose(chain_reference_point([2.0, 1.0, 1.0], [np.pi / 6, np.pi / 3, np.pi / 2]),
                               [np.sqrt(3) - 1, 2.0], atol=1e-12)
    # One link is eq. 7's p_b; a batch of robots gives one point each.
    batch = chain_reference_point([[2.0], [4.0]], [[np.pi / 6], [-np.pi / 6]], base=(L, 0.0))
    np.testing.assert_allclose(batch, [reference_point(L, 2.0, np.pi / 6), reference_point(L, 4.0, -np.pi / 6)])
