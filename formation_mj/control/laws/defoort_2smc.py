"""Second-order (sampled twisting) SMC baseline of seed 002, after Defoort et al. 2008 (docs/models.md §4.4).

Reconstruction; the original was not available. variant "literal": twisting on sigma = e
(relative degree 2), u = G^-1 (nu - F - L u_i), or u = G^-1 nu with F, L u_i lumped. variant
"fallback": twisting on sigma = J e + K e_dot applied to the input rate, u_dot = (K G)^-1 nu,
integrated in the box |a| <= a_max, |beta| <= b_max. Default: fallback; both converge on the
nominal unsaturated task 1, only the fallback also under the paper's input limits (docs/seed002.md §5).
One implementation on arrays serves every robot of the law at once, each row its own variant
(`step_rows`); one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, choice, flag, non_negative, positive
from formation_mj.control.geometry import matvec
from formation_mj.control.lpsi_dynamics import (
    channel_gains,
    drift,
    formation_error,
    input_matrix_inverse,
    leader_matrix,
)
from formation_mj.control.switching import switch
from formation_mj.params import RobotParams

VARIANTS = ("literal", "fallback")


def twisting(
    sigma: np.ndarray, sigma_prev: np.ndarray, alpha_max: float | np.ndarray, alpha_min: float | np.ndarray,
    boundary_layer: float | np.ndarray = 0.0,
) -> np.ndarray:
    """Sampled twisting (Levant 1993), per channel: -alpha_max sgn(sigma) while |sigma| grows, else -alpha_min sgn.

    Args:
        sigma, sigma_prev: the sliding variable now and one sample earlier.
        alpha_max, alpha_min: the twisting gains, alpha_max > alpha_min > 0 (floats, or per row (n, 1)).
        boundary_layer: 0 for sgn, > 0 for sat(sigma / boundary_layer) (a float, or per row (n, 1)).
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
        alpha = self.twisting_gains
        if not alpha[0] > alpha[1] > 0.0:
            raise ValueError(f"defoort_2smc: twisting gains need alpha_M > alpha_m > 0, got {alpha}")

    @property
    def twisting_gains(self) -> tuple[float, float]:
        """(alpha_M, alpha_m) of the variant run."""
        fallback = self.gains["variant"] == "fallback"
        pair = tuple(float(a) for a in self.gains["fallback_gains" if fallback else "literal_gains"])
        return cast("tuple[float, float]", pair)  # the gains name (alpha_M, alpha_m)

    command_kind, command_width = "acceleration", 2

    def setup(self) -> None:
        laws = cast("tuple[Defoort2SMC, ...]", self.members)  # a block's members are of its class
        n = len(laws)
        self.d = np.array([law.params.lookahead for law in laws], float)
        self.period = np.array([[law.control_period] for law in laws])
        self.fallback = np.array([law.gains["variant"] == "fallback" for law in laws])
        self.lumped = np.array([bool(law.gains["lumped"]) for law in laws]) & ~self.fallback
        self.alpha = np.array([law.twisting_gains for law in laws])  # (n, 2) alpha_M, alpha_m
        self.J, self.K = channel_gains(laws, "J"), channel_gains(laws, "K")
        self.box = np.array([[law.gains["a_max"], law.gains["b_max"]] for law in laws], float)
        self.boundary_layer = np.array([[law.gains["boundary_layer"]] for law in laws], float)
        self.sigma = np.full((n, 2), np.nan)
        self._sigma_prev: np.ndarray | None = None
        self._u = np.zeros((n, 2))

    def reset_rows(self, obs: BatchObservation) -> None:
        self._sigma_prev = None
        self._u = np.zeros_like(self._u)  # seed 002's robots start at rest

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        fe = formation_error(obs, self.d)
        G_inv = input_matrix_inverse(fe.state, self.d)
        fb = self.fallback[:, None]
        sigma = np.where(fb, self.J * fe.e + self.K * fe.e_dot, fe.e)
        prev = sigma if self._sigma_prev is None else self._sigma_prev
        nu = twisting(sigma, prev, self.alpha[:, :1], self.alpha[:, 1:], self.boundary_layer)
        self._sigma_prev = self.sigma = sigma
        u = np.empty_like(nu)
        if self.fallback.any():
            u_dot = matvec(G_inv, nu / self.K)
            # Anti-windup: the integrator never leaves the input box.
            u = np.where(fb, np.clip(self._u + self.period * u_dot, -self.box, self.box), u)
        if self.lumped.any():
            u = np.where(self.lumped[:, None], matvec(G_inv, nu), u)
        model_based = ~(self.fallback | self.lumped)
        if model_based.any():
            lead, own = obs.leader, obs.own
            assert lead is not None  # a follower group always gets its leaders' rows
            model = drift(fe.state, lead[:, 3], lead[:, 5], own[:, 3], own[:, 5], self.d)
            model = model + matvec(leader_matrix(fe.state), np.ascontiguousarray(lead[:, 6:8]))
            u = np.where(model_based[:, None], matvec(G_inv, nu - model), u)
        self._u = u
        return u

    def applied_rows(self, values: np.ndarray) -> None:
        # The fallback integrates from the input actually applied (anti-windup under tighter limits).
        self._u = np.array(values, float)

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"s1": self.sigma[:, 0], "s2": self.sigma[:, 1], "variant": self.fallback.astype(float)}
