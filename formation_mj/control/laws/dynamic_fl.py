"""Dynamic feedback linearization tracker of seed 004 eq. 10-13 (Oriolo, De Luca & Vendittelli 2002).

Outputs (x, y); controller state xi (the paper's varsigma) is the forward speed: xi_dot = u1 cos th + u2 sin th,
v = xi, w = (u2 cos th - u1 sin th)/xi, so (x_ddot, y_ddot) = (u1, u2) (docs/models.md §1.3c). The
paper's eq. 13 signs are replaced by the stable form derived in docs/trackers.md.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation, ReferenceSample, RobotState
from formation_mj.control.gains import GainRange, positive
from formation_mj.control.registry import register_controller
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE


def dfl_inputs(ref: ReferenceSample, own: RobotState, xi: float, gains: dict[str, Any]) -> np.ndarray:
    """(u1, u2): the commanded output accelerations p_ddot_d + k_p (p_d - p) + k_d (p_dot_d - xi e(theta)).

    The velocity term uses xi e(theta), the controller's own speed, as the paper does (no velocity sensing).
    """
    c, s = np.cos(own.theta), np.sin(own.theta)
    u1 = ref.ddp[0] + gains["k_p1"] * (ref.p[0] - own.x) + gains["k_d1"] * (ref.dp[0] - xi * c)
    u2 = ref.ddp[1] + gains["k_p2"] * (ref.p[1] - own.y) + gains["k_d2"] * (ref.dp[1] - xi * s)
    return np.array([u1, u2])


def dfl_command(u: np.ndarray, theta: float, xi: float, xi_min: float) -> tuple[float, float]:
    """(xi_dot, w) realising p_ddot = u: the inverse of [[cos, -xi sin], [sin, xi cos]].

    The division uses xi floored in magnitude at `xi_min` with its sign kept: a guard against 0/0
    at rest, not part of the paper; it bounds, but does not remove, the spike of w as xi -> 0.
    """
    c, s = np.cos(theta), np.sin(theta)
    xi_safe = np.copysign(max(abs(xi), xi_min), xi)
    return float(u[0] * c + u[1] * s), float((u[1] * c - u[0] * s) / xi_safe)


def initial_speed(obs: Observation) -> float:
    """xi(0): the measured forward speed when the robot moves, else the reference speed v_d(0)."""
    return float(obs.own.u) if obs.own.u != 0.0 else float(obs.goal.v)


@register_controller()
class DynamicFL(Controller):
    name = "dynamic_fl"
    role = "leader"
    source = "seed 004 eq. 10-13 (Oriolo, De Luca & Vendittelli 2002); docs/models.md §1.3c"
    description = "dynamic feedback linearization on (x, y) with speed state xi; singular at xi = 0"
    kinds = (UNICYCLE, OMNIDIRECTIONAL, CAR_LIKE)
    defaults: ClassVar[dict[str, Any]] = {"k_p1": 4.0, "k_p2": 4.0, "k_d1": 4.0, "k_d2": 4.0, "xi_min": 1e-3}
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        "k_p1": positive("s^2 + k_d s + k_p is Hurwitz only for k_p, k_d > 0"),
        "k_p2": positive("s^2 + k_d s + k_p is Hurwitz only for k_p, k_d > 0"),
        "k_d1": positive("s^2 + k_d s + k_p is Hurwitz only for k_p, k_d > 0"),
        "k_d2": positive("s^2 + k_d s + k_p is Hurwitz only for k_p, k_d > 0"),
        "xi_min": positive("floor on |xi|, where the decoupling matrix is singular"),
    }
    signals = ("xi", "e_x", "e_y")

    def reset(self, obs: Observation) -> None:
        self.xi = initial_speed(obs)
        self._e = (0.0, 0.0)

    def step(self, obs: Observation) -> Command:
        ref, own = obs.goal, obs.own
        self._e = (float(ref.p[0] - own.x), float(ref.p[1] - own.y))
        u = dfl_inputs(ref, own, self.xi, self.gains)
        xi_dot, w = dfl_command(u, own.theta, self.xi, self.gains["xi_min"])
        v = self.xi
        # Explicit Euler over the control period: the command sent now uses xi(t), the next one xi(t + dt).
        self.xi += self.control_period * xi_dot
        return Command("velocity", np.array([v, w]))

    def diagnostics(self) -> dict[str, float]:
        e = getattr(self, "_e", (np.nan, np.nan))
        return {"xi": getattr(self, "xi", np.nan), "e_x": e[0], "e_y": e[1]}
