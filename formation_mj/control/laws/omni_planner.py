"""Seed 000's leader: the obstacle-avoidance direction planner of eqs. 6-14 with hypothesis 2's
reference freeze, driven by the implementable motion law of docs/models.md §2.2 [T]:
v_cmd = s_ref dp_w - k_p E' (|v_cmd| <= v_max, s_ref = 0 while frozen), gamma_dot = s_ref omega_w
+ k_gamma wrap(gamma_d - gamma). While frozen, v_cmd = -k_p grad(|E|^2/2 + f): a descent of a
potential that is infinite on r_c (docs/seed000.md §1.3).
"""

from __future__ import annotations

import numpy as np

from formation_mj.control.base import Command, Controller, Observation, Obstacle
from formation_mj.control.gains import flag, non_negative, positive
from formation_mj.control.geometry import rot, wrap
from formation_mj.control.obstacles import (
    OBSTACLE_GAIN_RANGES,
    HeadingRateEstimator,
    ReferenceFreeze,
    avoidance_discs,
    check_radii,
    desired_heading,
    modified_error,
)
from formation_mj.control.registry import register_controller
from formation_mj.kinds import OMNIDIRECTIONAL


@register_controller()
class OmniPlanner(Controller):
    name = "omni_planner"
    role = "leader"
    source = "seed 000 eqs. 6-14 (obstacle function, modified error, hypotheses 2-3); docs/models.md §2.2"
    description = "holonomic reference tracking with the avoidance function's modified error and a paused reference"
    kinds = (OMNIDIRECTIONAL,)
    defaults = {
        "k_p": 1.0,
        "v_max": 0.6,
        "k_gamma": 2.0,
        "k_t": 0.0,
        "radii": "margin",
        "r_c": 0.05,
        "r_b": 0.6,
        "phi_x": 1.0,
        "phi_y": 1.0,
        "skip_occluded": True,
        "exit_margin": 0.1,
        "horizon": 60.0,
        "search_step": 0.05,
        "rate_window": 0.05,
    }
    gain_ranges = {
        "k_p": positive("proportional convergence to the slot"),
        "v_max": positive("speed bound"),
        "k_gamma": positive("heading of a differential-drive robot converges to the command's direction"),
        "k_t": non_negative("tangential gain around obstacles (0: none)"),
        **OBSTACLE_GAIN_RANGES,
        "skip_occluded": flag("ignore obstacles hidden behind nearer ones"),
        "exit_margin": non_negative("distance beyond the band before leaving avoidance"),
        "horizon": positive("planning horizon [s]"),
        "search_step": positive("search step [s]"),
        "rate_window": positive("window of the rate estimate [s]"),
    }
    signals = ("tau", "frozen", "collision", "error", "beta_w", "beta_w_rate")

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """r_c >= obstacle radius + body radius and r_b > r_c for every obstacle (`check_radii`)."""
        check_radii(obstacles, self.params, self.gains)

    def reset(self, obs: Observation) -> None:
        g = self.gains
        self._phi = (float(g["phi_x"]), float(g["phi_y"]))
        self._obstacles = obs.obstacles
        self._discs = avoidance_discs(obs.obstacles, self.params, g)
        self._freeze = ReferenceFreeze(
            self._discs, self._phi, tau0=obs.t, skip_occluded=bool(g["skip_occluded"]),
            exit_margin=g["exit_margin"], horizon=g["horizon"], search_step=g["search_step"],
        )
        self._rate = HeadingRateEstimator(g["rate_window"])
        self._diag: dict[str, float] = {}

    def step(self, obs: Observation) -> Command:
        if not hasattr(self, "_freeze"):
            self.reset(obs)
        g, own = self.gains, obs.own
        if obs.obstacles is not self._obstacles:
            self._obstacles = obs.obstacles
            self._discs = self._freeze.discs = avoidance_discs(obs.obstacles, self.params, g)
        p = own.position
        reference = obs.reference
        tau = self._freeze.update(p, self.control_period, reference)
        # Without a reference function there is no clock to stop: the sample in `goal` is used.
        ref = reference(tau) if reference is not None else obs.goal
        frozen = self._freeze.frozen
        s_ref = 0.0 if frozen else 1.0
        e_mod, hit = modified_error(p, ref.p, self._discs, self._phi)
        grad = e_mod - (p - ref.p)
        # Optional circulation k_t S grad f (S: +90 deg): removes the saddle of a head-on approach.
        v = s_ref * np.asarray(ref.dp, float) - g["k_p"] * e_mod - g["k_t"] * np.array([-grad[1], grad[0]])
        speed = float(np.linalg.norm(v))
        if speed > g["v_max"]:
            v *= g["v_max"] / speed
        omega = s_ref * ref.omega + g["k_gamma"] * float(wrap(ref.theta - own.theta))
        body = rot(own.theta).T @ v
        self._diag = {
            "tau": tau,
            "frozen": float(frozen),
            "collision": float(hit),
            "error": float(np.linalg.norm(p - ref.p)),
            "beta_w": desired_heading(e_mod),
            "beta_w_rate": self._rate.update(obs.t, e_mod),
        }
        return Command("velocity", np.array([body[0], body[1], omega]))

    def diagnostics(self) -> dict[str, float]:
        return dict(getattr(self, "_diag", {}))
