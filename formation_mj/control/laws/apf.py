"""Artificial-potential-field follower, seed 000's first baseline (§3 text; formula: docs/models.md §2.5 [T]).

The look-ahead point P is attracted to its slot with slot-velocity feed-forward and repelled
from obstacles and other robots by the Khatib term k_rep (1/rho - 1/rho_0) rho^-2 grad rho.
Also holds the helpers shared by the holonomic baselines: the slot's position and velocity
from the received leader state, and the map of a desired P velocity onto a body command. One
implementation on arrays serves every follower of the law at once (`step_rows`); a robot's own
`step` is its block of one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, FormationSlot, Obstacle
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import gain_rows, non_negative, positive
from formation_mj.control.geometry import matvec, pair, pow2, rotations, wrap
from formation_mj.control.obstacles import obstacle_radius
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE


def norms(v: np.ndarray) -> np.ndarray:
    """|v| of (..., 2) rows, as `np.linalg.norm` of each row."""
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def offsets(slots: np.ndarray) -> np.ndarray:
    """l* = l_d e(psi_d) of (..., 4) slot rows (l_d, psi_d, dl_d, dpsi_d): (..., 2)."""
    return pair(slots[..., 0] * np.cos(slots[..., 1]), slots[..., 0] * np.sin(slots[..., 1]))


def lookahead_points(rows: np.ndarray, d: np.ndarray) -> np.ndarray:
    """P = p + d e(theta) of (..., 8) state rows, d of shape () or broadcasting to (...,): (..., 2)."""
    return pair(rows[..., 0] + d * np.cos(rows[..., 2]), rows[..., 1] + d * np.sin(rows[..., 2]))


def slot_states(leader: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The slots s = p_q + R(theta_q) l* and their world velocities, (n, 2) each, from (n, 8) leader
    rows and (n, 4) slots.

    ds/dt = R_q (u_q, w_q) + omega_q R_q (-l*_Y, l*_X) + R_q dl*/dt, with the leader's lateral
    velocity w_q kept so an omni leader's sideways motion is fed forward too.
    """
    r = rotations(leader[:, 2])
    off = offsets(slots)
    c, s = np.cos(slots[:, 1]), np.sin(slots[:, 1])
    d_off = slots[:, 2:3] * pair(c, s) + (slots[:, 0] * slots[:, 3])[:, None] * pair(-s, c)
    turn = leader[:, 5:6] * pair(-off[:, 1], off[:, 0])
    return leader[:, :2] + matvec(r, off), matvec(r, leader[:, 3:5] + turn + d_off)


def heading_hold(own: np.ndarray, leader: np.ndarray, k_gamma: np.ndarray) -> np.ndarray:
    """gamma_dot = omega_q + k_gamma wrap(theta_q - theta) of each row: follow the leader's heading."""
    return leader[:, 5] + k_gamma * wrap(leader[:, 2] - own[:, 2])


def point_velocity_commands(d: np.ndarray, holonomic: bool, own: np.ndarray, velocity: np.ndarray,
                            yaw_rate: np.ndarray) -> np.ndarray:
    """Body commands that give each look-ahead point P = p + d e(theta) the world velocity `velocity` (n, 2).

    Omni: the yaw rate is `yaw_rate` and the centre moves at V - d omega e_perp(theta), returned
    as (u, w, omega) in the body frame. Unicycle types: v = e(theta).V, omega = e_perp(theta).V / d
    (`yaw_rate` unused: the P-point map fixes the heading).
    """
    th = own[:, 2]
    c, s = np.cos(th), np.sin(th)
    if holonomic:
        body = matvec(rotations(th).transpose(0, 2, 1), velocity - (d * yaw_rate)[:, None] * pair(-s, c))
        return np.concatenate([body, yaw_rate[:, None]], axis=1)
    return pair(c * velocity[:, 0] + s * velocity[:, 1], (-s * velocity[:, 0] + c * velocity[:, 1]) / d)


def repulsion(position: np.ndarray, center: np.ndarray, clearance: np.ndarray, k_rep: np.ndarray, rho0: np.ndarray,
              rho_min: np.ndarray, acts: np.ndarray | bool = True) -> np.ndarray:
    """Khatib's repulsion k_rep (1/rho - 1/rho_0) rho^-2 grad rho for rho < rho_0, else 0, of (n, 2)
    positions from (n, 2) centres at (n,) clearances (rows where `acts` is False: 0)."""
    rel = position - center
    norm = norms(rel)
    on = (clearance < rho0) & (norm != 0.0) & acts
    if not on.any():
        return np.zeros_like(position)
    rho = np.maximum(clearance, rho_min)
    with np.errstate(divide="ignore", invalid="ignore"):
        push = (k_rep * (1.0 / rho - 1.0 / rho0) / pow2(rho))[:, None] * rel / norm[:, None]
    return np.where(on[:, None], push, 0.0)


@register_controller()
class APF(Controller):
    name = "apf"
    role = "follower"
    source = "seed 000 §3 baseline (artificial potential field); formula docs/models.md §2.5 [T]"
    description = "slot attraction + obstacle/robot repulsion on the look-ahead point, slot-velocity feed-forward"
    kinds = (OMNIDIRECTIONAL, UNICYCLE)
    defaults = {
        "k_att": 1.0,
        "k_rep": 0.1,
        "rho0": 1.0,
        "rho0_robot": 0.5,
        "rho_min": 0.01,
        "k_gamma": 2.0,
    }
    gain_ranges = {
        "k_att": positive("the attractive potential's gradient pulls the look-ahead point to its slot"),
        "k_rep": non_negative("repulsion pushes away from obstacles (0: none); negative would attract"),
        "rho0": positive("influence distance of an obstacle's repulsion"),
        "rho0_robot": non_negative("influence distance of another robot's repulsion (0: none)"),
        "rho_min": positive("floor on the distance in the 1/rho repulsion, which is singular at 0"),
        "k_gamma": positive("heading of a differential-drive robot converges to the field's direction"),
    }
    signals = ("error", "repulsion")
    uses_neighbours = True

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """The repulsion acts on the clearance |p - c| - obstacle radius - body radius, so APF's collision
        radius is obstacle radius + body radius by construction; it needs 0 < rho_min < rho0 and k_rep > 0
        for the barrier to exist (rho_min < rho0_robot likewise for the robots)."""
        g = self.gains
        if not 0.0 < g["rho_min"] < g["rho0_robot"]:
            raise ValueError(f"need 0 < rho_min < rho0_robot, got rho_min = {g['rho_min']}, rho0_robot = {g['rho0_robot']}")
        for o in obstacles:
            if not (g["k_rep"] > 0.0 and 0.0 < g["rho_min"] < g["rho0"]):
                raise ValueError(
                    f"obstacle {o.name!r}: no repulsion barrier (need k_rep > 0 and 0 < rho_min < rho0, got "
                    f"k_rep = {g['k_rep']}, rho_min = {g['rho_min']} m, rho0 = {g['rho0']} m); the robot "
                    f"(body radius {self.params.body_radius:.3f} m) could touch it"
                )

    @classmethod
    def stackable(cls, laws: Sequence[Controller]) -> bool:
        # one command width per block: omni and unicycle robots never share a group (holonomy keys it)
        return len({law.params.holonomic for law in laws}) == 1

    def setup(self) -> None:
        laws = self.members
        self.k_att, self.k_rep, self.rho0, self.rho0_robot, self.rho_min, self.k_gamma = gain_rows(
            laws, "k_att", "k_rep", "rho0", "rho0_robot", "rho_min", "k_gamma")
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.body = np.array([law.params.body_radius for law in laws], float)
        self.holonomic = laws[0].params.holonomic
        self.command_width = 3 if self.holonomic else 2
        self._ready = False

    def reset_rows(self, obs: BatchObservation) -> None:
        """The obstacles and which rows' leader is the reference (then a repulsor of its own), fixed
        for a run."""
        assert obs.per_robot is not None  # the loop gives every group its robots' observations
        seen = obs.per_robot()
        most = max((len(o.obstacles) for o in seen), default=0)
        n = len(seen)
        # obstacles padded to the most any row sees; `seen_obstacle` says which are real
        self.centres, self.radii = np.zeros((n, most, 2)), np.zeros((n, most))
        self.seen_obstacle = np.zeros((n, most), bool)
        for j, o in enumerate(seen):
            for k, ob in enumerate(o.obstacles):
                self.centres[j, k], self.radii[j, k] = np.asarray(ob.center, float)[:2], obstacle_radius(ob)
                self.seen_obstacle[j, k] = True
        # a leader that is not one of the robots (the reference) repels as one, after them
        self.leader_apart = np.array([cast(FormationSlot, o.goal).leader not in o.neighbours for o in seen])  # followers
        self._ready = True

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if not self._ready:
            self.reset_rows(obs)
        own, lead = obs.own, obs.leader
        assert lead is not None and obs.slots is not None and obs.neighbours is not None  # a follower group always gets these
        p, big_p = own[:, :2], lookahead_points(own, self.d)
        s, ds = slot_states(lead, obs.slots)
        rep = np.zeros_like(p)
        for k in range(self.centres.shape[1]):
            c = self.centres[:, k]
            gap = norms(p - c) - self.radii[:, k] - self.body
            rep += repulsion(p, c, gap, self.k_rep, self.rho0, self.rho_min, self.seen_obstacle[:, k])
        others = [obs.neighbours[:, m, :2] for m in range(obs.neighbours.shape[1])]
        pairs: list[tuple[np.ndarray, np.ndarray | bool]] = [*((q, True) for q in others), (lead[:, :2], self.leader_apart)]
        for q, acts in pairs:
            # neighbours are taken to be the same size as this robot
            rep += repulsion(p, q, norms(p - q) - 2.0 * self.body, self.k_rep, self.rho0_robot, self.rho_min, acts)
        self.error, self.repulsion = norms(big_p - s), norms(rep)
        velocity = ds - self.k_att[:, None] * (big_p - s) + rep
        return point_velocity_commands(self.d, self.holonomic, own, velocity, heading_hold(own, lead, self.k_gamma))

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"error": self.error, "repulsion": self.repulsion}
