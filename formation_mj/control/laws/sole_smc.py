"""Sole sliding-mode l-psi follower of seed 002 (Qian, Tong & Li 2016, eq. 9-11; docs/models.md §4.2-4.3).

s~ = J~ e + K~ e_dot,  u = (K~ G)^-1 [-kappa~ sgn(s~) - eta~ s~ - J~ e_dot], so that
s~_dot = -kappa~ sgn(s~) - eta~ s~ + K~ d with d the lumped term of eq. 7 (docs/seed002.md §3).
One implementation on arrays serves every robot of the law at once (`step_rows`);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, non_negative
from formation_mj.control.geometry import matvec
from formation_mj.control.lpsi_dynamics import channel_gains, formation_error, input_matrix_inverse
from formation_mj.control.switching import LPSI_SMC_GAIN_RANGES, switch


@register_controller()
class SoleSMC(Controller):
    """Gains: J, K, kappa, eta are scalars or [l, psi] pairs (diagonal matrices); boundary_layer
    0 keeps the paper's sgn. Outputs (a, beta); input limits are the simulation loop's."""

    name = "sole_smc"
    role = "follower"
    source = "seed 002 eq. 9-10 (Qian, Tong & Li 2016, sole SMC comparison)"
    description = "l-psi sliding mode s = J e + K e_dot with a conservative switching gain kappa (accelerations)"
    defaults: ClassVar[dict[str, Any]] = {
        "J": [2.0, 2.0],
        "K": [3.0, 3.0],
        "kappa": 6.0,
        "eta": 3.0,
        "boundary_layer": 0.0,
    }
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        **LPSI_SMC_GAIN_RANGES,
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
    }
    signals = ("s1", "s2")

    command_kind, command_width = "acceleration", 2

    def setup(self) -> None:
        laws = self.members
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.J, self.K, self.kappa, self.eta = (channel_gains(laws, k) for k in ("J", "K", "kappa", "eta"))
        self.boundary_layer = np.array([[law.gains["boundary_layer"]] for law in laws], float)
        self.s = np.full((len(laws), 2), np.nan)

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        fe = formation_error(obs, self.d)
        s = self.s = self.J * fe.e + self.K * fe.e_dot
        rhs = -self.kappa * switch(s, self.boundary_layer) - self.eta * s - self.J * fe.e_dot
        return matvec(input_matrix_inverse(fe.state, self.d), rhs / self.K)

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"s1": self.s[:, 0], "s2": self.s[:, 1]}
