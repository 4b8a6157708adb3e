"""Sliding-mode leader-follower law of seed 001 (Gao, Huang, Wan & Liu 2010, eq. 3-9; docs/models.md §3.2-3.3).

e = l* - l on the leader-frame offset of the look-ahead point N = p + d1 e(theta), s = e_dot + k e,
(v_dot_j, w_dot_j) = A^-1 [-h - G switch(s)], so that s_dot = -G sgn(s); the drift h is the complete
s_dot - A (v_dot_j, w_dot_j), derived in docs/trackers.md.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, FormationSlot, Observation
from formation_mj.control.gains import GainRange, non_negative, positive
from formation_mj.control.geometry import leader_frame_offset, wrap
from formation_mj.control.registry import register_controller
from formation_mj.control.switching import switch
from formation_mj.kinds import CAR_LIKE, UNICYCLE


def slot_offset_derivatives(slot: FormationSlot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """l*, dl*/dt and d2l*/dt2 of l* = l_d e(psi_d), taking l_d and psi_d with zero second derivatives."""
    c, s = np.cos(slot.psi_d), np.sin(slot.psi_d)
    e, e_perp = np.array([c, s]), np.array([-s, c])
    dl, dpsi = slot.dl_d, slot.dpsi_d
    return (
        slot.l_d * e,
        dl * e + slot.l_d * dpsi * e_perp,
        2.0 * dl * dpsi * e_perp - slot.l_d * dpsi**2 * e,
    )


def input_matrix(beta: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """A = de_dot/d(v_j, w_j) of the leader-frame offset model (docs/models.md §1.1) and its inverse; det A = d."""
    c, s = np.cos(beta), np.sin(beta)
    return np.array([[-c, d * s], [-s, -d * c]]), np.array([[-c, -s], [s / d, -c / d]])


@register_controller()
class GaoSMC(Controller):
    name = "gao_smc"
    role = "follower"
    source = "seed 001 eq. 3-9 (Gao, Huang, Wan & Liu, AICI 2010); docs/models.md §3.2-3.3"
    description = "acceleration-level sliding mode on leader-frame offsets; s reaches 0 in |s(0)|/f"
    kinds = (UNICYCLE, CAR_LIKE)
    defaults: ClassVar[dict[str, Any]] = {"k1": 12.0, "k2": 12.0, "f1": 0.5, "f2": 0.5, "boundary_layer": 0.0}
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        "k1": positive("s_i = e_dot_i + k_i e_i slides to e_i = 0 only for k_i > 0"),
        "k2": positive("s_i = e_dot_i + k_i e_i slides to e_i = 0 only for k_i > 0"),
        "f1": positive("reaching law s_dot = -f sgn(s): s reaches 0 in |s(0)|/f only for f > 0"),
        "f2": positive("reaching law s_dot = -f sgn(s): s reaches 0 in |s(0)|/f only for f > 0"),
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
    }
    signals = ("s1", "s2", "e1", "e2")

    def step(self, obs: Observation) -> Command:
        own, lead, g = obs.own, obs.leader, self.gains
        d = self.params.lookahead
        l_star, dl_star, ddl_star = slot_offset_derivatives(obs.goal)
        l = leader_frame_offset(np.array([lead.x, lead.y, lead.theta]), np.array([own.x, own.y, own.theta]), d)
        e = l_star - l
        beta = float(wrap(own.theta - lead.theta))
        v_i, w_i, dv_i, dw_i = lead.u, lead.omega, lead.a, lead.alpha
        v_j, w_j = own.u, own.omega
        a, a_inv = input_matrix(beta, d)
        # e_dot from the model, Q e + A mu + Psi (docs/models.md §1.1), so no differentiation of measured positions.
        e_dot = np.array([w_i * e[1], -w_i * e[0]]) + a @ np.array([v_j, w_j])
        e_dot += np.array([v_i - w_i * l_star[1] + dl_star[0], w_i * l_star[0] + dl_star[1]])
        k = np.array([g["k1"], g["k2"]])
        s = e_dot + k * e
        beta_dot = w_j - w_i
        # h = s_dot - A mu_dot: differentiate e_dot holding mu_dot out (derivation in docs/trackers.md).
        h = np.array(
            [
                dw_i * e[1] + w_i * e_dot[1] - dw_i * l_star[1] - w_i * dl_star[1] + dv_i + ddl_star[0],
                -dw_i * e[0] - w_i * e_dot[0] + dw_i * l_star[0] + w_i * dl_star[0] + ddl_star[1],
            ]
        )
        c, sn = np.cos(beta), np.sin(beta)
        h += np.array([v_j * sn + d * w_j * c, -v_j * c + d * w_j * sn]) * beta_dot
        h += k * e_dot
        gain = np.array([g["f1"], g["f2"]])
        mu_dot = a_inv @ (-h - gain * switch(s, g["boundary_layer"]))
        self._diag = {"s1": s[0], "s2": s[1], "e1": e[0], "e2": e[1]}
        return Command("acceleration", mu_dot)

    def diagnostics(self) -> dict[str, float]:
        return dict(getattr(self, "_diag", dict.fromkeys(self.signals, np.nan)))
