"""Second-order l-psi dynamics: l-psi_ddot = G u_j + L u_i + F (seed 002 eq. 6; docs/models.md §1.2).

u_j = (a_j, beta_j) and u_i = (a_i, beta_i) are the follower's and the leader's forward and yaw
accelerations. Differentiating the l-psi kinematics of `geometry.l_psi_rates` once more gives,
with gamma = theta_i + psi - theta_j and gamma_dot = omega_i + psi_dot - omega_j (derivation in
docs/seed002.md §1):

    G = [[cos g, d sin g], [-sin g / l, d cos g / l]]        det G = d / l
    L = [[-cos psi, 0], [sin psi / l, -1]]
    F1 = (-v_j sin g + d w_j cos g) gamma_dot + v_i sin psi psi_dot
    F2 = [v_i cos psi psi_dot - (v_j cos g + d w_j sin g) gamma_dot] / l - (l_dot / l)(psi_dot + w_i)

Also here: the followers' errors in the l-psi channels, shared by the seed 002 sliding-mode laws. Every
function works on the rows of a group of robots (row j for robot j, no sums across rows), so a robot's
numbers never depend on the others in its group; G, L and F also take the floats of one pair.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from formation_mj.control.base import BatchObservation, RobotState
from formation_mj.control.geometry import LPsi, l_psi_rates, wrap

if TYPE_CHECKING:
    from formation_mj.control.base import Controller


class LPsiState(NamedTuple):
    """Separation, bearing, gamma and the rates l_dot, psi_dot of leader-follower pairs: floats for one
    pair, (n,) arrays for the rows of a `BatchObservation`."""

    l: float | np.ndarray
    psi: float | np.ndarray
    gamma: float | np.ndarray
    l_dot: float | np.ndarray
    psi_dot: float | np.ndarray


class SecondOrderTerms(NamedTuple):
    """G (2, 2), L (2, 2) and F (2,) of l-psi_ddot = G u_j + L u_i + F."""

    G: np.ndarray
    L: np.ndarray
    F: np.ndarray


class FormationError(NamedTuple):
    """The followers' l-psi states and their errors from their slots, row j for robot j.

    Attributes:
        state: the measured l-psi states, (n,) each.
        e: (n, 2) (l - l_d, wrap(psi - psi_d)).
        e_dot: (n, 2) (l_dot - dl_d, psi_dot - dpsi_d).
    """

    state: LPsiState
    e: np.ndarray
    e_dot: np.ndarray


def lpsi_rows(leader: np.ndarray, own: np.ndarray, d: float | np.ndarray) -> LPsiState:
    """l, psi, gamma and their measured rates of n pairs from (n, 8) state rows (`STATE_COLUMNS`).

    Args:
        leader, own: the leaders' and the followers' rows; the unicycle velocities (u, omega) are used.
        d: the followers' look-ahead distances, () or (n,).
    """
    ti, tj = leader[:, 2], own[:, 2]
    px = own[:, 0] + d * np.cos(tj) - leader[:, 0]
    py = own[:, 1] + d * np.sin(tj) - leader[:, 1]
    psi = wrap(np.arctan2(py, px) - ti)
    # math.hypot, as `geometry.l_psi`: np.hypot differs from it by an ulp on some inputs
    l = np.array([math.hypot(x, y) for x, y in zip(px.tolist(), py.tolist(), strict=True)])
    gamma = wrap(ti + psi - tj)
    l_dot, psi_dot = l_psi_rates(LPsi(l, psi, gamma), leader[:, 3], leader[:, 5], own[:, 3], own[:, 5], d)
    return LPsiState(l, psi, gamma, l_dot, psi_dot)


def lpsi_state(leader: RobotState, follower: RobotState, d: float) -> LPsiState:
    """`lpsi_rows` of one pair of measured states, as floats."""
    row = lambda s: np.array([[s.x, s.y, s.theta, s.u, s.w, s.omega, s.a, s.alpha]])  # noqa: E731 (STATE_COLUMNS)
    return LPsiState(*(float(np.asarray(v)[0]) for v in lpsi_rows(row(leader), row(follower), d)))


def _two_by_two(a: float | np.ndarray, b: float | np.ndarray, c: float | np.ndarray, e: float | np.ndarray) -> np.ndarray:
    """[[a, b], [c, e]] over the entries' common leading shape: (2, 2) for floats, (n, 2, 2) for (n,)."""
    a, b, c, e = np.broadcast_arrays(a, b, c, e)
    out = np.empty((*a.shape, 2, 2))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = a, b, c, e
    return out


def input_matrix(state: LPsiState, d: float | np.ndarray) -> np.ndarray:
    """G (2, 2), or (n, 2, 2) for rows: how the follower's (a_j, beta_j) enter (l_ddot, psi_ddot);
    nonsingular for d, l > 0."""
    c, s = np.cos(state.gamma), np.sin(state.gamma)
    return _two_by_two(c, d * s, -s / state.l, d * c / state.l)


def input_matrix_inverse(state: LPsiState, d: float | np.ndarray) -> np.ndarray:
    """G^-1 (2, 2) or (n, 2, 2) in closed form, [[cos g, -l sin g], [sin g / d, l cos g / d]]."""
    c, s = np.cos(state.gamma), np.sin(state.gamma)
    return _two_by_two(c, -state.l * s, s / d, state.l * c / d)


def leader_matrix(state: LPsiState) -> np.ndarray:
    """L (2, 2) or (n, 2, 2): how the leader's (a_i, beta_i) enter (l_ddot, psi_ddot)."""
    c, s = np.cos(state.psi), np.sin(state.psi)
    return _two_by_two(-c, 0.0, s / state.l, -1.0)


def drift(state: LPsiState, v_i: float | np.ndarray, w_i: float | np.ndarray, v_j: float | np.ndarray,
          w_j: float | np.ndarray, d: float | np.ndarray) -> np.ndarray:
    """F (2,), or (n, 2) for rows: the velocity-product terms of (l_ddot, psi_ddot)."""
    l, psi, g, l_dot, psi_dot = state
    cg, sg, cp, sp = np.cos(g), np.sin(g), np.cos(psi), np.sin(psi)
    g_dot = w_i + psi_dot - w_j
    f1 = (-v_j * sg + d * w_j * cg) * g_dot + v_i * sp * psi_dot
    f2 = (v_i * cp * psi_dot - (v_j * cg + d * w_j * sg) * g_dot) / l - l_dot / l * (psi_dot + w_i)
    return np.stack([f1, f2], axis=-1)


def second_order_terms(leader: RobotState, follower: RobotState, d: float) -> SecondOrderTerms:
    """G, L and F at the measured states of a leader-follower pair."""
    st = lpsi_state(leader, follower, d)
    return SecondOrderTerms(
        input_matrix(st, d), leader_matrix(st), drift(st, leader.u, leader.omega, follower.u, follower.omega, d)
    )


def formation_error(obs: BatchObservation, d: np.ndarray) -> FormationError:
    """The followers' l-psi errors from their slots (`obs.slots`), rates from measured velocities.

    Args:
        obs: the group's observation, row j for robot j.
        d: (n,) the followers' look-ahead distances.
    """
    slot = obs.slots
    assert slot is not None and obs.leader is not None  # a follower group's observation has both
    st = lpsi_rows(obs.leader, obs.own, d)
    e = np.column_stack([st.l - slot[:, 0], wrap(st.psi - slot[:, 1])])
    e_dot = np.column_stack([st.l_dot - slot[:, 2], st.psi_dot - slot[:, 3]])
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


def channel_gains(laws: Sequence[Controller], name: str) -> np.ndarray:
    """(n, 2) the per-channel gain `name` of each law, row j for laws[j]."""
    return np.array([channel_gain(law.gains[name]) for law in laws])
