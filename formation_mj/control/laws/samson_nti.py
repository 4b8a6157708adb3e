"""Nonlinear time-invariant tracker of seed 004 eq. 17-22 (Samson 1993; De Luca, Oriolo & Vendittelli 2001).

v = v_d cos e3 + k1 e1, w = w_d + k2 v_d sinc(e3) e2 + k3 e3 with k1 = k3 = 2 zeta sqrt(w_d^2 + b v_d^2),
k2 = b (docs/models.md §1.3b); derivation and linearised poles in docs/trackers.md.
One implementation on arrays serves every robot tracking the reference (`step_rows`);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, gain_rows, positive
from formation_mj.control.laws.kanayama import pose_error
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE


def nti_gains(zeta: float | np.ndarray, b: float | np.ndarray, v_d: float, w_d: float) -> tuple:
    """(k1, k2, k3) of seed 004 eq. 21-22: the linearised loop has poles -2 zeta a, -zeta a (1 +- j sqrt(1/zeta^2 - 1)).

    Here a = sqrt(w_d^2 + b v_d^2), the natural frequency of the linearised error dynamics; zeta and b
    are floats or (n,) arrays of gains, v_d and w_d the reference's.
    """
    k13 = 2.0 * zeta * np.sqrt(w_d**2 + b * v_d**2)
    return k13, b, k13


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

    def setup(self) -> None:
        laws = self.members
        self.zeta, self.b = gain_rows(laws, "zeta", "b")
        self.e = (np.zeros(len(laws)),) * 3

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        ref, own = obs.reference, obs.own
        assert ref is not None  # a leader group always gets the reference
        e1, e2, e3 = pose_error(ref, own[:, 0], own[:, 1], own[:, 2])
        self.e = (e1, e2, e3)
        k1, k2, k3 = nti_gains(self.zeta, self.b, ref.v, ref.omega)
        v = ref.v * np.cos(e3) + k1 * e1
        # np.sinc is the normalised sinc sin(pi x)/(pi x); the paper's is sin(x)/x.
        w = ref.omega + k2 * ref.v * np.sinc(e3 / np.pi) * e2 + k3 * e3
        return np.column_stack([v, w])

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return dict(zip(("e1", "e2", "e3"), self.e, strict=True))
