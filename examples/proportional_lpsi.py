"""A user's own follower law: proportional l-psi feedback, registered as `proportional_lpsi`.

The input matrix is that of seed 004 eq. 23-27 (Desai, Ostrowski & Kumar 2001; Das et al. 2002),
as in formation_mj/control/laws/l_psi_fl.py. With gamma = theta_L + psi - theta_F the follower's
(v, omega) move the look-ahead point P = p + d e(theta) as

    l_dot     = a - v_L cos(psi),                 a = v cos(gamma) + d omega sin(gamma)
    l psi_dot = b + v_L sin(psi) - l omega_L,     b = d omega cos(gamma) - v sin(gamma)

so v = a cos(gamma) - b sin(gamma), omega = (a sin(gamma) + b cos(gamma)) / d. This law takes
a = k_l (l_d - l) and b = l k_psi wrap(psi_d - psi): proportional feedback only, none of the
leader's velocity fed forward. Behind a leader driving straight at v_L (psi_d = pi) it settles
at l = l_d + v_L / k_l, psi = pi: the price of dropping the feed-forward (tests/test_api_examples.py
checks exactly that).

    formation-mj run scenarios/triangle_line.toml --plugin examples/proportional_lpsi.py \\
        --controller follower=proportional_lpsi
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from formation_mj.api import (
    OMNIDIRECTIONAL,
    UNICYCLE,
    Command,
    Controller,
    Observation,
    l_psi,
    register_controller,
    wrap,
)


def proportional_lpsi(leader_pose: np.ndarray, follower_pose: np.ndarray, l_d: float, psi_d: float, d: float,
                      k_l: float, k_psi: float) -> np.ndarray:
    """(v, omega) of the proportional l-psi law for one follower.

    Args:
        leader_pose, follower_pose: (x, y, theta) [m, m, rad].
        l_d, psi_d: the desired separation [m] and bearing [rad] (README "The psi convention").
        d: the follower's look-ahead distance [m].
        k_l, k_psi: proportional gains on the separation and bearing errors [1/s].
    """
    l, psi, g = l_psi(leader_pose, follower_pose, d)
    a = k_l * (l_d - l)
    b = l * k_psi * wrap(psi_d - psi)
    return np.array([a * np.cos(g) - b * np.sin(g), (a * np.sin(g) + b * np.cos(g)) / d])


@register_controller("proportional_lpsi")
class ProportionalLPsi(Controller):
    """Proportional l-psi feedback without leader feed-forward (example law)."""

    role = "follower"
    source = "example: seed 004 eq. 23-27 input matrix (Desai/Das), proportional feedback, no feed-forward"
    description = "proportional l-psi feedback without feed-forward; lags v_L / k_l behind a straight leader"
    kinds = (UNICYCLE, OMNIDIRECTIONAL)  # Campion kinds it drives: differential drive and omni robots
    defaults: ClassVar[dict[str, float]] = {"k_l": 2.0, "k_psi": 2.0}  # [1/s]: decay rates, leader at rest
    signals = ("l", "psi")

    def reset(self, obs: Observation) -> None:
        # state between steps lives on the instance: here only what diagnostics() reports
        self._l = self._psi = float("nan")

    def step(self, obs: Observation) -> Command:
        lead, own, slot = obs.leader, obs.own, obs.goal
        leader_pose = np.array([lead.x, lead.y, lead.theta])
        own_pose = np.array([own.x, own.y, own.theta])
        d = self.params.lookahead
        self._l, self._psi, _ = l_psi(leader_pose, own_pose, d)
        values = proportional_lpsi(leader_pose, own_pose, slot.l_d, slot.psi_d, d, self.gains["k_l"],
                                   self.gains["k_psi"])
        return Command("velocity", values)

    def diagnostics(self) -> dict[str, float]:
        return {"l": self._l, "psi": self._psi}
