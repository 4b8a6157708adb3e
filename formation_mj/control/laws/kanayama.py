"""Kanayama et al. (1990) trajectory tracking; seed 002's leader law [27] (docs/models.md §1.3a).

v = v_r cos e3 + K_x e1, w = w_r + v_r K_y e2 + |v_r| K_theta sin e3. The paper's v_r K_theta sin e3
assumes v_r >= 0: with Kanayama's V = (e1^2 + e2^2)/2 + (1 - cos e3)/K_y it gives
V_dot = -K_x e1^2 - v_r K_theta sin^2 e3 / K_y, which is positive while the reference reverses (seed 004's
paths). |v_r| keeps V_dot <= 0 for either sign and is the paper's law whenever v_r >= 0.
The law is written on arrays, for every robot of a group tracking the reference at once; one
robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, ReferenceSample
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import gain_rows, positive, rate
from formation_mj.control.geometry import wrap
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE


def pose_error(ref: ReferenceSample, x: float | np.ndarray, y: float | np.ndarray, theta: float | np.ndarray) -> tuple:
    """(e1, e2, e3): reference pose error in the robot frame, e = R(theta)^T (p_r - p), of poses given
    as floats or as arrays."""
    dx, dy = ref.p[0] - x, ref.p[1] - y
    c, s = np.cos(theta), np.sin(theta)
    return c * dx + s * dy, -s * dx + c * dy, wrap(ref.theta - theta)


@register_controller()
class Kanayama(Controller):
    name = "kanayama"
    role = "leader"
    source = "Kanayama, Kimura, Miyazaki & Noguchi 1990 (seed 002 ref. [27]); docs/models.md §1.3a"
    description = "stable tracking v = v_r cos e3 + Kx e1, w = w_r + v_r Ky e2 + |v_r| Kth sin e3"
    kinds = (UNICYCLE, OMNIDIRECTIONAL, CAR_LIKE)
    defaults = {"k_x": 10.0, "k_y": 64.0, "k_theta": 16.0}
    gain_ranges = {
        "k_x": rate("Kanayama's Lyapunov proof needs K_x > 0"),
        "k_y": positive("Kanayama's Lyapunov proof needs K_y > 0"),
        "k_theta": positive("Kanayama's Lyapunov proof needs K_theta > 0"),
    }
    signals = ("e1", "e2", "e3")
    signal_units = {"e1": "m", "e2": "m", "e3": "rad"}  # tracking error in the robot frame

    def setup(self) -> None:
        self.k_x, self.k_y, self.k_theta = gain_rows(self.members, "k_x", "k_y", "k_theta")
        self.e = (np.zeros(len(self.members)),) * 3

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        ref, own = obs.reference, obs.own
        assert ref is not None  # a leader group always gets the reference
        e1, e2, e3 = pose_error(ref, own[:, 0], own[:, 1], own[:, 2])
        self.e = (e1, e2, e3)
        v = ref.v * np.cos(e3) + self.k_x * e1
        # |v_r| on the heading term: damping, not anti-damping, while the reference reverses (module docstring)
        w = ref.omega + ref.v * self.k_y * e2 + abs(ref.v) * self.k_theta * np.sin(e3)
        return np.column_stack([v, w])

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return dict(zip(("e1", "e2", "e3"), self.e, strict=True))
