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

from collections.abc import Sequence
from typing import cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, FormationSlot, LawFault, Observation, Obstacle
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import flag, free, gain_rows, non_negative, positive
from formation_mj.control.geometry import matvec, rotations
from formation_mj.control.laws.apf import (
    heading_hold,
    lookahead_points,
    norms,
    offsets,
    point_velocity_commands,
    slot_states,
)
from formation_mj.control.obstacles import OBSTACLE_GAIN_RANGES, avoidance_discs, check_radii, in_band, total_gradient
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
    uses_neighbours = True

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """r_c >= obstacle radius + body radius and r_b > r_c for every obstacle (`check_radii`)."""
        if self.gains["avoid"]:
            check_radii(obstacles, self.params, self.gains)

    def listens_to(self, obs: Observation) -> list[str]:
        """The neighbour names j with a_kj = 1, in the order their terms are summed."""
        if self.gains["neighbours"] is not None:
            return [n for n in self.gains["neighbours"] if n != self.params.name]
        return sorted(
            n for n, s in obs.neighbour_slots.items()
            if s.leader == cast(FormationSlot, obs.goal).leader and n != self.params.name  # a follower's goal is its slot
        )

    @classmethod
    def stackable(cls, laws: Sequence[Controller]) -> bool:
        # one command width per block: omni and unicycle robots never share a group (holonomy keys it)
        return len({law.params.holonomic for law in laws}) == 1

    def setup(self) -> None:
        laws = self.members
        self.k_c, self.pinned, self.k_gamma, self.v_max = gain_rows(laws, "k_c", "pinned", "k_gamma", "v_max")
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.holonomic = laws[0].params.holonomic
        self.command_width = 3 if self.holonomic else 2
        self._ready = False

    def reset_rows(self, obs: BatchObservation) -> None:
        """The graph (whom each row listens to) and the obstacles, fixed for a run."""
        assert obs.per_robot is not None  # the loop gives every group its robots' observations
        seen = obs.per_robot()
        laws = cast("tuple[Consensus, ...]", self.members)  # a block's members are of its class
        listened = [self._columns(j, law, o) for j, (law, o) in enumerate(zip(laws, seen, strict=True))]
        most = max(map(len, listened), default=0)
        # listen[j, q]: the neighbour column of row j's q-th term (-1: row j has fewer terms)
        self.listen = np.array([cols + [-1] * (most - len(cols)) for cols in listened], int).reshape(len(seen), most)
        self.discs = [avoidance_discs(o.obstacles, law.params, law.gains, extra=law.params.lookahead)
                      if law.gains["avoid"] else () for law, o in zip(self.members, seen, strict=True)]
        self._ready = True

    @staticmethod
    def _columns(j: int, law: Consensus, o: Observation) -> list[int]:
        """Row j's neighbours as columns of `BatchObservation.neighbours` (the world's order without it)."""
        column = {name: c for c, name in enumerate(o.neighbours)}
        out = []
        for name in law.listens_to(o):
            if name not in column or name not in o.neighbour_slots:
                raise LawFault(j, KeyError(f"{law.name} on {law.params.name}: no state or slot for neighbour {name!r}"))
            out.append(column[name])
        return out

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if not self._ready:
            self.reset_rows(obs)
        own, lead, n = obs.own, obs.leader, len(obs.own)
        assert lead is not None and obs.slots is not None  # a follower group always gets these
        assert obs.neighbours is not None and obs.neighbour_slots is not None  # `uses_neighbours`
        r = rotations(lead[:, 2])
        s, ds = slot_states(lead, obs.slots)
        big_p = lookahead_points(own, self.d)
        own_term = big_p - matvec(r, offsets(obs.slots))
        disagreement = np.zeros((n, 2))
        rows = np.arange(n)
        for q in range(self.listen.shape[1]):
            col = self.listen[:, q]
            # neighbours are taken to have this robot's look-ahead distance (a homogeneous team)
            other = lookahead_points(obs.neighbours[rows, col], self.d) - matvec(r, offsets(obs.neighbour_slots[rows, col]))
            disagreement += np.where((col >= 0)[:, None], own_term - other, 0.0)
        pin = self.pinned[:, None] * (own_term - lead[:, :2])
        grad = self._obstacle_gradient(big_p)
        self.error, self.disagreement = norms(big_p - s), norms(disagreement)
        velocity = ds - self.k_c[:, None] * (disagreement + pin + grad)
        speed = norms(velocity)
        with np.errstate(divide="ignore", invalid="ignore"):
            velocity = np.where((speed > self.v_max)[:, None], velocity * (self.v_max / speed)[:, None], velocity)
        return point_velocity_commands(self.d, self.holonomic, own, velocity, heading_hold(own, lead, self.k_gamma))

    def _obstacle_gradient(self, big_p: np.ndarray) -> np.ndarray:
        """grad f at P summed over the obstacles, row by row for the rows in a band (planner mode)."""
        grad = np.zeros_like(big_p)
        self.banded = np.zeros(len(big_p), bool)
        for j, discs in enumerate(self.discs):
            if not discs:
                continue
            gains = self.members[j].gains
            phi = (float(gains["phi_x"]), float(gains["phi_y"]))
            if in_band(big_p[j], discs, phi):
                grad[j], self.banded[j] = total_gradient(big_p[j], discs, phi)[0], True
        return grad

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"error": self.error, "disagreement": self.disagreement, "in_band": self.banded.astype(float)}
