"""Sole sliding-mode l-psi follower of seed 002 (Qian, Tong & Li 2016, eq. 9-11; docs/models.md §4.2-4.3).

s~ = J~ e + K~ e_dot,  u = (K~ G)^-1 [-kappa~ sgn(s~) - eta~ s~ - J~ e_dot], so that
s~_dot = -kappa~ sgn(s~) - eta~ s~ + K~ d with d the lumped term of eq. 7 (docs/seed002.md §3).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation
from formation_mj.control.gains import GainRange, non_negative
from formation_mj.control.lpsi_dynamics import channel_gain, formation_error, input_matrix_inverse
from formation_mj.control.registry import register_controller
from formation_mj.control.switching import LPSI_SMC_GAIN_RANGES, switch
from formation_mj.params import RobotParams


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

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        self._J, self._K = channel_gain(self.gains["J"]), channel_gain(self.gains["K"])
        self._kappa, self._eta = channel_gain(self.gains["kappa"]), channel_gain(self.gains["eta"])

    def step(self, obs: Observation) -> Command:
        d = self.params.lookahead
        fe = formation_error(obs, d)
        s = self._J * fe.e + self._K * fe.e_dot
        self._s = s
        rhs = -self._kappa * switch(s, self.gains["boundary_layer"]) - self._eta * s - self._J * fe.e_dot
        u = input_matrix_inverse(fe.state, d) @ (rhs / self._K)
        return Command("acceleration", u)

    def diagnostics(self) -> dict[str, float]:
        s = getattr(self, "_s", (np.nan, np.nan))
        return {"s1": float(s[0]), "s2": float(s[1])}
