"""Seed 003's comparison controller (eq. 47): Tee & Ge (2006) NN backstepping with a high-gain
observer and a feed-forward RBF approximator of reference signals; poses only.

Reconstruction (docs/models.md §5.4, docs/seed003.md §5), on the same output h (the look-ahead
point) and slot point h_d as `shojaei_nn_of`: z1 = h - h_d, α1 = ḣ_d - K1 z1, z2 = ĥ̇ - α1,
τ = sat(Ĝ_h⁻¹[-z1 - K2 z2 + α̇1 - R(θ) Ŵᵀ S(Z_d)], τ_max), Ŵ̇ = Γ(S (R(θ)ᵀ z2)ᵀ - σ_w Ŵ).
One implementation on arrays serves every robot of the law at once (`step_rows`: one observer and
network per row, each with its own sub-steps and network size); one robot alone runs it as a block
of one (`Controller.step`).
"""

from __future__ import annotations

from typing import cast

import numpy as np

from formation_mj.control.base import BatchObservation
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import between, flag, gain_rows, non_negative, positive
from formation_mj.control.geometry import matvec, rotations
from formation_mj.control.laws.shojaei_nn_of import (
    OutputFeedbackBase,
    block_channel,
    slot_references,
    steer_rows,
)
from formation_mj.control.nn import VelocityNetworks
from formation_mj.control.observers import HighGainObserver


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

    command_width = 2

    def setup(self) -> None:
        laws = self.members
        self.channel = block_channel(cast("tuple[OutputFeedbackBase, ...]", laws))  # a block's members are of its class
        self.command_kind = self.channel.kind
        self.K1, self.K2 = (g[:, None] for g in gain_rows(laws, "K1", "K2"))
        self.gamma_W, self.sigma_W = gain_rows(laws, "gamma_W", "sigma_W")
        self.init_from_output = np.array([bool(law.gains["init_from_output"]) for law in laws])
        self.period = np.array([law.control_period for law in laws])
        self.nn = VelocityNetworks([law.gains for law in laws])
        self.observer = HighGainObserver(*gain_rows(laws, "hgo_eps", "hgo_lambda1", "hgo_substep"))
        self._z1 = np.zeros((len(laws), 2))
        self._started = False

    def reset_rows(self, obs: BatchObservation) -> None:
        h0 = self.channel.point(obs.own[:, :3], steer_rows(obs))
        # π₁(0) = h(0) removes the peaking caused by the initial output error alone; False keeps π(0) = 0.
        self.observer.reset(np.where(self.init_from_output[:, None], h0, 0.0))
        self.nn.reset()
        self._started = False

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        ch, own, steer = self.channel, obs.own, steer_rows(obs)
        theta = own[:, 2]
        h = ch.point(own[:, :3], steer)
        # Digital implementation: the newest sample is held over the last period, then used.
        if self._started:
            self.observer.step(h, self.period[:, None])
        self._started = True
        h_dot_hat = self.observer.h_dot

        assert obs.leader is not None and obs.slots is not None  # a follower group always gets its leaders' rows and slots
        h_d, hd_dot, hd_ddot = slot_references(obs.leader, obs.slots)
        z1 = h - h_d
        alpha1 = hd_dot - self.K1 * z1
        z2 = h_dot_hat - alpha1
        alpha1_dot = hd_ddot - self.K1 * (h_dot_hat - hd_dot)

        # Feed-forward approximator: reference signals only (the virtual leader's v, ω), body frame.
        S = self.nn.features(obs.leader[:, [3, 5]])
        R = rotations(theta)
        h_acc = -z1 - self.K2 * z2 + alpha1_dot - matvec(R, self.nn.output(S))
        _, _, values = ch.limit(steer, ch.solve(theta, steer, h_acc), self.period)
        self.nn.update_sigma(S, matvec(np.swapaxes(R, -1, -2), z2), self.gamma_W, self.sigma_W, self.period)

        self._z1 = z1
        return values

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        z1, hd = self._z1, self.observer.h_dot
        return {"e1": z1[:, 0], "e2": z1[:, 1], "hdot_hat1": hd[:, 0], "hdot_hat2": hd[:, 1], "W_norm": self.nn.norm}
