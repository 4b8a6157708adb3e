"""Dynamic-static switching tracker, seed 004's winner: DFL (eq. 10-13) with the static law of eq. 14-16.

The switching thresholds, the forced-dynamic band |cos th| < 0.2 and the bumpless transfer (xi re-initialised
to the commanded speed, plus a linearly decaying command offset) are testbed choices (docs/models.md §1.3e);
see docs/trackers.md for why the transfer is continuous.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from formation_mj.control.base import Command, Controller, Observation, ReferenceSample, RobotState
from formation_mj.control.gains import GainRange, between, non_negative, positive
from formation_mj.control.geometry import wrap
from formation_mj.control.laws.dynamic_fl import DynamicFL, dfl_command, dfl_inputs, initial_speed
from formation_mj.control.registry import register_controller
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE

DYNAMIC, STATIC = 1.0, 0.0


def static_fl(ref: ReferenceSample, own: RobotState, gains: dict[str, Any]) -> np.ndarray:
    """(v, w) of seed 004 eq. 14-16 on the outputs (x, theta): x_dot = x_dot_d - k_x (x - x_d), theta_dot likewise.

    Singular at cos(theta) = 0; y is not an output, so a lateral offset is only corrected through theta_d.
    The paper's "theta_d_dot - k_theta e_x" is read as e_theta (docs/models.md §1.3d).
    """
    v = (ref.dp[0] - gains["k_x"] * (own.x - ref.p[0])) / np.cos(own.theta)
    w = ref.omega - gains["k_theta"] * wrap(own.theta - ref.theta)
    return np.array([v, w])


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

    def reset(self, obs: Observation) -> None:
        self.xi = initial_speed(obs)
        self.mode = DYNAMIC
        self._last: np.ndarray | None = None
        self._offset = np.zeros(2)
        self._t_switch = -np.inf
        self._e = (0.0, 0.0)

    def step(self, obs: Observation) -> Command:
        ref, own, g = obs.goal, obs.own, self.gains
        self._e = (float(ref.p[0] - own.x), float(ref.p[1] - own.y))
        mode = self._next_mode(ref, own)
        xi_dot = 0.0
        if mode == DYNAMIC:
            xi_dot, w = dfl_command(dfl_inputs(ref, own, self.xi, g), own.theta, self.xi, g["xi_min"])
            law = np.array([self.xi, w])
        else:
            law = static_fl(ref, own, g)
        if mode != self.mode and self._last is not None:
            # Bumpless transfer: start from the last command sent and let the difference decay to zero.
            self._offset = self._last - law
            self._t_switch = obs.t
        self.mode = mode
        fade = max(0.0, 1.0 - (obs.t - self._t_switch) / g["blend_time"]) if g["blend_time"] > 0 else 0.0
        cmd = law + fade * self._offset
        if mode == DYNAMIC:
            self.xi += self.control_period * xi_dot
        else:
            # xi follows the speed actually commanded, so a return to DFL starts with v = xi, no jump.
            self.xi = float(cmd[0])
        self._last = cmd
        return Command("velocity", cmd)

    def _next_mode(self, ref: ReferenceSample, own: RobotState) -> float:
        g = self.gains
        if abs(np.cos(own.theta)) < g["cos_min"]:
            return DYNAMIC
        if self.mode == DYNAMIC:
            slow = abs(self.xi) < g["xi_off"] or abs(ref.v) < g["v_sw"]
            return STATIC if slow else DYNAMIC
        fast = abs(self.xi) > g["xi_on"] and abs(ref.v) >= g["v_sw"]
        return DYNAMIC if fast else STATIC

    def diagnostics(self) -> dict[str, float]:
        e = getattr(self, "_e", (np.nan, np.nan))
        return {"xi": getattr(self, "xi", np.nan), "mode": getattr(self, "mode", np.nan), "e_x": e[0], "e_y": e[1]}
