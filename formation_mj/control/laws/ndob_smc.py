"""NDOB-based sliding-mode l-psi follower of seed 002 (Qian, Tong & Li 2016, eq. 12-17; docs/models.md §4.2-4.3).

d_hat from the NDOB of eq. 12 on the state space of eq. 8; s = J e + K e_dot + d_hat (eq. 16) and
u = (K G)^-1 [-kappa sgn(s) - eta s - J e_dot - K d_hat] (eq. 17), so that
s_dot = -kappa sgn(s) - eta s + (K + H)(d - d_hat). Gain surface = "corrected" drops d_hat from s
(on s = 0 the paper's surface holds e at -J^-1 d_hat; docs/seed002.md §4).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation
from formation_mj.control.gains import GainRange, choice, free, non_negative
from formation_mj.control.geometry import wrap
from formation_mj.control.lpsi_dynamics import (
    FormationError,
    channel_gain,
    formation_error,
    input_matrix,
    input_matrix_inverse,
)
from formation_mj.control.ndob import LPSI_A, SEED002_GAIN, lpsi_input_matrix, lpsi_observer
from formation_mj.control.registry import register_controller
from formation_mj.control.switching import LPSI_SMC_GAIN_RANGES, switch
from formation_mj.params import RobotParams

SURFACES = ("paper", "corrected")


@register_controller()
class NdobSMC(Controller):
    """Gains: J, K, kappa, eta are scalars or [l, psi] pairs (diagonal matrices); L is the 2x4
    observer gain on x = (l, l_dot, psi, psi_dot); surface "paper" (s includes d_hat) or
    "corrected"; boundary_layer 0 keeps the paper's sgn. Outputs (a, beta); input limits are the
    simulation loop's, and `applied` feeds the clipped input to the observer.
    """

    name = "ndob_smc"
    role = "follower"
    source = "seed 002 eq. 12-17 (Qian, Tong & Li 2016, NDOB-based SMC)"
    description = "l-psi sliding mode with a nonlinear disturbance observer estimate d_hat in the surface"
    defaults: ClassVar[dict[str, Any]] = {
        "J": [2.0, 2.0],
        "K": [3.0, 3.0],
        "kappa": 2.0,
        "eta": 3.0,
        "L": [list(row) for row in SEED002_GAIN],
        "surface": "paper",
        "boundary_layer": 0.0,
    }
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        **LPSI_SMC_GAIN_RANGES,
        "L": free("observer gain matrix (2 x 4); its condition (L g positive definite) is not elementwise"),
        "surface": choice("paper", "corrected", why="the surface with or without d_hat"),
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
    }
    signals = ("s1", "s2", "dhat1", "dhat2")

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        g = self.gains
        if g["surface"] not in SURFACES:
            raise ValueError(f"ndob_smc: surface must be one of {SURFACES}, not {g['surface']!r}")
        self._J, self._K = channel_gain(g["J"]), channel_gain(g["K"])
        self._kappa, self._eta = channel_gain(g["kappa"]), channel_gain(g["eta"])
        self.observer = lpsi_observer(np.asarray(g["L"], float))
        self._s = np.full(2, np.nan)
        self._d_hat = np.zeros(2)
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._ready = False
        self._t = 0.0
        self._psi = 0.0
        self._psi_unwrapped = 0.0

    def reset(self, obs: Observation) -> None:
        fe = formation_error(obs, self.params.lookahead)
        self._psi = self._psi_unwrapped = fe.state.psi
        self.observer.reset(self._state_vector(fe))
        self._pending = None
        self._t = obs.t
        self._ready = True

    def step(self, obs: Observation) -> Command:
        if not self._ready:
            self.reset(obs)
        d = self.params.lookahead
        fe = formation_error(obs, d)
        # The observer integrates psi, so it gets psi unwrapped across the +-pi cut.
        self._psi_unwrapped += float(wrap(fe.state.psi - self._psi))
        self._psi = fe.state.psi
        x = self._state_vector(fe)
        if self._pending is not None:
            x0, b1, u0 = self._pending
            dt = obs.t - self._t if obs.t > self._t else self.control_period
            self.observer.update(x0, LPSI_A @ x0, b1 @ u0, dt)
        self._t = obs.t
        d_hat = self.observer.estimate(x)
        s = self._J * fe.e + self._K * fe.e_dot
        if self.gains["surface"] == "paper":
            s = s + d_hat
        G = input_matrix(fe.state, d)
        rhs = (-self._kappa * switch(s, self.gains["boundary_layer"]) - self._eta * s - self._J * fe.e_dot) / self._K
        u = input_matrix_inverse(fe.state, d) @ (rhs - d_hat)
        self._s, self._d_hat = s, d_hat
        self._pending = (x, lpsi_input_matrix(G), u)
        return Command("acceleration", u)

    def applied(self, command: Command) -> None:
        # The plant integrates the clipped input, so the observer must too.
        if self._pending is not None:
            x, b1, _ = self._pending
            self._pending = (x, b1, np.asarray(command.values, float))

    def diagnostics(self) -> dict[str, float]:
        return {
            "s1": float(self._s[0]),
            "s2": float(self._s[1]),
            "dhat1": float(self._d_hat[0]),
            "dhat2": float(self._d_hat[1]),
        }

    def _state_vector(self, fe: FormationError) -> np.ndarray:
        st = fe.state
        return np.array([st.l, st.l_dot, self._psi_unwrapped, st.psi_dot])
