"""Dynamic feedback linearization tracker of seed 004 eq. 10-13 (Oriolo, De Luca & Vendittelli 2002).

Outputs (x, y); controller state xi (the paper's varsigma) is the forward speed: xi_dot = u1 cos th + u2 sin th,
v = xi, w = (u2 cos th - u1 sin th)/xi, so (x_ddot, y_ddot) = (u1, u2) (docs/models.md §1.3c). The
paper's eq. 13 signs are replaced by the stable form derived in docs/trackers.md.
One implementation on arrays serves every robot tracking the reference (`step_rows`);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, ReferenceSample
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, gain_rows, positive
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE


def dfl_inputs(ref: ReferenceSample, x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray, xi: np.ndarray,
               gains: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(u1, u2): the commanded output accelerations p_ddot_d + k_p (p_d - p) + k_d (p_dot_d - xi e(theta)).

    c, s are cos and sin of the heading; arrays (n,) or floats alike, gains too. The velocity term
    uses xi e(theta), the controller's own speed, as the paper does (no velocity sensing).
    """
    u1 = ref.ddp[0] + gains["k_p1"] * (ref.p[0] - x) + gains["k_d1"] * (ref.dp[0] - xi * c)
    u2 = ref.ddp[1] + gains["k_p2"] * (ref.p[1] - y) + gains["k_d2"] * (ref.dp[1] - xi * s)
    return u1, u2


def dfl_command(u1: np.ndarray, u2: np.ndarray, c: np.ndarray, s: np.ndarray, xi: np.ndarray,
                xi_min: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(xi_dot, w) realising p_ddot = u: the inverse of [[cos, -xi sin], [sin, xi cos]].

    The division uses xi floored in magnitude at `xi_min` with its sign kept: a guard against 0/0
    at rest, not part of the paper; it bounds, but does not remove, the spike of w as xi -> 0.
    """
    xi_safe = np.copysign(np.maximum(np.abs(xi), xi_min), xi)
    return u1 * c + u2 * s, (u2 * c - u1 * s) / xi_safe


def initial_speed(own: np.ndarray, ref: ReferenceSample) -> np.ndarray:
    """xi(0) of (n, 8) state rows: the measured forward speed when the robot moves, else v_d(0)."""
    u = own[:, 3]
    return np.where(u != 0.0, u, ref.v)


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

    def setup(self) -> None:
        laws = self.members
        self.row_gains = dict(zip(DynamicFL.defaults, gain_rows(laws, *DynamicFL.defaults), strict=True))
        self.dt = np.array([law.control_period for law in laws])
        self.xi = np.full(len(laws), np.nan)
        self.e = (self.xi, self.xi)

    def reset_rows(self, obs: BatchObservation) -> None:
        assert obs.reference is not None  # a leader group always gets the reference
        self.xi = initial_speed(obs.own, obs.reference)
        self.e = (np.zeros(len(self.xi)), np.zeros(len(self.xi)))

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        ref, own, xi = obs.reference, obs.own, self.xi
        assert ref is not None  # a leader group always gets the reference
        x, y, c, s = own[:, 0], own[:, 1], np.cos(own[:, 2]), np.sin(own[:, 2])
        self.e = (ref.p[0] - x, ref.p[1] - y)
        u1, u2 = dfl_inputs(ref, x, y, c, s, xi, self.row_gains)
        xi_dot, w = dfl_command(u1, u2, c, s, xi, self.row_gains["xi_min"])
        # Explicit Euler over the control period: the command sent now uses xi(t), the next one xi(t + dt).
        self.xi = xi + self.dt * xi_dot
        return np.column_stack([xi, w])

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"xi": self.xi, "e_x": self.e[0], "e_y": self.e[1]}
