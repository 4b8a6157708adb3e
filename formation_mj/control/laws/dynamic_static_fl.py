"""Dynamic-static switching tracker, seed 004's winner: DFL (eq. 10-13) with the static law of eq. 14-16.

The switching thresholds, the forced-dynamic band |cos th| < 0.2 and the bumpless transfer (xi re-initialised
to the commanded speed, plus a linearly decaying command offset) are testbed choices (docs/models.md §1.3e);
see docs/trackers.md for why the transfer is continuous.
One implementation on arrays serves every robot tracking the reference (`step_rows`), each row with its
own mode; one robot alone runs it as a block of one (`Controller.step`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, ReferenceSample
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import GainRange, between, gain_rows, non_negative, positive
from formation_mj.control.geometry import wrap
from formation_mj.control.laws.dynamic_fl import DynamicFL, dfl_command, dfl_inputs, initial_speed
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE

DYNAMIC, STATIC = 1.0, 0.0


def static_fl(ref: ReferenceSample, x: np.ndarray, theta: np.ndarray, k_x: np.ndarray, k_theta: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(v, w) of seed 004 eq. 14-16 on the outputs (x, theta): x_dot = x_dot_d - k_x (x - x_d), theta_dot likewise.

    Arrays (n,) or floats alike. Singular at cos(theta) = 0; y is not an output, so a lateral offset
    is only corrected through theta_d. The paper's "theta_d_dot - k_theta e_x" is read as e_theta
    (docs/models.md §1.3d).
    """
    v = (ref.dp[0] - k_x * (x - ref.p[0])) / np.cos(theta)
    w = ref.omega - k_theta * wrap(theta - ref.theta)
    return v, w


@register_controller()
class DynamicStaticFL(Controller):
    name = "dynamic_static_fl"
    role = "leader"
    source = "seed 004 eq. 10-16 and §3 'switching control' (García et al.); docs/models.md §1.3c-e"
    description = "DFL away from stops, static (x, theta) linearization near xi = 0, bumpless switching"
    kinds = (UNICYCLE, OMNIDIRECTIONAL, CAR_LIKE)
    defaults: ClassVar[dict[str, Any]] = {
        **DynamicFL.defaults,
        "k_x": 2.0,
        "k_theta": 2.0,
        "xi_off": 0.01,
        "xi_on": 0.02,
        "v_sw": 0.015,
        "cos_min": 0.2,
        "blend_time": 0.5,
    }
    gain_ranges: ClassVar[dict[str, GainRange]] = {
        **DynamicFL.gain_ranges,
        "k_x": positive("the static (x, theta) linearization converges for k_x > 0"),
        "k_theta": positive("the static (x, theta) linearization converges for k_theta > 0"),
        "xi_off": positive("speed below which the static law takes over"),
        "xi_on": positive("speed above which the dynamic law returns"),
        "v_sw": non_negative("reference speed of the switch"),
        "cos_min": between(0.0, 1.0, "a cosine bound of the static law's heading condition"),
        "blend_time": non_negative("bumpless transfer time [s]"),
    }
    signals = ("xi", "mode", "e_x", "e_y")

    def setup(self) -> None:
        laws = self.members
        self.row_gains = dict(zip(DynamicStaticFL.defaults, gain_rows(laws, *DynamicStaticFL.defaults), strict=True))
        self.dt = np.array([law.control_period for law in laws])
        n = len(laws)
        self.xi = self.mode = np.full(n, np.nan)
        self.e = (self.xi, self.xi)
        self.last: np.ndarray | None = None  # (n, 2) the commands sent at the previous step
        self.offset, self.t_switch = np.zeros((n, 2)), np.full(n, -np.inf)

    def reset_rows(self, obs: BatchObservation) -> None:
        n = len(obs.own)
        assert obs.reference is not None  # a leader group always gets the reference
        self.xi = initial_speed(obs.own, obs.reference)
        self.mode = np.full(n, DYNAMIC)
        self.last, self.offset, self.t_switch = None, np.zeros((n, 2)), np.full(n, -np.inf)
        self.e = (np.zeros(n), np.zeros(n))

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        ref, own, g, xi = obs.reference, obs.own, self.row_gains, self.xi
        assert ref is not None  # a leader group always gets the reference
        x, y, theta = own[:, 0], own[:, 1], own[:, 2]
        c, s = np.cos(theta), np.sin(theta)
        self.e = (ref.p[0] - x, ref.p[1] - y)
        mode = self._next_mode(ref, c)
        dynamic = mode == DYNAMIC
        xi_dot, w = dfl_command(*dfl_inputs(ref, x, y, c, s, xi, g), c, s, xi, g["xi_min"])
        with np.errstate(divide="ignore", invalid="ignore"):  # rows at cos(theta) = 0 run the dynamic law
            static = static_fl(ref, x, theta, g["k_x"], g["k_theta"])
        law = np.where(dynamic[:, None], np.column_stack([xi, w]), np.column_stack(static))
        if self.last is not None:
            # Bumpless transfer: start from the last command sent and let the difference decay to zero.
            switched = mode != self.mode
            self.offset = np.where(switched[:, None], self.last - law, self.offset)
            self.t_switch = np.where(switched, obs.t, self.t_switch)
        self.mode = mode
        cmd = law + self._fade(obs.t)[:, None] * self.offset
        # xi follows the speed actually commanded in the static mode, so a return to DFL starts with v = xi.
        self.xi = np.where(dynamic, xi + self.dt * xi_dot, cmd[:, 0])
        self.last = cmd
        return cmd

    def _next_mode(self, ref: ReferenceSample, cos_theta: np.ndarray) -> np.ndarray:
        g, speed = self.row_gains, np.abs(self.xi)
        slow = (speed < g["xi_off"]) | (abs(ref.v) < g["v_sw"])
        fast = (speed > g["xi_on"]) & (abs(ref.v) >= g["v_sw"])
        kept = np.where(self.mode == DYNAMIC, np.where(slow, STATIC, DYNAMIC), np.where(fast, DYNAMIC, STATIC))
        return np.where(np.abs(cos_theta) < g["cos_min"], DYNAMIC, kept)

    def _fade(self, t: float) -> np.ndarray:
        """max(0, 1 - (t - t_switch) / blend_time), 0 without a blend time: the offset's weight."""
        blend = self.row_gains["blend_time"]
        fading = blend > 0.0
        left = 1.0 - (t - self.t_switch) / np.where(fading, blend, 1.0)
        return np.where(fading & (left > 0.0), left, 0.0)

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        return {"xi": self.xi, "mode": self.mode, "e_x": self.e[0], "e_y": self.e[1]}
