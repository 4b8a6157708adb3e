"""Seed 000's leader: the obstacle-avoidance direction planner of eqs. 6-14 with hypothesis 2's
reference freeze, driven by the implementable motion law of docs/models.md §2.2 [T]:
v_cmd = s_ref dp_w - k_p E' (|v_cmd| <= v_max, s_ref = 0 while frozen), gamma_dot = s_ref omega_w
+ k_gamma wrap(gamma_d - gamma). While frozen, v_cmd = -k_p grad(|E|^2/2 + f): a descent of a
potential that is infinite on r_c (docs/seed000.md §1.3).

One implementation on arrays serves every leader of the law at once (`step_rows`; one per world of a
batch). Each row's planner state stays its own and is updated row by row: its reference clock
(the freeze, which samples the row's `Reference` at that clock), the obstacle function at its
position and the heading-rate estimate; the command is computed on arrays.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, Obstacle
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import flag, gain_rows, non_negative, positive, rate
from formation_mj.control.geometry import matvec, rotations, wrap
from formation_mj.control.laws.apf import norms
from formation_mj.control.obstacles import (
    OBSTACLE_GAIN_RANGES,
    HeadingRateEstimator,
    ReferenceFreeze,
    avoidance_discs,
    check_radii,
    desired_heading,
    modified_error,
)
from formation_mj.kinds import OMNIDIRECTIONAL

TURN = np.array([-1.0, 1.0])  # (y, x) * TURN = (-y, x), the +90 deg rotation S, exactly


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
        "k_p": rate("proportional convergence to the slot"),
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

    command_kind, command_width = "velocity", 3

    def setup(self) -> None:
        laws = self.members
        self.k_p, self.v_max, self.k_gamma, self.k_t = gain_rows(laws, "k_p", "v_max", "k_gamma", "k_t")
        self.k_p, self.k_t = self.k_p[:, None], self.k_t[:, None]
        self.phi = [(float(law.gains["phi_x"]), float(law.gains["phi_y"])) for law in laws]
        self.freeze: list[ReferenceFreeze] = []

    def reset_rows(self, obs: BatchObservation) -> None:
        """Each row's discs, reference clock (started at t) and rate estimate; the obstacles and the
        `Reference` are the robots' own, fixed for a run."""
        assert obs.per_robot is not None  # the loop gives every group its robots' observations
        seen = obs.per_robot()
        self.references = [o.reference for o in seen]
        self.freeze, self.rate = [], []
        for law, o, phi in zip(self.members, seen, self.phi, strict=True):
            g = law.gains
            self.freeze.append(ReferenceFreeze(
                avoidance_discs(o.obstacles, law.params, g), phi, tau0=obs.t, skip_occluded=bool(g["skip_occluded"]),
                exit_margin=g["exit_margin"], horizon=g["horizon"], search_step=g["search_step"],
            ))
            self.rate.append(HeadingRateEstimator(g["rate_window"]))

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if not self.freeze:
            self.reset_rows(obs)
        own = obs.own
        p = own[:, :2]
        rows = []  # each row's (tau, frozen, collision, E', reference sample)
        for j, (freeze, reference, law) in enumerate(zip(self.freeze, self.references, self.members, strict=True)):
            tau_j = freeze.update(p[j], law.control_period, reference)
            # Without a reference function there is no clock to stop: the sample at t is used.
            ref = reference(tau_j) if reference is not None else obs.reference
            assert ref is not None  # a leader group always gets the reference
            e_j, hit_j = modified_error(p[j], ref.p, freeze.discs, self.phi[j])
            rows.append((tau_j, freeze.frozen, hit_j, e_j, ref))
        tau, frozen, hit, e_mod = (np.array(column) for column in list(zip(*rows, strict=True))[:4])
        refs = [r[4] for r in rows]
        ref_p, ref_dp = np.array([r.p[:2] for r in refs], float), np.array([r.dp[:2] for r in refs], float)
        s_ref = 1.0 - frozen
        error = p - ref_p
        grad = e_mod - error
        # Optional circulation k_t S grad f (S: +90 deg): removes the saddle of a head-on approach.
        v = s_ref[:, None] * ref_dp - self.k_p * e_mod - self.k_t * (grad[:, ::-1] * TURN)
        speed = norms(v)
        fast = speed > self.v_max
        if fast.any():
            v = np.where(fast[:, None], v * (self.v_max / np.where(fast, speed, 1.0))[:, None], v)
        omega = s_ref * np.array([r.omega for r in refs]) + self.k_gamma * wrap(np.array([r.theta for r in refs]) - own[:, 2])
        body = matvec(rotations(own[:, 2]).transpose(0, 2, 1), v)
        self._signals = {
            "tau": tau, "frozen": frozen.astype(float), "collision": hit.astype(float), "error": norms(error),
            "beta_w": cast(np.ndarray, desired_heading(e_mod)),  # of (n, 2) rows: (n,)
            "beta_w_rate": np.array([r.update(obs.t, e_mod[j]) for j, r in enumerate(self.rate)]),
        }
        return np.concatenate([body, omega[:, None]], axis=1)

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return self._signals
