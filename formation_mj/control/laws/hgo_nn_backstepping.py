"""Seed 003's comparison controller (eq. 47): Tee & Ge (2006) NN backstepping with a high-gain
observer and a feed-forward RBF approximator of reference signals; poses only.

Reconstruction (docs/models.md §5.4, docs/seed003.md §5), on the same output h (the look-ahead
point) and slot point h_d as `shojaei_nn_of`: z1 = h - h_d, α1 = ḣ_d - K1 z1, z2 = ĥ̇ - α1,
τ = sat(Ĝ_h⁻¹[-z1 - K2 z2 + α̇1 - R(θ) Ŵᵀ S(Z_d)], τ_max), Ŵ̇ = Γ(S (R(θ)ᵀ z2)ᵀ - σ_w Ŵ).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from formation_mj.control.base import Command, Observation
from formation_mj.control.gains import between, flag, non_negative, positive
from formation_mj.control.geometry import rot
from formation_mj.control.laws.shojaei_nn_of import OutputFeedbackBase, slot_reference
from formation_mj.control.nn import velocity_network
from formation_mj.control.observers import HighGainObserver
from formation_mj.control.registry import register_controller
from formation_mj.params import RobotParams


@register_controller()
class HGONNBackstepping(OutputFeedbackBase):
    """High-gain-observer NN backstepping follower (type (2,0)), the baseline of claim C003-5."""

    name = "hgo_nn_backstepping"
    source = "seed 003 eq. 47 (Tee & Ge 2006, IEEE TCST 14(4)); reconstruction, docs/models.md §5.4"
    description = "backstepping of the look-ahead point onto its slot + high-gain observer + feed-forward RBFNN"
    defaults = {
        "K1": 2.0,
        "K2": 2.0,
        "gamma_W": 0.5,
        "sigma_W": 0.2,
        "hgo_eps": 0.05,
        "hgo_lambda1": 2.0,
        "hgo_substep": 1e-3,
        "init_from_output": True,
        "tau_max": 5.0,
        "nn_v_range": 1.5,
        "nn_w_range": 1.0,
        "nn_grid": 5,
        "nn_sigma": 1.0,
    }
    gain_ranges = {
        "K1": positive("backstepping Lyapunov function decreases for K1 > 0"),
        "K2": positive("backstepping Lyapunov function decreases for K2 > 0"),
        "gamma_W": positive("NN weight adaptation rate"),
        "sigma_W": non_negative("sigma-modification keeps the weights bounded (0: none)"),
        "hgo_eps": positive("high-gain observer parameter epsilon, small and positive"),
        "hgo_lambda1": positive("observer polynomial coefficient, Hurwitz for lambda1 > 0"),
        "hgo_substep": positive("observer integration step [s]"),
        "init_from_output": flag("start the observer at the measured output"),
        "tau_max": positive("torque bound [N m]"),
        "nn_v_range": positive("half-width of the NN's speed grid"),
        "nn_w_range": positive("half-width of the NN's yaw-rate grid"),
        "nn_grid": between(1, 100, "nodes per axis of the NN grid", integer=True),
        "nn_sigma": positive("width of the NN's Gaussian nodes"),
    }
    signals = ("e1", "e2", "hdot_hat1", "hdot_hat2", "W_norm")

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        g = self.gains
        self.nn = velocity_network(g)
        self.observer = HighGainObserver(g["hgo_eps"], g["hgo_lambda1"], g["hgo_substep"])
        self._z1 = np.zeros(2)
        self._started = False

    def reset(self, obs: Observation) -> None:
        h0 = self.channel.h(obs.own)
        # π₁(0) = h(0) removes the peaking caused by the initial output error alone; False keeps π(0) = 0.
        self.observer.reset(h0 if self.gains["init_from_output"] else np.zeros(2))
        self.nn.W[:] = 0.0
        self._started = False

    def step(self, obs: Observation) -> Command:
        g, own = self.gains, obs.own
        h = self.channel.h(own)
        # Digital implementation: the newest sample is held over the last period, then used.
        if self._started:
            self.observer.step(h, self.control_period)
        self._started = True
        h_dot_hat = self.observer.h_dot

        h_d, hd_dot, hd_ddot = slot_reference(obs.leader, obs.goal)
        z1 = h - h_d
        alpha1 = hd_dot - g["K1"] * z1
        z2 = h_dot_hat - alpha1
        alpha1_dot = hd_ddot - g["K1"] * (h_dot_hat - hd_dot)

        # Feed-forward approximator: reference signals only (the virtual leader's v, ω), body frame.
        S = self.nn.features(np.array([obs.leader.v, obs.leader.omega]))
        R = rot(own.theta)
        h_acc = -z1 - g["K2"] * z2 + alpha1_dot - R @ self.nn.output(S)
        u, _ = self.channel.limit(own, self.channel.solve(own, h_acc), self.control_period)
        self.nn.update_sigma(S, R.T @ z2, g["gamma_W"], g["sigma_W"], self.control_period)

        self._z1 = z1
        return self.channel.command(u)

    def diagnostics(self) -> dict[str, float]:
        hd = self.observer.h_dot
        return {
            "e1": float(self._z1[0]),
            "e2": float(self._z1[1]),
            "hdot_hat1": float(hd[0]),
            "hdot_hat2": float(hd[1]),
            "W_norm": self.nn.norm,
        }
