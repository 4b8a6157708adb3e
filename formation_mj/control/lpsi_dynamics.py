"""Second-order l-psi dynamics: l-psi_ddot = G u_j + L u_i + F (seed 002 eq. 6; docs/models.md §1.2).

u_j = (a_j, beta_j) and u_i = (a_i, beta_i) are the follower's and the leader's forward and yaw
accelerations. Differentiating the l-psi kinematics of `geometry.l_psi_rates` once more gives,
with gamma = theta_i + psi - theta_j and gamma_dot = omega_i + psi_dot - omega_j (derivation in
docs/seed002.md §1):

    G = [[cos g, d sin g], [-sin g / l, d cos g / l]]        det G = d / l
    L = [[-cos psi, 0], [sin psi / l, -1]]
    F1 = (-v_j sin g + d w_j cos g) gamma_dot + v_i sin psi psi_dot
    F2 = [v_i cos psi psi_dot - (v_j cos g + d w_j sin g) gamma_dot] / l - (l_dot / l)(psi_dot + w_i)

Also here: the follower's error in the l-psi channels, shared by the seed 002 sliding-mode laws.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from formation_mj.control.base import FormationSlot, Observation, RobotState
from formation_mj.control.geometry import l_psi, l_psi_rates, wrap


class LPsiState(NamedTuple):
    """Separation, bearing, gamma and the rates l_dot, psi_dot of one leader-follower pair."""

    l: float
    psi: float
    gamma: float
    l_dot: float
    psi_dot: float


class SecondOrderTerms(NamedTuple):
    """G (2, 2), L (2, 2) and F (2,) of l-psi_ddot = G u_j + L u_i + F."""

    G: np.ndarray
    L: np.ndarray
    F: np.ndarray


class FormationError(NamedTuple):
    """A follower's l-psi state and its errors from the slot.

    Attributes:
        state: the measured l-psi state.
        e: (2,) (l - l_d, wrap(psi - psi_d)).
        e_dot: (2,) (l_dot - dl_d, psi_dot - dpsi_d).
    """

    state: LPsiState
    e: np.ndarray
    e_dot: np.ndarray


def lpsi_state(leader: RobotState, follower: RobotState, d: float) -> LPsiState:
    """l, psi, gamma and their measured rates from the two robots' poses and velocities.

    Args:
        leader, follower: measured states; the unicycle velocities (u, omega) are used.
        d: the follower's look-ahead distance.
    """
    lp = l_psi(np.array([leader.x, leader.y, leader.theta]), np.array([follower.x, follower.y, follower.theta]), d)
    l_dot, psi_dot = l_psi_rates(lp, leader.u, leader.omega, follower.u, follower.omega, d)
    return LPsiState(lp.l, lp.psi, lp.gamma, l_dot, psi_dot)


def input_matrix(state: LPsiState, d: float) -> np.ndarray:
    """G (2, 2): how the follower's (a_j, beta_j) enter (l_ddot, psi_ddot); nonsingular for d, l > 0."""
    c, s = np.cos(state.gamma), np.sin(state.gamma)
    return np.array([[c, d * s], [-s / state.l, d * c / state.l]])


def input_matrix_inverse(state: LPsiState, d: float) -> np.ndarray:
    """G^-1 (2, 2) in closed form, [[cos g, -l sin g], [sin g / d, l cos g / d]]."""
    c, s = np.cos(state.gamma), np.sin(state.gamma)
    return np.array([[c, -state.l * s], [s / d, state.l * c / d]])


def leader_matrix(state: LPsiState) -> np.ndarray:
    """L (2, 2): how the leader's (a_i, beta_i) enter (l_ddot, psi_ddot)."""
    c, s = np.cos(state.psi), np.sin(state.psi)
    return np.array([[-c, 0.0], [s / state.l, -1.0]])


def drift(state: LPsiState, v_i: float, w_i: float, v_j: float, w_j: float, d: float) -> np.ndarray:
    """F (2,): the velocity-product terms of (l_ddot, psi_ddot)."""
    l, psi, g, l_dot, psi_dot = state
    cg, sg, cp, sp = np.cos(g), np.sin(g), np.cos(psi), np.sin(psi)
    g_dot = w_i + psi_dot - w_j
    f1 = (-v_j * sg + d * w_j * cg) * g_dot + v_i * sp * psi_dot
    f2 = (v_i * cp * psi_dot - (v_j * cg + d * w_j * sg) * g_dot) / l - l_dot / l * (psi_dot + w_i)
    return np.array([f1, f2])


def second_order_terms(leader: RobotState, follower: RobotState, d: float) -> SecondOrderTerms:
    """G, L and F at the measured states of a leader-follower pair."""
    st = lpsi_state(leader, follower, d)
    return SecondOrderTerms(
        input_matrix(st, d), leader_matrix(st), drift(st, leader.u, leader.omega, follower.u, follower.omega, d)
    )


def formation_error(obs: Observation, d: float) -> FormationError:
    """The follower's l-psi errors from its `FormationSlot` goal, rates from measured velocities."""
    slot: FormationSlot = obs.goal
    st = lpsi_state(obs.leader, obs.own, d)
    e = np.array([st.l - slot.l_d, float(wrap(st.psi - slot.psi_d))])
    e_dot = np.array([st.l_dot - slot.dl_d, st.psi_dot - slot.dpsi_d])
    return FormationError(st, e, e_dot)


def channel_gain(value: float | Sequence[float]) -> np.ndarray:
    """A per-channel gain (2,) from a scalar (both channels) or a pair (l channel, psi channel).

    Diagonal gain matrices such as J = diag(2, 2) are written in a gain table as 2.0 or [2.0, 2.0].

    Raises:
        ValueError: if `value` is neither a scalar nor two numbers.
    """
    g = np.asarray(value, dtype=float)
    if g.shape == ():
        return np.full(2, float(g))
    if g.shape != (2,):
        raise ValueError(f"a channel gain is a scalar or [l, psi] pair, got shape {g.shape}")
    return g.copy()
