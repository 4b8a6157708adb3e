"""Artificial-potential-field follower, seed 000's first baseline (§3 text; formula: docs/models.md §2.5 [T]).

The look-ahead point P is attracted to its slot with slot-velocity feed-forward and repelled
from obstacles and other robots by the Khatib term k_rep (1/rho - 1/rho_0) rho^-2 grad rho.
Also holds the helpers shared by the holonomic baselines: the slot's position and velocity
from the received leader state, and the map of a desired P velocity onto a body command.
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import Command, Controller, FormationSlot, Observation, Obstacle, RobotState
from formation_mj.control.gains import non_negative, positive
from formation_mj.control.geometry import rot, wrap
from formation_mj.control.obstacles import obstacle_radius
from formation_mj.control.registry import register_controller
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE
from formation_mj.params import RobotParams


def slot_state(leader: RobotState, slot: FormationSlot) -> tuple[np.ndarray, np.ndarray]:
    """The slot s = p_q + R(theta_q) l* and its world velocity from the leader's measured state.

    ds/dt = R_q (u_q, w_q) + omega_q R_q (-l*_Y, l*_X) + R_q dl*/dt, with the leader's lateral
    velocity w_q kept so an omni leader's sideways motion is fed forward too.
    """
    r = rot(leader.theta)
    off = slot.offset
    e, e_perp = np.array([np.cos(slot.psi_d), np.sin(slot.psi_d)]), np.array([-np.sin(slot.psi_d), np.cos(slot.psi_d)])
    d_off = slot.dl_d * e + slot.l_d * slot.dpsi_d * e_perp
    s = leader.position + r @ off
    ds = r @ (np.array([leader.u, leader.w]) + leader.omega * np.array([-off[1], off[0]]) + d_off)
    return s, ds


def heading_hold(own: RobotState, leader: RobotState, k_gamma: float) -> float:
    """gamma_dot = omega_q + k_gamma wrap(theta_q - theta): follow the leader's heading."""
    return float(leader.omega + k_gamma * wrap(leader.theta - own.theta))


def point_velocity_command(params: RobotParams, own: RobotState, velocity: np.ndarray, yaw_rate: float) -> Command:
    """Body command that gives the look-ahead point P = p + d e(theta) the world velocity `velocity`.

    Omni: the yaw rate is `yaw_rate` and the centre moves at V - d omega e_perp(theta), returned
    as (u, w, omega) in the body frame. Unicycle types: v = e(theta).V, omega = e_perp(theta).V / d
    (`yaw_rate` unused: the P-point map fixes the heading).
    """
    d, th = params.lookahead, own.theta
    e, e_perp = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    if params.holonomic:
        body = rot(th).T @ (np.asarray(velocity, float) - d * yaw_rate * e_perp)
        return Command("velocity", np.array([body[0], body[1], yaw_rate]))
    return Command("velocity", np.array([e @ velocity, e_perp @ velocity / d]))


def repulsion(position: np.ndarray, center: np.ndarray, clearance: float, k_rep: float, rho0: float,
              rho_min: float) -> np.ndarray:
    """Khatib's repulsion k_rep (1/rho - 1/rho_0) rho^-2 grad rho for rho < rho_0, else 0."""
    if clearance >= rho0:
        return np.zeros(2)
    rel = np.asarray(position, float) - center
    norm = float(np.linalg.norm(rel))
    if norm == 0.0:
        return np.zeros(2)
    rho = max(clearance, rho_min)
    return k_rep * (1.0 / rho - 1.0 / rho0) / rho**2 * rel / norm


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

    def step(self, obs: Observation) -> Command:
        own, lead, g = obs.own, obs.leader, self.gains
        if lead is None:
            raise ValueError(f"{self.name}: a follower needs the leader's state")
        p, big_p = own.position, own.lookahead_point(self.params.lookahead)
        s, ds = slot_state(lead, obs.goal)
        rep = np.zeros(2)
        for o in obs.obstacles:
            c = np.asarray(o.center, float)[:2]
            gap = float(np.linalg.norm(p - c)) - obstacle_radius(o) - self.params.body_radius
            rep += repulsion(p, c, gap, g["k_rep"], g["rho0"], g["rho_min"])
        others = dict(obs.neighbours)
        if obs.goal.leader not in others:
            others[obs.goal.leader] = lead
        for name, st in others.items():
            if name == self.params.name:
                continue
            # Neighbours are taken to be the same size as this robot.
            gap = float(np.linalg.norm(p - st.position)) - 2.0 * self.params.body_radius
            rep += repulsion(p, st.position, gap, g["k_rep"], g["rho0_robot"], g["rho_min"])
        self._diag = {"error": float(np.linalg.norm(big_p - s)), "repulsion": float(np.linalg.norm(rep))}
        velocity = ds - g["k_att"] * (big_p - s) + rep
        return point_velocity_command(self.params, own, velocity, heading_hold(own, lead, g["k_gamma"]))

    def diagnostics(self) -> dict[str, float]:
        return getattr(self, "_diag", {"error": np.nan, "repulsion": np.nan})
