"""Seed 000's follower: RBF-adaptive dynamic sliding mode on the leader-frame offset model, eqs. 15-25
(docs/models.md §1.1, §1.6, §2.3-2.4; Variant A after Asif, Khan & Cai 2014, Variant B after seed 001).

Variant A: mu_c = Z^-1(-Q e - Psi - K_e e'), e_c = mu_c - mu, U = e_c + kappa int e_c,
(F_u, M) = M_bar (dmu_c + kappa e_c + sigma (.) switch(U)) + N_bar, so dU/dt = -sigma (.) switch(U).
Variant B: U = de + kappa e', dmu = Z^-1(-h - sigma (.) switch(U)), mu integrated and sent as velocity.
sigma comes from the RBF networks of eqs. 21-24; e' = e - R(theta_q)^T grad f is the planner's
modified error (eq. 9) while an obstacle is within its detection radius. Ours in Variant A: the speed
asked of P is capped at v_max, and the PI integral is held while |U| is beyond the RBF nodes
(u_hold), so sigma cannot vanish for good. Derivations: docs/seed000.md §2.
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import Command, Controller, FormationSlot, Observation, Obstacle, RobotState
from formation_mj.control.gains import any_number, choice, non_negative, positive
from formation_mj.control.geometry import leader_frame_offset, rot, wrap
from formation_mj.control.obstacles import (
    OBSTACLE_GAIN_RANGES,
    avoidance_discs,
    check_radii,
    in_band,
    total_gradient,
    total_hessian,
)
from formation_mj.control.rbf import RBFSwitchingGain
from formation_mj.control.registry import register_controller
from formation_mj.control.switching import switch
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE


def offset_derivatives(slot: FormationSlot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """l* = l_d e(psi_d) and its first two time derivatives for constant rates dl_d, dpsi_d."""
    e = np.array([np.cos(slot.psi_d), np.sin(slot.psi_d)])
    e_perp = np.array([-e[1], e[0]])
    dl, dpsi = slot.dl_d, slot.dpsi_d
    first = dl * e + slot.l_d * dpsi * e_perp
    second = 2.0 * dl * dpsi * e_perp - slot.l_d * dpsi**2 * e
    return slot.offset, first, second


class OffsetModel:
    """The error model de = Q e + Z mu + Psi of docs/models.md §1.1 at one instant, omni-generalised.

    Psi = (u_q - omega_q l*_Y + dl*_X, w_q + omega_q l*_X + dl*_Y) + w_k (sin beta, -cos beta):
    the leader's and the follower's lateral velocities w_q, w_k (zero for unicycles) enter as
    known terms, which follows from differentiating l = R(theta_q)^T (P_k - p_q) exactly.
    """

    def __init__(self, leader: RobotState, own: RobotState, slot: FormationSlot, d: float):
        self.d = d
        self.leader, self.own = leader, own
        self.l_star, self.dl_star, self.ddl_star = offset_derivatives(slot)
        lead_pose = np.array([leader.x, leader.y, leader.theta])
        own_pose = np.array([own.x, own.y, own.theta])
        self.e = self.l_star - leader_frame_offset(lead_pose, own_pose, d)
        self.beta = float(wrap(own.theta - leader.theta))
        cb, sb = np.cos(self.beta), np.sin(self.beta)
        wq = leader.omega
        self.Q = np.array([[0.0, wq], [-wq, 0.0]])
        self.Z = np.array([[-cb, d * sb], [-sb, -d * cb]])
        self.Z_inv = np.array([[-cb, -sb], [sb / d, -cb / d]])
        ls, dls = self.l_star, self.dl_star
        self.Psi = np.array([leader.u - wq * ls[1] + dls[0], leader.w + wq * ls[0] + dls[1]]) + own.w * np.array(
            [sb, -cb]
        )

    def e_dot(self, mu: np.ndarray) -> np.ndarray:
        """de/dt for follower velocities mu = (v_k, omega_k)."""
        return self.Q @ self.e + self.Z @ mu + self.Psi

    def drift(self, mu: np.ndarray, kappa: float) -> np.ndarray:
        """h = d/dt(de + kappa e) - Z dmu (seed 001's drift, docs/models.md §3.3, omni terms included).

        h = dQ e + Q de + dZ mu + dPsi + kappa de; the leader's lateral acceleration and the
        derivative of the follower's lateral-slip term are not measured and are left to sigma.
        """
        lead = self.leader
        de = self.e_dot(mu)
        dbeta = mu[1] - lead.omega
        cb, sb = np.cos(self.beta), np.sin(self.beta)
        dQ = np.array([[0.0, lead.alpha], [-lead.alpha, 0.0]])
        dZ = dbeta * np.array([[sb, self.d * cb], [-cb, self.d * sb]])
        ls, dls, ddls = self.l_star, self.dl_star, self.ddl_star
        dPsi = np.array([
            lead.a - lead.alpha * ls[1] - lead.omega * dls[1] + ddls[0],
            lead.alpha * ls[0] + lead.omega * dls[0] + ddls[1],
        ])
        return dQ @ self.e + self.Q @ de + dZ @ mu + dPsi + kappa * de


@register_controller()
class RBFDSMCOmni(Controller):
    name = "rbf_dsmc_omni"
    role = "follower"
    source = "seed 000 eqs. 15-25 (RBF-adaptive PI dynamic SMC; Asif, Khan & Cai 2014); docs/models.md §2.4"
    description = "kinematic offset law + torque-level PI sliding mode with an RBF-adapted switching gain"
    kinds = (OMNIDIRECTIONAL, UNICYCLE)
    defaults = {
        "variant": "A",
        "k_e": 1.0,
        "kappa": 2.0,
        "centres": (-1.0, -0.5, 0.0, 0.5, 1.0),
        "width": 0.5,
        "rate": 2.0,
        "initial_weight": 0.1,
        "weight_bound": 5.0,
        "leakage": 0.0,
        "boundary_layer": 0.0,
        "tau_f": 0.02,
        "v_max": 1.0,
        "u_hold": None,
        "radii": "margin",
        "r_c": 0.05,
        "r_b": 0.6,
        "phi_x": 1.0,
        "phi_y": 1.0,
    }
    gain_ranges = {
        "variant": choice("A", "B", why="the two reconstructions of the law"),
        "k_e": positive("error feedback gain of the sliding surface"),
        "kappa": positive("reaching gain"),
        "centres": any_number("RBF node centres (any sign)"),
        "width": positive("width of the RBF nodes"),
        "rate": positive("weight adaptation rate"),
        "initial_weight": any_number("initial RBF weight"),
        "weight_bound": positive("projection bound of the weights"),
        "leakage": non_negative("weight leakage (0: none)"),
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
        "tau_f": positive("filter time constant [s]"),
        "v_max": positive("speed bound"),
        "u_hold": positive("held forward speed (none: not held)"),
        **OBSTACLE_GAIN_RANGES,
    }
    signals = ("U1", "U2", "sigma1", "sigma2", "weight_norm", "e1", "e2", "in_band")

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """r_c >= obstacle radius + body radius and r_b > r_c for every obstacle (`check_radii`)."""
        check_radii(obstacles, self.params, self.gains)

    def reset(self, obs: Observation) -> None:
        g = self.gains
        if g["variant"] not in ("A", "B"):
            raise ValueError(f"{self.name}: variant must be 'A' or 'B', not {g['variant']!r}")
        self.rbf = RBFSwitchingGain(
            2, g["centres"], g["width"], g["rate"], g["initial_weight"], g["weight_bound"], g["leakage"]
        )
        self._obstacles: tuple = ()
        self._discs: tuple = ()
        self._integral = np.zeros(2)
        self._mu_c_prev: np.ndarray | None = None
        self._dmu_c = np.zeros(2)
        self._mu = np.array([obs.own.u, obs.own.omega])
        self._obstacle_term: tuple[np.ndarray, np.ndarray] | None = None
        self._m_bar = np.array([self.params.mass_effective, self.params.inertia_effective])
        hold = g["u_hold"]
        self._u_hold = float(np.max(np.abs(g["centres"])) + 2.0 * g["width"]) if hold is None else float(hold)
        self._diag: dict[str, float] = {}

    def _modified_error(self, obs: Observation, model: OffsetModel) -> tuple[np.ndarray, bool]:
        """e' = e - R_q^T grad f at P (radii enlarged by d so the centre keeps r_c), and in-band.

        Also keeps R_q^T H for Variant B, which needs d/dt(R_q^T grad f) = -omega_q S R_q^T grad f
        + R_q^T H dP/dt.
        """
        self._obstacle_term = None
        if obs.obstacles is not self._obstacles:
            self._obstacles = obs.obstacles
            self._discs = avoidance_discs(obs.obstacles, self.params, self.gains, extra=self.params.lookahead)
        if not self._discs:
            return model.e, False
        phi = (float(self.gains["phi_x"]), float(self.gains["phi_y"]))
        big_p = obs.own.lookahead_point(self.params.lookahead)
        if not in_band(big_p, self._discs, phi):
            return model.e, False
        grad, _ = total_gradient(big_p, self._discs, phi)
        r_t = rot(model.leader.theta).T
        term = r_t @ grad
        self._obstacle_term = (term, r_t @ total_hessian(big_p, self._discs, phi))
        return model.e - term, True

    def step(self, obs: Observation) -> Command:
        if not hasattr(self, "rbf"):
            self.reset(obs)
        if obs.leader is None:
            raise ValueError(f"{self.name}: a follower needs the leader's state")
        model = OffsetModel(obs.leader, obs.own, obs.goal, self.params.lookahead)
        e_mod, banded = self._modified_error(obs, model)
        if self.gains["variant"] == "A":
            surface, cmd = self._variant_a(obs, model, e_mod)
        else:
            surface, cmd = self._variant_b(model, e_mod)
        sigma = self._sigma
        self._diag = {
            "U1": surface[0], "U2": surface[1], "sigma1": sigma[0], "sigma2": sigma[1],
            "weight_norm": self.rbf.weight_norm, "e1": model.e[0], "e2": model.e[1], "in_band": float(banded),
        }
        return cmd

    def _switching(self, surface: np.ndarray) -> np.ndarray:
        """sigma (.) switch(U), then one adaptation step of the weights."""
        self._sigma = self.rbf.gain(surface)
        out = self._sigma * switch(surface, float(self.gains["boundary_layer"]))
        self.rbf.update(surface, self.control_period)
        return out

    def _variant_a(self, obs: Observation, model: OffsetModel, e_mod: np.ndarray) -> tuple[np.ndarray, Command]:
        g, own, p = self.gains, obs.own, self.params
        # Z mu_c = -R_q^T dP/dt: |Z mu_c| is the speed asked of the look-ahead point. Capping it
        # (direction kept) bounds e_c near the steep barrier of eq. 7, so the PI surface cannot
        # wind up beyond the RBF nodes, where sigma would vanish (docs/seed000.md §2.5).
        z = -model.Q @ model.e - model.Psi - g["k_e"] * e_mod
        speed = float(np.linalg.norm(z))
        if speed > g["v_max"]:
            z *= g["v_max"] / speed
        mu_c = model.Z_inv @ z
        # Filtered backward difference of mu_c: no leader acceleration is needed.
        raw = np.zeros(2) if self._mu_c_prev is None else (mu_c - self._mu_c_prev) / self.control_period
        self._dmu_c += self.control_period / (g["tau_f"] + self.control_period) * (raw - self._dmu_c)
        self._mu_c_prev = mu_c
        e_c = mu_c - np.array([own.u, own.omega])
        surface = e_c + g["kappa"] * self._integral
        # Conditional integration: beyond the node span the RBF activations vanish and sigma with
        # them, so a wound-up surface would stay there; holding the integral lets kappa e_c bring
        # U back, where sigma works again (docs/seed000.md §2.3).
        self._integral += np.where(np.abs(surface) <= self._u_hold, e_c, 0.0) * self.control_period
        accel = self._dmu_c + g["kappa"] * e_c + self._switching(surface)
        if p.holonomic:
            n_bar = np.array([-self._m_bar[0] * own.omega * own.w, 0.0])
        else:
            md = p.mass * p.com_offset
            n_bar = np.array([-md * own.omega**2, md * own.u * own.omega])
        wrench = self._m_bar * accel + n_bar
        return surface, Command("wrench", wrench)

    def _variant_b(self, model: OffsetModel, e_mod: np.ndarray) -> tuple[np.ndarray, Command]:
        kappa = self.gains["kappa"]
        surface = model.e_dot(self._mu) + kappa * e_mod
        drift = model.drift(self._mu, kappa)
        if self._obstacle_term is not None:
            term, r_h = self._obstacle_term
            own, th = model.own, model.own.theta
            p_dot = rot(th) @ np.array([self._mu[0], own.w + self.params.lookahead * self._mu[1]])
            term_dot = -model.leader.omega * np.array([-term[1], term[0]]) + r_h @ p_dot
            drift = drift - kappa * term_dot
        dmu = model.Z_inv @ (-drift - self._switching(surface))
        self._mu = self._mu + dmu * self.control_period
        return surface, Command("velocity", self._mu.copy())

    def diagnostics(self) -> dict[str, float]:
        return dict(getattr(self, "_diag", {}))
