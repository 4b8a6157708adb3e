"""NDOB-based sliding-mode l-psi follower of seed 002 (Qian, Tong & Li 2016, eq. 12-17; docs/models.md §4.2-4.3).

d_hat from the NDOB of eq. 12 on the state space of eq. 8; s = J e + K e_dot + d_hat (eq. 16) and
u = (K G)^-1 [-kappa sgn(s) - eta s - J e_dot - K d_hat] (eq. 17), so that
s_dot = -kappa sgn(s) - eta s + (K + H)(d - d_hat). Gain surface = "corrected" drops d_hat from s
(on s = 0 the paper's surface holds e at -J^-1 d_hat; docs/seed002.md §4).
One implementation on arrays serves every robot of the law at once (`step_rows`, one NDOB per row);
one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, choice, free, non_negative
from formation_mj.control.geometry import matvec, wrap
from formation_mj.control.lpsi_dynamics import (
    FormationError,
    channel_gains,
    formation_error,
    input_matrix,
    input_matrix_inverse,
)
from formation_mj.control.ndob import LPSI_A, SEED002_GAIN, lpsi_input_matrix, lpsi_observer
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
        if self.gains["surface"] not in SURFACES:
            raise ValueError(f"ndob_smc: surface must be one of {SURFACES}, not {self.gains['surface']!r}")
        lpsi_observer(np.asarray(self.gains["L"], float))  # raises for a gain whose estimate error grows

    command_kind, command_width = "acceleration", 2

    def setup(self) -> None:
        laws = self.members
        n = len(laws)
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.period = np.array([law.control_period for law in laws])
        self.J, self.K, self.kappa, self.eta = (channel_gains(laws, k) for k in ("J", "K", "kappa", "eta"))
        self.paper = np.array([[law.gains["surface"] == "paper"] for law in laws])
        self.boundary_layer = np.array([[law.gains["boundary_layer"]] for law in laws], float)
        self.observer = lpsi_observer(np.array([np.asarray(law.gains["L"], float) for law in laws]))
        self.s = np.full((n, 2), np.nan)
        self.d_hat = np.zeros((n, 2))
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._ready = False
        self._t = 0.0
        self._psi: float | np.ndarray = np.zeros(n)  # `FormationError` psi, (n,) in a block
        self._psi_unwrapped: float | np.ndarray = self._psi

    def reset_rows(self, obs: BatchObservation) -> None:
        fe = formation_error(obs, self.d)
        self._psi = self._psi_unwrapped = fe.state.psi
        self.observer.reset(self._state_vector(fe))
        self._pending = None
        self._t = obs.t
        self._ready = True

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if not self._ready:
            self.reset_rows(obs)
        fe = formation_error(obs, self.d)
        # The observer integrates psi, so it gets psi unwrapped across the +-pi cut.
        self._psi_unwrapped = self._psi_unwrapped + wrap(fe.state.psi - self._psi)
        self._psi = fe.state.psi
        x = self._state_vector(fe)
        if self._pending is not None:
            x0, b1, u0 = self._pending
            dt = obs.t - self._t if obs.t > self._t else self.period
            self.observer.update(x0, matvec(LPSI_A, x0), matvec(b1, u0), dt)
        self._t = obs.t
        d_hat = self.observer.estimate(x)
        s = self.J * fe.e + self.K * fe.e_dot
        s = np.where(self.paper, s + d_hat, s)
        rhs = (-self.kappa * switch(s, self.boundary_layer) - self.eta * s - self.J * fe.e_dot) / self.K
        u = matvec(input_matrix_inverse(fe.state, self.d), rhs - d_hat)
        self.s, self.d_hat = s, d_hat
        self._pending = (x, lpsi_input_matrix(input_matrix(fe.state, self.d)), u)
        return u

    def applied_rows(self, values: np.ndarray) -> None:
        # The plant integrates the clipped input, so the observer must too.
        if self._pending is not None:
            x, b1, _ = self._pending
            self._pending = (x, b1, np.array(values, float))

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"s1": self.s[:, 0], "s2": self.s[:, 1], "dhat1": self.d_hat[:, 0], "dhat2": self.d_hat[:, 1]}

    def _state_vector(self, fe: FormationError) -> np.ndarray:
        st = fe.state
        return np.column_stack([st.l, st.l_dot, self._psi_unwrapped, st.psi_dot])
