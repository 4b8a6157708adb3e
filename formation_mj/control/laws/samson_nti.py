"""Nonlinear time-invariant tracker of seed 004 eq. 17-22 (Samson 1993; De Luca, Oriolo & Vendittelli 2001).

v = v_d cos e3 + k1 e1, w = w_d + k2 v_d sinc(e3) e2 + k3 e3 with k1 = k3 = 2 zeta sqrt(w_d^2 + b v_d^2),
k2 = b (docs/models.md §1.3b); derivation and linearised poles in docs/trackers.md.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation
from formation_mj.control.gains import GainRange, positive
from formation_mj.control.laws.kanayama import tracking_error
from formation_mj.control.registry import register_controller
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE


def nti_gains(zeta: float, b: float, v_d: float, w_d: float) -> tuple[float, float, float]:
    """(k1, k2, k3) of seed 004 eq. 21-22: the linearised loop has poles -2 zeta a, -zeta a (1 +- j sqrt(1/zeta^2 - 1)).

    Here a = sqrt(w_d^2 + b v_d^2), the natural frequency of the linearised error dynamics.
    """
    k13 = 2.0 * zeta * np.sqrt(w_d**2 + b * v_d**2)
    return float(k13), float(b), float(k13)


@register_controller()
class SamsonNTI(Controller):
    name = "samson_nti"
    role = "leader"
    source = "seed 004 eq. 17-22 (Samson 1993 via De Luca, Oriolo & Vendittelli 2001); docs/models.md §1.3b"
    description = "nonlinear time-invariant tracking v = v_d cos e3 + k1 e1, w = w_d + b v_d sinc(e3) e2 + k3 e3"
    kinds = (UNICYCLE, OMNIDIRECTIONAL, CAR_LIKE)
    defaults: ClassVar[dict[str, Any]] = {"zeta": 0.7, "b": 100.0}
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        "zeta": positive("damping of the linearized error dynamics, positive for convergence"),
        "b": positive("Samson's time-varying gain k = 2 zeta sqrt(omega^2 + b v^2) needs b > 0"),
    }
    signals = ("e1", "e2", "e3")
    signal_units: ClassVar[dict[str, str]] = {"e1": "m", "e2": "m", "e3": "rad"}  # tracking error, robot frame

    def step(self, obs: Observation) -> Command:
        e1, e2, e3 = tracking_error(obs)
        self._e = (e1, e2, e3)
        ref = obs.goal
        k1, k2, k3 = nti_gains(self.gains["zeta"], self.gains["b"], ref.v, ref.omega)
        v = ref.v * np.cos(e3) + k1 * e1
        # np.sinc is the normalised sinc sin(pi x)/(pi x); the paper's is sin(x)/x.
        w = ref.omega + k2 * ref.v * np.sinc(e3 / np.pi) * e2 + k3 * e3
        return Command("velocity", np.array([v, w]))

    def diagnostics(self) -> dict[str, float]:
        e1, e2, e3 = getattr(self, "_e", (0.0, 0.0, 0.0))
        return {"e1": e1, "e2": e2, "e3": e3}
