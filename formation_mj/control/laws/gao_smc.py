"""Sliding-mode leader-follower law of seed 001 (Gao, Huang, Wan & Liu 2010, eq. 3-9; docs/models.md §3.2-3.3).

e = l* - l on the leader-frame offset of the look-ahead point N = p + d1 e(theta), s = e_dot + k e,
(v_dot_j, w_dot_j) = A^-1 [-h - G switch(s)], so that s_dot = -G sgn(s); the drift h is the complete
s_dot - A (v_dot_j, w_dot_j), derived in docs/trackers.md.
One implementation on arrays serves every follower of the law at once (`step_rows`);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, non_negative, positive, rate
from formation_mj.control.geometry import leader_frame_offset, pow2, wrap
from formation_mj.control.switching import switch
from formation_mj.kinds import CAR_LIKE, UNICYCLE


def slot_offset_derivatives(slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """l*, dl*/dt and d2l*/dt2, each (n, 2), of l* = l_d e(psi_d) for (n, 4) slot rows
    (l_d, psi_d, dl_d, dpsi_d), taking l_d and psi_d with zero second derivatives."""
    l_d, psi_d, dl, dpsi = slots.T
    c, s = np.cos(psi_d), np.sin(psi_d)
    e, e_perp = np.column_stack([c, s]), np.column_stack([-s, c])
    dpsi_sq = pow2(dpsi)  # as a float's dpsi ** 2
    return (
        l_d[:, None] * e,
        dl[:, None] * e + (l_d * dpsi)[:, None] * e_perp,
        (2.0 * dl * dpsi)[:, None] * e_perp - (l_d * dpsi_sq)[:, None] * e,
    )


def input_matrix(beta: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A = de_dot/d(v_j, w_j) of the leader-frame offset model (docs/models.md §1.1) and its inverse,
    each (n, 2, 2) for (n,) beta and d; det A = d."""
    c, s = np.cos(beta), np.sin(beta)
    return _matrices(-c, d * s, -s, -d * c), _matrices(-c, -s, s / d, -c / d)


def _matrices(a11: np.ndarray, a12: np.ndarray, a21: np.ndarray, a22: np.ndarray) -> np.ndarray:
    """(n, 2, 2) C-ordered, so that `@` on a row takes the path of a robot's own 2 x 2 product."""
    return np.stack([np.column_stack([a11, a12]), np.column_stack([a21, a22])], axis=1)


def _times(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise m @ v of (n, 2, 2) and (n, 2): a stacked `@`, not hand-written sums (those round differently)."""
    return (m @ np.ascontiguousarray(v)[:, :, None])[:, :, 0]


def switch_rows(s: np.ndarray, boundary_layer: np.ndarray) -> np.ndarray:
    """`switch` of (n, m) surfaces with each row's own boundary layer (n,): sgn or sat(s / phi)."""
    if np.any(boundary_layer < 0.0):
        raise ValueError(f"boundary_layer must be >= 0, not {boundary_layer.min()}")
    layer = (boundary_layer > 0.0)[:, None]
    # switch(s / phi, 1.0) is sat(s / phi) exactly (a division by 1.0 is exact)
    return np.where(layer, switch(s / np.where(layer, boundary_layer[:, None], 1.0), 1.0), switch(s))


@register_controller()
class GaoSMC(Controller):
    name = "gao_smc"
    role = "follower"
    source = "seed 001 eq. 3-9 (Gao, Huang, Wan & Liu, AICI 2010); docs/models.md §3.2-3.3"
    description = "acceleration-level sliding mode on leader-frame offsets; s reaches 0 in |s(0)|/f"
    kinds = (UNICYCLE, CAR_LIKE)
    defaults: ClassVar[dict[str, Any]] = {"k1": 12.0, "k2": 12.0, "f1": 0.5, "f2": 0.5, "boundary_layer": 0.0}
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        "k1": rate("s_i = e_dot_i + k_i e_i slides to e_i = 0 only for k_i > 0"),
        "k2": rate("s_i = e_dot_i + k_i e_i slides to e_i = 0 only for k_i > 0"),
        "f1": positive("reaching law s_dot = -f sgn(s): s reaches 0 in |s(0)|/f only for f > 0"),
        "f2": positive("reaching law s_dot = -f sgn(s): s reaches 0 in |s(0)|/f only for f > 0"),
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
    }
    signals = ("s1", "s2", "e1", "e2")

    command_kind = "acceleration"

    def setup(self) -> None:
        laws = self.members
        gain = lambda *keys: np.array([[law.gains[k] for k in keys] for law in laws], float)  # noqa: E731
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.k, self.f = gain("k1", "k2"), gain("f1", "f2")
        self.boundary_layer = gain("boundary_layer")[:, 0]
        self.s = self.e = np.full((len(laws), 2), np.nan)

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        own, lead, d, k = obs.own, obs.leader, self.d, self.k
        assert lead is not None and obs.slots is not None  # a follower group always gets its leaders' rows and slots
        l_star, dl_star, ddl_star = slot_offset_derivatives(obs.slots)
        e = l_star - leader_frame_offset(lead[:, :3], own[:, :3], d)
        beta = wrap(own[:, 2] - lead[:, 2])
        v_i, w_i, dv_i, dw_i = lead[:, 3], lead[:, 5], lead[:, 6], lead[:, 7]
        v_j, w_j = own[:, 3], own[:, 5]
        a, a_inv = input_matrix(beta, d)
        # e_dot from the model, Q e + A mu + Psi (docs/models.md §1.1), so no differentiation of measured positions.
        e_dot = np.column_stack([w_i * e[:, 1], -w_i * e[:, 0]]) + _times(a, np.column_stack([v_j, w_j]))
        e_dot += np.column_stack([v_i - w_i * l_star[:, 1] + dl_star[:, 0], w_i * l_star[:, 0] + dl_star[:, 1]])
        s = e_dot + k * e
        beta_dot = w_j - w_i
        # h = s_dot - A mu_dot: differentiate e_dot holding mu_dot out (derivation in docs/trackers.md).
        h = np.column_stack([
            dw_i * e[:, 1] + w_i * e_dot[:, 1] - dw_i * l_star[:, 1] - w_i * dl_star[:, 1] + dv_i + ddl_star[:, 0],
            -dw_i * e[:, 0] - w_i * e_dot[:, 0] + dw_i * l_star[:, 0] + w_i * dl_star[:, 0] + ddl_star[:, 1],
        ])
        c, sn = np.cos(beta), np.sin(beta)
        h += np.column_stack([v_j * sn + d * w_j * c, -v_j * c + d * w_j * sn]) * beta_dot[:, None]
        h += k * e_dot
        self.s, self.e = s, e
        return _times(a_inv, -h - self.f * switch_rows(s, self.boundary_layer))

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"s1": self.s[:, 0], "s2": self.s[:, 1], "e1": self.e[:, 0], "e2": self.e[:, 1]}
