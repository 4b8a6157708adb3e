"""Consensus (graph-theory) formation follower, seed 000's second baseline (§3 text; formula
docs/models.md §2.5 [R: Ren-type consensus with leader pinning]).

v_k = ds*_k - k_c [sum_j a_kj ((P_k - delta_k) - (P_j - delta_j)) + b_k (P_k - delta_k - p_q)]
with delta = R(theta_q) l* the leader-rotated offsets. With eps = P - slot this is
d(eps)/dt = -k_c ((L + B) (x) I_2) eps on a kinematic plant (docs/seed000.md §4).
While P is inside a detection radius the follower is in planner mode (docs/models.md §2.7 item 3): the
planner's obstacle term of eq. 9, -k_c grad f(P), is added, with radii enlarged by d as for
rbf_dsmc_omni so the centre keeps r_c; |V| <= v_max.
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import Command, Controller, Observation, Obstacle
from formation_mj.control.gains import flag, free, non_negative, positive
from formation_mj.control.geometry import rot
from formation_mj.control.laws.apf import heading_hold, point_velocity_command, slot_state
from formation_mj.control.obstacles import OBSTACLE_GAIN_RANGES, avoidance_discs, check_radii, in_band, total_gradient
from formation_mj.control.registry import register_controller
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE


@register_controller()
class Consensus(Controller):
    name = "consensus"
    role = "follower"
    source = "seed 000 §3 baseline (graph theory); docs/models.md §2.5, Ren-type consensus with pinning"
    description = "consensus on offset-corrected look-ahead points, leader pinning b_k, slot feed-forward"
    kinds = (OMNIDIRECTIONAL, UNICYCLE)
    # neighbours: names this follower listens to (a_kj = 1); None = every other follower of the same leader.
    # avoid: planner mode near obstacles; radii, r_c, r_b, phi_x, phi_y as for omni_planner.
    defaults = {"k_c": 1.0, "neighbours": None, "pinned": 1.0, "k_gamma": 2.0, "v_max": 1.0, "avoid": True,
                "radii": "margin", "r_c": 0.05, "r_b": 0.6, "phi_x": 1.0, "phi_y": 1.0}
    gain_ranges = {
        "k_c": positive("consensus on a connected graph converges for a positive coupling gain"),
        "neighbours": free("names of the followers listened to; checked against the scenario's robots"),
        "pinned": non_negative("the leader pinning weight b_k is 0 (not pinned) or positive"),
        "k_gamma": positive("heading of a differential-drive robot converges to the command's direction"),
        "v_max": positive("speed bound of the avoidance planner"),
        "avoid": flag("planner mode near obstacles on or off"),
        **OBSTACLE_GAIN_RANGES,
    }
    signals = ("error", "disagreement", "in_band")

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """r_c >= obstacle radius + body radius and r_b > r_c for every obstacle (`check_radii`)."""
        if self.gains["avoid"]:
            check_radii(obstacles, self.params, self.gains)

    def _obstacle_gradient(self, obs: Observation, big_p: np.ndarray) -> tuple[np.ndarray, bool]:
        """grad f at P summed over the obstacles, and whether P is in a band (zero, False with avoid = false)."""
        if not self.gains["avoid"] or not obs.obstacles:
            return np.zeros(2), False
        if obs.obstacles is not getattr(self, "_obstacles", None):
            self._obstacles = obs.obstacles
            self._discs = avoidance_discs(obs.obstacles, self.params, self.gains, extra=self.params.lookahead)
        phi = (float(self.gains["phi_x"]), float(self.gains["phi_y"]))
        return total_gradient(big_p, self._discs, phi)[0], in_band(big_p, self._discs, phi)

    def listens_to(self, obs: Observation) -> list[str]:
        """The neighbour names j with a_kj = 1."""
        if self.gains["neighbours"] is not None:
            return [n for n in self.gains["neighbours"] if n != self.params.name]
        return sorted(
            n for n, s in obs.neighbour_slots.items() if s.leader == obs.goal.leader and n != self.params.name
        )

    def step(self, obs: Observation) -> Command:
        own, lead, g = obs.own, obs.leader, self.gains
        if lead is None:
            raise ValueError(f"{self.name}: a follower needs the leader's state")
        d = self.params.lookahead
        r = rot(lead.theta)
        s, ds = slot_state(lead, obs.goal)
        own_term = own.lookahead_point(d) - r @ obs.goal.offset
        disagreement = np.zeros(2)
        for name in self.listens_to(obs):
            if name not in obs.neighbours or name not in obs.neighbour_slots:
                raise KeyError(f"{self.name} on {self.params.name}: no state or slot for neighbour {name!r}")
            # Neighbours are taken to have this robot's look-ahead distance (a homogeneous team).
            other = obs.neighbours[name].lookahead_point(d) - r @ obs.neighbour_slots[name].offset
            disagreement += own_term - other
        pin = g["pinned"] * (own_term - lead.position)
        big_p = own.lookahead_point(d)
        grad, banded = self._obstacle_gradient(obs, big_p)
        self._diag = {"error": float(np.linalg.norm(big_p - s)),
                      "disagreement": float(np.linalg.norm(disagreement)), "in_band": float(banded)}
        velocity = ds - g["k_c"] * (disagreement + pin + grad)
        speed = float(np.linalg.norm(velocity))
        if speed > g["v_max"]:
            velocity *= g["v_max"] / speed
        return point_velocity_command(self.params, own, velocity, heading_hold(own, lead, g["k_gamma"]))

    def diagnostics(self) -> dict[str, float]:
        return getattr(self, "_diag", {"error": np.nan, "disagreement": np.nan, "in_band": np.nan})
