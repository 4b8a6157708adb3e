"""Shojaei (2017), seed 003 eqs. 14-22: saturated feedback-linearizing formation law with an RBFNN,
adaptive robust gains and a saturated velocity observer; poses only, no velocity sensing.

Reconstruction (docs/models.md §5.3; derivation and every choice in docs/seed003.md): each robot
drives its output h onto its slot point h_d. Type (2,0): h is the look-ahead point
P = p + d e(θ) (eq. 7 with L = d, ρ = 0); type (1,1): h = p + (d - l_s) e(θ) + l_s e(θ + β_s),
which equals P at β_s = 0 (docs/models.md §5.2, last bullet). h_d = p_L + l_d e(θ_L + ψ_d), the project's
l-ψ slot, rigid in the leader frame, so the loop's recorded position error is the law's own.
Per control period, with r̂ = (ẑ - ḣ_d) + Λ Tanh(e):
u = sat(Ĝ_h⁻¹[ḧ_d - Λ Cosh⁻²(e)(ẑ - ḣ_d) - f̂ - K Tanh(r̂) - â ⊙ Tanh(r̂/ε)]).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from formation_mj.control.base import Command, Controller, FormationSlot, Observation, RobotState
from formation_mj.control.gains import between, flag, positive
from formation_mj.control.geometry import rot
from formation_mj.control.laws.rbf_dsmc_omni import offset_derivatives
from formation_mj.control.nn import update_box, velocity_network
from formation_mj.control.observers import SaturatedVelocityObserver
from formation_mj.control.output import (
    CarLikeDynamics,
    CarLikeOutput,
    DiffDriveOutput,
    J,
    UnicycleDynamics,
    reference_point,
)
from formation_mj.control.registry import register_controller
from formation_mj.kinds import CAR_LIKE, UNICYCLE
from formation_mj.params import RobotParams


def slot_reference(leader: RobotState, slot: FormationSlot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h_d, ḣ_d, ḧ_d) of the slot point h_d = p_L + R(θ_L) l*, l* = l_d e(ψ_d), from the leader's state.

    With V = (u, w) the leader's body velocity and (a, 0) its body acceleration (w held constant):
    ḣ_d = R(V + ω J l* + l̇*),  ḧ_d = R((a, 0) + ω J V + α J l* - ω² l* + 2 ω J l̇* + l̈*).
    l_d = 0 gives the virtual leader's own point: v e(θ), a e(θ) + v ω e⊥(θ).
    """
    off, d_off, dd_off = offset_derivatives(slot)
    r = rot(leader.theta)
    vel = np.array([leader.u, leader.w])
    om = leader.omega
    h_d = leader.position + r @ off
    hd_dot = r @ (vel + om * (J @ off) + d_off)
    hd_ddot = r @ (np.array([leader.a, 0.0]) + om * (J @ vel) + leader.alpha * (J @ off) - om * om * off
                   + 2.0 * om * (J @ d_off) + dd_off)
    return h_d, hd_dot, hd_ddot


def effective_torque_limit(params: RobotParams, tau_max: float) -> float:
    """The law's per-wheel τ_max: the gain, capped by the motor's current-limited torque."""
    return float(min(tau_max, params.motor.torque_limit))


class UnicycleChannel:
    """Type (2,0): h = P (p_b = (d, 0)), inputs u = wheel torques (left, right)."""

    def __init__(self, params: RobotParams, tau_max: float):
        if params.lookahead <= 0.0:
            raise ValueError(f"robot {params.name!r}: seed 003 needs a look-ahead d > 0 (det Φ = d)")
        self.output = DiffDriveOutput(reference_point(params.lookahead, 0.0, 0.0))
        self.dynamics = UnicycleDynamics(params)
        self.tau_max = tau_max

    def reset(self, own: RobotState) -> None:
        """No internal state."""

    def h(self, own: RobotState) -> np.ndarray:
        return self.output.h(np.array([own.x, own.y, own.theta]))

    def velocities(self, own: RobotState, h_dot: np.ndarray) -> np.ndarray:
        """ν = (v, ω) = Φ⁻¹ ḣ: also the NN input (docs/seed003.md §3)."""
        return self.output.velocity(own.theta, h_dot)

    def nn_input(self, own: RobotState, nu: np.ndarray) -> np.ndarray:
        return nu

    def known_drift(self, own: RobotState, nu: np.ndarray) -> np.ndarray:
        """Nothing: the whole drift f_h is the NN's (docs/models.md's reading of eq. 12)."""
        return np.zeros(2)

    def gain(self, own: RobotState) -> np.ndarray:
        """Ĝ_h = Φ M_ν⁻¹ B."""
        return self.dynamics.decoupling_matrix(self.output, own.theta)

    def solve(self, own: RobotState, h_acc: np.ndarray) -> np.ndarray:
        """τ = Ĝ_h⁻¹ ḧ_cmd = B⁻¹ M_ν Φ⁻¹ ḧ_cmd, wheel order of `RobotParams` (left, right)."""
        nu_dot = self.output.velocity(own.theta, h_acc)
        wrench = np.array([self.dynamics.m_e * nu_dot[0], self.dynamics.i_e * nu_dot[1]])
        return np.linalg.solve(self.dynamics.B, wrench)

    def limit(self, own: RobotState, u: np.ndarray, dt: float) -> tuple[np.ndarray, bool]:
        """(applied u, was anything cut)."""
        clipped = np.clip(u, -self.tau_max, self.tau_max)
        return clipped, bool(np.any(clipped != u))

    def command(self, u: np.ndarray) -> Command:
        return Command("wheel_torque", u)

    def applied(self, command: Command) -> np.ndarray | None:
        return np.asarray(command.values, float) if command.kind == "wheel_torque" else None


class CarLikeChannel:
    """Type (1,1): h = p + (d - l_s) e(θ) + l_s e(θ + β_s), inputs u = (rear-axle torque T, ω̇_s).

    The law integrates its steering acceleration into the steering-rate command ω_s of a
    `drive_steer` command (dynamic extension, docs/seed003.md §8); ω_s is bounded by the robot's
    steering rate limit, the angle by its steering limit, T by 2 τ_max (two rear motors).
    0 < l_s <= d keeps p_bx = d - l_s >= 0, where det Φ = l_s (cos β_s + tan β_s sin β_s p_bx / L_w) > 0
    for every steering angle.
    """

    def __init__(self, params: RobotParams, tau_max: float, steer_arm: float, steer_accel_max: float):
        if params.kind != CAR_LIKE:
            raise ValueError(f"robot {params.name!r} is not car-like")
        if not 0.0 < steer_arm <= params.lookahead + 1e-9:  # the compiled site position carries rounding
            raise ValueError(f"steer_arm must be in (0, lookahead = {params.lookahead:g}] m, got {steer_arm:g}")
        self.params = params
        self.output = CarLikeOutput(reference_point(max(params.lookahead - steer_arm, 0.0), 0.0, 0.0),
                                    params.wheelbase, steer_arm)
        self.dynamics = CarLikeDynamics(params)
        self.tau_max = tau_max
        self.axle_max = params.n_wheels * tau_max
        self.accel_max = float(steer_accel_max)
        self.rate = 0.0  # the steering-rate command in force (the extension's state)
        self._next_rate = 0.0

    def reset(self, own: RobotState) -> None:
        self.rate = self._next_rate = 0.0

    def h(self, own: RobotState) -> np.ndarray:
        return self.output.h(np.array([own.x, own.y, own.theta]), own.steer)

    def velocities(self, own: RobotState, h_dot: np.ndarray) -> np.ndarray:
        """η = (v, ω_s) = Φ⁻¹ ḣ."""
        return self.output.velocity(own.theta, own.steer, h_dot)

    def nn_input(self, own: RobotState, eta: np.ndarray) -> np.ndarray:
        """(v̂, yaw rate v̂ tan β_s / L_w): the same body-velocity grid as the unicycle's."""
        return np.array([eta[0], eta[0] * np.tan(own.steer) / self.params.wheelbase])

    def known_drift(self, own: RobotState, eta: np.ndarray) -> np.ndarray:
        """Φ̇ η̂ with the law's own ω_s: the steering kinematics are exact, the NN learns the rest [T]."""
        return self.dynamics.drift(self.output, own.theta, own.steer, np.array([eta[0], self.rate]))

    def gain(self, own: RobotState) -> np.ndarray:
        return self.dynamics.decoupling_matrix(self.output, own.theta, own.steer)

    def solve(self, own: RobotState, h_acc: np.ndarray) -> np.ndarray:
        return np.linalg.solve(self.gain(own), h_acc)

    def limit(self, own: RobotState, u: np.ndarray, dt: float) -> tuple[np.ndarray, bool]:
        p = self.params
        torque = float(np.clip(u[0], -self.axle_max, self.axle_max))
        rate = self.rate + float(np.clip(u[1], -self.accel_max, self.accel_max)) * dt
        rate = float(np.clip(rate, -p.steer_rate_limit, p.steer_rate_limit))
        # no rate that would carry the wheel past its lock within the period
        rate = float(np.clip(rate, (-p.steer_limit - own.steer) / dt, (p.steer_limit - own.steer) / dt))
        applied = np.array([torque, (rate - self.rate) / dt])
        self._next_rate = rate
        return applied, bool(np.any(np.abs(applied - u) > 1e-12))

    def command(self, u: np.ndarray) -> Command:
        self.rate = self._next_rate
        return Command("drive_steer", np.array([u[0], self.rate]))

    def applied(self, command: Command) -> np.ndarray | None:
        return None  # command limits never cut drive_steer: the law's own u is the one applied


def make_channel(params: RobotParams, gains: Mapping[str, Any]) -> UnicycleChannel | CarLikeChannel:
    """The output channel of a robot type, with the law's torque limit."""
    tau_max = effective_torque_limit(params, float(gains["tau_max"]))
    if params.kind == CAR_LIKE:
        return CarLikeChannel(params, tau_max, float(gains["steer_arm"]), float(gains["steer_accel_max"]))
    return UnicycleChannel(params, tau_max)


class OutputFeedbackBase(Controller):
    """Shared bookkeeping of the two seed 003 laws: output channel, slot reference, torque limit.

    Reads the own pose only (x, y, θ, and β_s for a car-like robot): output-feedback designs.
    """

    role = "follower"
    kinds = (UNICYCLE,)

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        reason = self.unsupported(params.name, params.robot_type, params.kind)
        if reason is not None:
            raise ValueError(reason)
        self.channel = make_channel(params, self.gains)
        self.tau_max = self.channel.tau_max


class _ObserverInput(NamedTuple):
    """What one explicit Euler step of the observer needs from the control step that precedes it."""

    h: np.ndarray
    gain: np.ndarray
    f_hat: np.ndarray
    u: np.ndarray


@register_controller()
class ShojaeiNNOF(OutputFeedbackBase):
    """Seed 003's neural adaptive output-feedback follower (types (2,0) and (1,1))."""

    name = "shojaei_nn_of"
    source = "seed 003 eqs. 7, 14-22 (Shojaei 2017, IET CTA 11(4)); reconstruction, docs/models.md §5.3"
    description = "saturated FL of the look-ahead point onto its slot + RBFNN + adaptive robust term + saturated observer"
    kinds = (UNICYCLE, CAR_LIKE)
    defaults = {
        "Lambda": 1.0,
        "K": 5.0,
        "eps": 0.05,
        "gamma_W": 10.0,
        "W_max": 50.0,
        "gamma_a": 1.0,
        "a_max": 10.0,
        "k_o1": 1.0,
        "k_o2": 10.0,
        "eps_o": 0.05,
        "tau_max": 5.0,
        "nn_v_range": 1.5,
        "nn_w_range": 1.0,
        "nn_grid": 5,
        "nn_sigma": 1.0,
        "observer_nn": True,
        "freeze_on_saturation": True,
        "steer_arm": 0.3,
        "steer_accel_max": 20.0,
    }
    gain_ranges = {
        "Lambda": positive("filtered error e_dot + Lambda e is Hurwitz for Lambda > 0"),
        "K": positive("Lyapunov function decreases for K > 0"),
        "eps": positive("smoothing of the robustifying term"),
        "gamma_W": positive("NN weight adaptation rate"),
        "W_max": positive("projection bound of the NN weights"),
        "gamma_a": positive("adaptation rate of the actuator parameter"),
        "a_max": positive("projection bound of the actuator parameter"),
        "k_o1": positive("observer gain, positive for a stable observer"),
        "k_o2": positive("observer gain, positive for a stable observer"),
        "eps_o": positive("observer smoothing"),
        "tau_max": positive("torque bound [N m]"),
        "nn_v_range": positive("half-width of the NN's speed grid"),
        "nn_w_range": positive("half-width of the NN's yaw-rate grid"),
        "nn_grid": between(1, 100, "nodes per axis of the NN grid", integer=True),
        "nn_sigma": positive("width of the NN's Gaussian nodes"),
        "observer_nn": flag("NN term in the observer"),
        "freeze_on_saturation": flag("stop adapting while saturated"),
        "steer_arm": positive("steering arm length [m]"),
        "steer_accel_max": positive("steering acceleration bound"),
    }
    signals = ("e1", "e2", "zhat1", "zhat2", "W_norm", "a1", "a2")

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        g = self.gains
        self.nn = velocity_network(g)
        self.observer = SaturatedVelocityObserver(g["k_o1"], g["k_o2"], g["eps_o"])
        self.a_hat = np.zeros(2)
        self._e = np.zeros(2)
        self._pending: _ObserverInput | None = None

    def reset(self, obs: Observation) -> None:
        self.channel.reset(obs.own)
        self.observer.reset(self.channel.h(obs.own))
        self.nn.W[:] = 0.0
        self.a_hat = np.zeros(2)
        self._pending = None

    def step(self, obs: Observation) -> Command:
        if self._pending is not None:
            self._propagate_observer()
        g, ch, own = self.gains, self.channel, obs.own
        h = ch.h(own)
        h_d, hd_dot, hd_ddot = slot_reference(obs.leader, obs.goal)
        e = h - h_d
        z_hat = self.observer.z_hat
        e_dot = z_hat - hd_dot
        r_hat = e_dot + g["Lambda"] * np.tanh(e)

        # NN input: estimated body velocities; the drift is R(θ) f_b(ν) (docs/seed003.md §3).
        eta_hat = ch.velocities(own, z_hat)
        phi = self.nn.features(ch.nn_input(own, eta_hat))
        R = rot(own.theta)
        f_nn = R @ self.nn.output(phi)
        f_known = ch.known_drift(own, eta_hat)

        h_acc = (
            hd_ddot
            - g["Lambda"] * (1.0 - np.tanh(e) ** 2) * e_dot
            - f_nn
            - f_known
            - g["K"] * np.tanh(r_hat)
            - self.a_hat * np.tanh(r_hat / g["eps"])
        )
        u_raw = ch.solve(own, h_acc)
        u, cut = ch.limit(own, u_raw, self.control_period)

        # Conditional integration: while an input saturates, r̂ cannot follow the commanded
        # dynamics and the updates would wind Ŵ up into a wrong, slowly unlearned drift (docs §4.3).
        if not (g["freeze_on_saturation"] and cut):
            self.nn.update_projection(phi, R.T @ r_hat, g["gamma_W"], g["W_max"], self.control_period)
            self.a_hat = update_box(self.a_hat, g["gamma_a"] * r_hat * np.tanh(r_hat / g["eps"]), g["a_max"], self.control_period)

        self._e = e
        f_model = (f_nn if g["observer_nn"] else 0.0) + f_known
        self._pending = _ObserverInput(h, ch.gain(own), f_model, u)
        return ch.command(u)

    def applied(self, command: Command) -> None:
        # The observer must see the input actually applied after the loop's command limits.
        u = self.channel.applied(command)
        if self._pending is not None and u is not None:
            self._pending = self._pending._replace(u=u)

    def _propagate_observer(self) -> None:
        p = self._pending
        self.observer.step(p.h, p.gain @ p.u + p.f_hat, self.control_period)
        self._pending = None

    def diagnostics(self) -> dict[str, float]:
        z = self.observer.z_hat
        return {
            "e1": float(self._e[0]),
            "e2": float(self._e[1]),
            "zhat1": float(z[0]),
            "zhat2": float(z[1]),
            "W_norm": self.nn.norm,
            "a1": float(self.a_hat[0]),
            "a2": float(self.a_hat[1]),
        }
