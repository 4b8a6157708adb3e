"""Seed 000's follower: RBF-adaptive dynamic sliding mode on the leader-frame offset model, eqs. 15-25
(docs/models.md §1.1, §1.6, §2.3-2.4; Variant A after Asif, Khan & Cai 2014, Variant B after seed 001).

Variant A: mu_c = Z^-1(-Q e - Psi - K_e e'), e_c = mu_c - mu, U = e_c + kappa int e_c,
(F_u, M) = M_bar (dmu_c + kappa e_c + sigma (.) switch(U)) + N_bar, so dU/dt = -sigma (.) switch(U).
Variant B: U = de + kappa e', dmu = Z^-1(-h - sigma (.) switch(U)), mu integrated and sent as velocity.
sigma comes from the RBF networks of eqs. 21-24; e' = e - R(theta_q)^T grad f is the planner's
modified error (eq. 9) while an obstacle is within its detection radius. Ours in Variant A: the speed
asked of P is capped at v_max, and the PI integral is held while |U| is beyond the RBF nodes
(u_hold), so sigma cannot vanish for good. Derivations: docs/seed000.md §2.
One implementation on arrays serves every follower of the law at once (`step_rows`, one RBF network
per row); one robot alone runs it as a block of one (`Controller.step`). Obstacles are the scene's,
fixed for a run: the block takes them from its robots' first `Observation`s (`per_robot` at reset).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, Obstacle
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import any_number, choice, gain_rows, non_negative, positive
from formation_mj.control.geometry import leader_frame_offset, matvec, rot, wrap
from formation_mj.control.laws.gao_smc import input_matrix, slot_offset_derivatives, switch_rows
from formation_mj.control.obstacles import (
    OBSTACLE_GAIN_RANGES,
    AvoidanceDisc,
    avoidance_discs,
    check_radii,
    in_band,
    total_gradient,
    total_hessian,
)
from formation_mj.control.rbf import RBFSwitchingGain
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE


def _matrices(a11: np.ndarray, a12: np.ndarray, a21: np.ndarray, a22: np.ndarray) -> np.ndarray:
    """(n, 2, 2) C-ordered rows [[a11, a12], [a21, a22]]: `matvec` then takes one robot's 2 x 2 path."""
    return np.stack([np.column_stack([a11, a12]), np.column_stack([a21, a22])], axis=1)


class OffsetModel:
    """The error model de = Q e + Z mu + Psi of docs/models.md §1.1 at one instant, omni-generalised,
    for n robot rows: `leader`, `own` (n, 8) state rows (`STATE_COLUMNS`), `slots` (n, 4), `d` (n,).

    Psi = (u_q - omega_q l*_Y + dl*_X, w_q + omega_q l*_X + dl*_Y) + w_k (sin beta, -cos beta):
    the leader's and the follower's lateral velocities w_q, w_k (zero for unicycles) enter as
    known terms, which follows from differentiating l = R(theta_q)^T (P_k - p_q) exactly.
    """

    def __init__(self, leader: np.ndarray, own: np.ndarray, slots: np.ndarray, d: np.ndarray):
        self.d = d
        self.leader, self.own = leader, own
        self.l_star, self.dl_star, self.ddl_star = slot_offset_derivatives(slots)
        self.e = self.l_star - leader_frame_offset(leader[:, :3], own[:, :3], d)
        self.beta = wrap(own[:, 2] - leader[:, 2])
        cb, sb = np.cos(self.beta), np.sin(self.beta)
        wq = leader[:, 5]
        zero = np.zeros_like(wq)
        self.Q = _matrices(zero, wq, -wq, zero)
        self.Z, self.Z_inv = input_matrix(self.beta, d)
        ls, dls = self.l_star, self.dl_star
        psi = np.column_stack([leader[:, 3] - wq * ls[:, 1] + dls[:, 0], leader[:, 4] + wq * ls[:, 0] + dls[:, 1]])
        self.Psi = psi + own[:, 4:5] * np.column_stack([sb, -cb])

    def e_dot(self, mu: np.ndarray) -> np.ndarray:
        """de/dt (n, 2) for follower velocities mu = (v_k, omega_k), (n, 2)."""
        return matvec(self.Q, self.e) + matvec(self.Z, mu) + self.Psi

    def drift(self, mu: np.ndarray, kappa: np.ndarray) -> np.ndarray:
        """h = d/dt(de + kappa e) - Z dmu (seed 001's drift, docs/models.md §3.3, omni terms included).

        h = dQ e + Q de + dZ mu + dPsi + kappa de; the leader's lateral acceleration and the
        derivative of the follower's lateral-slip term are not measured and are left to sigma.
        """
        lead, d = self.leader, self.d
        de = self.e_dot(mu)
        dbeta = mu[:, 1] - lead[:, 5]
        cb, sb = np.cos(self.beta), np.sin(self.beta)
        alpha, omega = lead[:, 7], lead[:, 5]
        zero = np.zeros_like(alpha)
        dQ = _matrices(zero, alpha, -alpha, zero)
        dZ = dbeta[:, None, None] * _matrices(sb, d * cb, -cb, d * sb)
        ls, dls, ddls = self.l_star, self.dl_star, self.ddl_star
        dPsi = np.column_stack([
            lead[:, 6] - alpha * ls[:, 1] - omega * dls[:, 1] + ddls[:, 0],
            alpha * ls[:, 0] + omega * dls[:, 0] + ddls[:, 1],
        ])
        return matvec(dQ, self.e) + matvec(self.Q, de) + matvec(dZ, mu) + dPsi + kappa * de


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

    command_width = 2

    @classmethod
    def stackable(cls, laws: Sequence[Controller]) -> bool:
        """Robots of different variants or node counts run each alone: one block cannot mix them
        (one command kind, one network shape)."""
        return len({law.gains["variant"] for law in laws}) == 1 and len({len(law.gains["centres"]) for law in laws}) == 1

    @property
    def rbf_weights(self) -> np.ndarray:
        """(2, n_nodes) this robot's RBF weights C_i (the robot run alone, as a block of one)."""
        return cast(RBFDSMCOmni, self._alone()).rbf.weights[0]  # a block of this class

    def setup(self) -> None:
        """One RBF network, PI integral and filter per row, of one variant."""
        laws = self.members
        variant = laws[0].gains["variant"]
        if variant not in ("A", "B"):
            raise ValueError(f"{laws[0].name}: variant must be 'A' or 'B', not {variant!r}")
        self.variant_a = variant == "A"
        self.command_kind = "wrench" if self.variant_a else "velocity"
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.period = np.array([law.control_period for law in laws])
        k_e, kappa, self.v_max, self.boundary_layer = gain_rows(laws, "k_e", "kappa", "v_max", "boundary_layer")
        self.k_e, self.kappa = k_e[:, None], kappa[:, None]
        # each robot's scalars as its own law computed them (Python floats, then stacked)
        self.filter = np.array([law.control_period / (law.gains["tau_f"] + law.control_period) for law in laws])
        self.u_hold = np.array([_u_hold(law.gains) for law in laws])[:, None]
        self.m_bar = np.array([[law.params.mass_effective, law.params.inertia_effective] for law in laws])
        self.holonomic = np.array([law.params.holonomic for law in laws])
        self.md = np.array([law.params.mass * law.params.com_offset for law in laws])
        self.phi = [(float(law.gains["phi_x"]), float(law.gains["phi_y"])) for law in laws]
        self._ready = False

    def reset_rows(self, obs: BatchObservation) -> None:
        n, laws = len(obs.own), self.members
        self.rbf = RBFSwitchingGain(
            2, [law.gains["centres"] for law in laws], *(
                [law.gains[k] for law in laws] for k in ("width", "rate", "initial_weight", "weight_bound", "leakage")
            ),
        )
        self.integral = np.zeros((n, 2))
        self.mu_c_prev: np.ndarray | None = None
        self.dmu_c = np.zeros((n, 2))
        self.mu = np.column_stack([obs.own[:, 3], obs.own[:, 5]])
        seen = obs.per_robot() if obs.per_robot is not None else [None] * n
        self.discs: list[tuple[AvoidanceDisc, ...]] = [
            () if o is None else avoidance_discs(o.obstacles, law.params, law.gains, extra=law.params.lookahead)
            for law, o in zip(laws, seen, strict=True)
        ]
        self._ready = True

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if not self._ready:
            self.reset_rows(obs)
        assert obs.leader is not None and obs.slots is not None  # a follower group always gets these
        model = OffsetModel(obs.leader, obs.own, obs.slots, self.d)
        e_mod = self._modified_error(obs.own, model)
        surface, values = self._variant_a(obs.own, model, e_mod) if self.variant_a else self._variant_b(model, e_mod)
        self.surface, self.e = surface, model.e
        return values

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        u, sigma, e = self.surface, self.sigma, self.e
        return {"U1": u[:, 0], "U2": u[:, 1], "sigma1": sigma[:, 0], "sigma2": sigma[:, 1],
                "weight_norm": self.rbf.weight_norm, "e1": e[:, 0], "e2": e[:, 1], "in_band": self.banded.astype(float)}

    def _modified_error(self, own: np.ndarray, model: OffsetModel) -> np.ndarray:
        """e' = e - R_q^T grad f at P (radii enlarged by d so the centre keeps r_c), row by row for
        the rows near an obstacle, which also keep R_q^T grad f and R_q^T H for Variant B (it needs
        d/dt(R_q^T grad f) = -omega_q S R_q^T grad f + R_q^T H dP/dt)."""
        e_mod = model.e
        self.banded = np.zeros(len(own), bool)
        self.terms: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for j, discs in enumerate(self.discs):
            if not discs:
                continue
            d, phi = self.d[j], self.phi[j]
            big_p = np.array([own[j, 0] + d * np.cos(own[j, 2]), own[j, 1] + d * np.sin(own[j, 2])])
            if not in_band(big_p, discs, phi):
                continue
            grad, _ = total_gradient(big_p, discs, phi)
            r_t = rot(model.leader[j, 2]).T
            term = r_t @ grad
            self.terms[j] = (term, r_t @ total_hessian(big_p, discs, phi))
            e_mod = e_mod.copy() if e_mod is model.e else e_mod
            e_mod[j] = model.e[j] - term
            self.banded[j] = True
        return e_mod

    def _switching(self, surface: np.ndarray) -> np.ndarray:
        """sigma (.) switch(U), then one adaptation step of the weights."""
        self.sigma = self.rbf.gain(surface)
        out = self.sigma * switch_rows(surface, self.boundary_layer)
        self.rbf.update(surface, self.period)
        return out

    def _variant_a(self, own: np.ndarray, model: OffsetModel, e_mod: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dt = self.period[:, None]
        # Z mu_c = -R_q^T dP/dt: |Z mu_c| is the speed asked of the look-ahead point. Capping it
        # (direction kept) bounds e_c near the steep barrier of eq. 7, so the PI surface cannot
        # wind up beyond the RBF nodes, where sigma would vanish (docs/seed000.md §2.5).
        z = matvec(-model.Q, model.e) - model.Psi - self.k_e * e_mod
        speed = np.linalg.norm(z, axis=1)
        over = speed > self.v_max
        z = np.where(over[:, None], z * (self.v_max / np.where(over, speed, 1.0))[:, None], z)
        mu_c = matvec(model.Z_inv, z)
        # Filtered backward difference of mu_c: no leader acceleration is needed.
        raw = np.zeros_like(mu_c) if self.mu_c_prev is None else (mu_c - self.mu_c_prev) / dt
        self.dmu_c = self.dmu_c + self.filter[:, None] * (raw - self.dmu_c)
        self.mu_c_prev = mu_c
        e_c = mu_c - np.column_stack([own[:, 3], own[:, 5]])
        surface = e_c + self.kappa * self.integral
        # Conditional integration: beyond the node span the RBF activations vanish and sigma with
        # them, so a wound-up surface would stay there; holding the integral lets kappa e_c bring
        # U back, where sigma works again (docs/seed000.md §2.3).
        self.integral = self.integral + np.where(np.abs(surface) <= self.u_hold, e_c, 0.0) * dt
        accel = self.dmu_c + self.kappa * e_c + self._switching(surface)
        u, w, omega = own[:, 3], own[:, 4], own[:, 5]
        # omega**2 with an exponent array: libm's pow, as a float's `**` (`arr ** 2` is arr * arr)
        omega_sq = np.power(omega, np.full_like(omega, 2.0))
        n_bar = np.where(self.holonomic[:, None],
                         np.column_stack([-self.m_bar[:, 0] * omega * w, np.zeros_like(w)]),
                         np.column_stack([-self.md * omega_sq, self.md * u * omega]))
        return surface, self.m_bar * accel + n_bar

    def _variant_b(self, model: OffsetModel, e_mod: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kappa, mu = self.kappa, self.mu
        surface = model.e_dot(mu) + kappa * e_mod
        drift = model.drift(mu, kappa)
        for j, (term, r_h) in self.terms.items():
            own = model.own[j]
            p_dot = rot(own[2]) @ np.array([mu[j, 0], own[4] + self.d[j] * mu[j, 1]])
            term_dot = -model.leader[j, 5] * np.array([-term[1], term[0]]) + r_h @ p_dot
            drift[j] = drift[j] - kappa[j, 0] * term_dot
        dmu = matvec(model.Z_inv, -drift - self._switching(surface))
        self.mu = mu + dmu * self.period[:, None]
        return surface, self.mu.copy()


def _u_hold(gains: dict) -> float:
    """|U| beyond which the PI integral is held: the node span plus two widths, unless set."""
    hold = gains["u_hold"]
    return float(np.max(np.abs(gains["centres"])) + 2.0 * gains["width"]) if hold is None else float(hold)
