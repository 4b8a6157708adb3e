"""Second-order (sampled twisting) SMC baseline of seed 002, after Defoort et al. 2008 (docs/models.md §4.4).

Reconstruction; the original was not available. variant "literal": twisting on sigma = e
(relative degree 2), u = G^-1 (nu - F - L u_i), or u = G^-1 nu with F, L u_i lumped. variant
"fallback": twisting on sigma = J e + K e_dot applied to the input rate, u_dot = (K G)^-1 nu,
integrated in the box |a| <= a_max, |beta| <= b_max. Default: fallback; both converge on the
nominal unsaturated task 1, only the fallback also under the paper's input limits (docs/seed002.md §5).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation
from formation_mj.control.gains import GainRange, choice, flag, non_negative, positive
from formation_mj.control.lpsi_dynamics import (
    channel_gain,
    drift,
    formation_error,
    input_matrix_inverse,
    leader_matrix,
)
from formation_mj.control.registry import register_controller
from formation_mj.control.switching import switch
from formation_mj.params import RobotParams

VARIANTS = ("literal", "fallback")


def twisting(
    sigma: np.ndarray, sigma_prev: np.ndarray, alpha_max: float, alpha_min: float, boundary_layer: float = 0.0
) -> np.ndarray:
    """Sampled twisting (Levant 1993), per channel: -alpha_max sgn(sigma) while |sigma| grows, else -alpha_min sgn.

    Args:
        sigma, sigma_prev: the sliding variable now and one sample earlier.
        alpha_max, alpha_min: the twisting gains, alpha_max > alpha_min > 0.
        boundary_layer: 0 for sgn, > 0 for sat(sigma / boundary_layer).
    """
    growing = sigma * (sigma - sigma_prev) > 0.0
    return -np.where(growing, alpha_max, alpha_min) * switch(sigma, boundary_layer)


@register_controller()
class Defoort2SMC(Controller):
    """Gains: variant; literal_gains and fallback_gains are (alpha_M, alpha_m) per variant;
    lumped (literal only) drops the model terms F, L u_i; J, K (scalars or [l, psi] pairs) shape
    the fallback surface; a_max, b_max bound its integrated input. Outputs (a, beta)."""

    name = "defoort_2smc"
    role = "follower"
    source = "seed 002 §V comparison, Defoort et al. 2008 sampled twisting (reconstructed, docs/models.md §4.4)"
    description = "second-order sliding mode by sampled twisting (default variant: fallback, on J e + K e_dot)"
    defaults: ClassVar[dict[str, Any]] = {
        "variant": "fallback",
        "literal_gains": [10.0, 3.0],
        "fallback_gains": [300.0, 100.0],
        "lumped": False,
        "J": [2.0, 2.0],
        "K": [3.0, 3.0],
        "a_max": 0.5 * np.pi,
        "b_max": 15.0,
        "boundary_layer": 0.0,
    }
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        "variant": choice("literal", "fallback", why="the reconstructed twisting law or its fallback"),
        "literal_gains": positive("twisting needs alpha_M > alpha_m > 0"),
        "fallback_gains": positive("twisting needs alpha_M > alpha_m > 0"),
        "lumped": flag("drop the model terms F, L u_i (literal variant)"),
        "J": positive("the sliding surface J e + K e_dot is Hurwitz for J, K > 0"),
        "K": positive("the sliding surface J e + K e_dot is Hurwitz for J, K > 0"),
        "a_max": positive("bound of the integrated input a"),
        "b_max": positive("bound of the integrated input beta"),
        "boundary_layer": non_negative("width of the sgn boundary layer (0: the discontinuous law)"),
    }
    signals = ("s1", "s2", "variant")

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        g = self.gains
        if g["variant"] not in VARIANTS:
            raise ValueError(f"defoort_2smc: variant must be one of {VARIANTS}, not {g['variant']!r}")
        self._fallback = g["variant"] == "fallback"
        self._alpha = tuple(float(a) for a in g["fallback_gains" if self._fallback else "literal_gains"])
        if not self._alpha[0] > self._alpha[1] > 0.0:
            raise ValueError(f"defoort_2smc: twisting gains need alpha_M > alpha_m > 0, got {self._alpha}")
        self._J, self._K = channel_gain(g["J"]), channel_gain(g["K"])
        self._box = np.array([g["a_max"], g["b_max"]], float)
        self._sigma = np.full(2, np.nan)
        self._sigma_prev: np.ndarray | None = None
        self._u = np.zeros(2)

    def reset(self, obs: Observation) -> None:
        self._sigma_prev = None
        self._u = np.zeros(2)  # seed 002's robots start at rest

    def step(self, obs: Observation) -> Command:
        d = self.params.lookahead
        fe = formation_error(obs, d)
        G_inv = input_matrix_inverse(fe.state, d)
        sigma = self._J * fe.e + self._K * fe.e_dot if self._fallback else fe.e
        prev = sigma if self._sigma_prev is None else self._sigma_prev
        nu = twisting(sigma, prev, *self._alpha, self.gains["boundary_layer"])
        self._sigma_prev = self._sigma = sigma
        if self._fallback:
            u_dot = G_inv @ (nu / self._K)
            # Anti-windup: the integrator never leaves the input box.
            u = np.clip(self._u + self.control_period * u_dot, -self._box, self._box)
        elif self.gains["lumped"]:
            u = G_inv @ nu
        else:
            lead, own = obs.leader, obs.own
            model = drift(fe.state, lead.u, lead.omega, own.u, own.omega, d)
            model = model + leader_matrix(fe.state) @ np.array([lead.a, lead.alpha])
            u = G_inv @ (nu - model)
        self._u = u
        return Command("acceleration", u)

    def applied(self, command: Command) -> None:
        # The fallback integrates from the input actually applied (anti-windup under tighter limits).
        self._u = np.asarray(command.values, float)

    def diagnostics(self) -> dict[str, float]:
        return {"s1": float(self._sigma[0]), "s2": float(self._sigma[1]), "variant": float(self._fallback)}
