"""Shojaei (2017), seed 003 eqs. 14-22: saturated feedback-linearizing formation law with an RBFNN,
adaptive robust gains and a saturated velocity observer; poses only, no velocity sensing.

Reconstruction (docs/models.md §5.3; derivation and every choice in docs/seed003.md): each robot
drives its output h onto its slot point h_d. Type (2,0): h is the look-ahead point
P = p + d e(θ) (eq. 7 with L = d, ρ = 0); type (1,1): h = p + (d - l_s) e(θ) + l_s e(θ + β_s),
which equals P at β_s = 0 (docs/models.md §5.2, last bullet). h_d = p_L + l_d e(θ_L + ψ_d), the project's
l-ψ slot, rigid in the leader frame, so the loop's recorded position error is the law's own.
Per control period, with r̂ = (ẑ - ḣ_d) + Λ Tanh(e):
u = sat(Ĝ_h⁻¹[ḧ_d - Λ Cosh⁻²(e)(ẑ - ḣ_d) - f̂ - K Tanh(r̂) - â ⊙ Tanh(r̂/ε)]).
One implementation on arrays serves every robot of the law at once (`step_rows`: one observer, network
and â per row, the rows of one network size in one array pass); one robot alone runs it as a block
of one (`Controller.step`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, NamedTuple, cast

import numpy as np

from formation_mj.control.base import BatchObservation, Controller, FormationSlot, RobotState
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import between, flag, gain_rows, positive, rate
from formation_mj.control.geometry import matvec, pair, rotations
from formation_mj.control.laws.gao_smc import slot_offset_derivatives
from formation_mj.control.nn import VelocityNetworks, update_box
from formation_mj.control.observers import SaturatedVelocityObserver
from formation_mj.control.output import (
    CarLikeDynamics,
    CarLikeOutput,
    DiffDriveOutput,
    J,
    UnicycleDynamics,
    reference_point,
    solve,
    stacked,
)
from formation_mj.kinds import CAR_LIKE, UNICYCLE
from formation_mj.params import RobotParams


def slot_references(leader: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h_d, ḣ_d, ḧ_d), each (n, 2), of the slot points h_d = p_L + R(θ_L) l*, l* = l_d e(ψ_d), from the
    leaders' state rows (n, 8) (`STATE_COLUMNS`) and the slot rows (n, 4) (l_d, ψ_d, l̇_d, ψ̇_d).

    With V = (u, w) the leader's body velocity and (a, 0) its body acceleration (w held constant):
    ḣ_d = R(V + ω J l* + l̇*),  ḧ_d = R((a, 0) + ω J V + α J l* - ω² l* + 2 ω J l̇* + l̈*).
    l_d = 0 gives the virtual leader's own point: v e(θ), a e(θ) + v ω e⊥(θ).
    """
    off, d_off, dd_off = slot_offset_derivatives(slots)
    r = rotations(leader[:, 2])
    vel = np.ascontiguousarray(leader[:, 3:5])
    om, alpha = leader[:, 5:6], leader[:, 7:8]
    acc = pair(leader[:, 6], 0.0)
    j_off = matvec(J, off)
    h_d = leader[:, :2] + matvec(r, off)
    hd_dot = matvec(r, vel + om * j_off + d_off)
    hd_ddot = matvec(r, acc + om * matvec(J, vel) + alpha * j_off - om * om * off + 2.0 * om * matvec(J, d_off) + dd_off)
    return h_d, hd_dot, hd_ddot


def slot_reference(leader: RobotState, slot: FormationSlot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h_d, ḣ_d, ḧ_d), each (2,), of one robot's slot point: its row of `slot_references`."""
    row = np.array([[leader.x, leader.y, leader.theta, leader.u, leader.w, leader.omega, leader.a, leader.alpha]])
    h_d, hd_dot, hd_ddot = slot_references(row, np.array([[slot.l_d, slot.psi_d, slot.dl_d, slot.dpsi_d]]))
    return h_d[0], hd_dot[0], hd_ddot[0]


def effective_torque_limit(params: RobotParams, tau_max: float) -> float:
    """The law's per-wheel τ_max: the gain, capped by the motor's current-limited torque."""
    return float(min(tau_max, params.motor.torque_limit))


class UnicycleChannel:
    """Type (2,0): h = P (p_b = (d, 0)), inputs u = wheel torques (left, right).

    Built for one robot; `stack` makes the channel of a block's rows, on which every other method
    works: (n, 3) poses, (n,) headings θ and steering angles β_s (unused here), (n, 2) vectors.
    """

    kind = "wheel_torque"

    def __init__(self, params: RobotParams, tau_max: float):
        if params.lookahead <= 0.0:
            raise ValueError(f"robot {params.name!r}: seed 003 needs a look-ahead d > 0 (det Φ = d)")
        self.output = DiffDriveOutput(reference_point(params.lookahead, 0.0, 0.0))
        self.dynamics = UnicycleDynamics(params)
        self.tau_max: float | np.ndarray = tau_max  # a float per robot, (n,) in a stacked channel

    @classmethod
    def stack(cls, channels: Sequence[UnicycleChannel]) -> UnicycleChannel:
        """The channel of the robots of `channels`, row j robot j."""
        out = copy.copy(channels[0])
        out.output, out.dynamics = stacked([c.output for c in channels]), stacked([c.dynamics for c in channels])
        out.tau_max = np.array([c.tau_max for c in channels], float)
        return out

    def reset(self) -> None:
        """No internal state."""

    def h(self, own: RobotState) -> np.ndarray:
        """h of one robot (a channel built for one)."""
        return self.point(np.array([own.x, own.y, own.theta]), own.steer)

    def point(self, pose: np.ndarray, steer: float | np.ndarray) -> np.ndarray:
        return self.output.h(pose)

    def velocities(self, theta: np.ndarray, steer: np.ndarray, h_dot: np.ndarray) -> np.ndarray:
        """ν = (v, ω) = Φ⁻¹ ḣ: also the NN input (docs/seed003.md §3)."""
        return self.output.velocity(theta, h_dot)

    def nn_input(self, steer: np.ndarray, nu: np.ndarray) -> np.ndarray:
        return nu

    def known_drift(self, theta: np.ndarray, steer: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """Nothing: the whole drift f_h is the NN's (docs/models.md's reading of eq. 12)."""
        return np.zeros_like(nu)

    def gain(self, theta: np.ndarray, steer: np.ndarray) -> np.ndarray:
        """Ĝ_h = Φ M_ν⁻¹ B, (n, 2, 2)."""
        return self.dynamics.decoupling_matrix(self.output, theta)

    def solve(self, theta: np.ndarray, steer: np.ndarray, h_acc: np.ndarray, gain: np.ndarray | None = None) -> np.ndarray:
        """τ = Ĝ_h⁻¹ ḧ_cmd = B⁻¹ M_ν Φ⁻¹ ḧ_cmd, wheel order of `RobotParams` (left, right)."""
        nu_dot = self.output.velocity(theta, h_acc)
        wrench = pair(self.dynamics.m_e * nu_dot[..., 0], self.dynamics.i_e * nu_dot[..., 1])
        return solve(self.dynamics.B, wrench)

    def limit(self, steer: np.ndarray, u: np.ndarray, dt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(applied u, was anything cut (n,), command values)."""
        tau = cast(np.ndarray, self.tau_max)[:, None]  # a stacked channel's (n,)
        clipped = np.clip(u, -tau, tau)
        return clipped, np.any(clipped != u, axis=-1), clipped

    def applied_input(self, values: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The input the observer sees: the torques applied after the loop's command limits."""
        return np.array(values, float)


class CarLikeChannel:
    """Type (1,1): h = p + (d - l_s) e(θ) + l_s e(θ + β_s), inputs u = (rear-axle torque T, ω̇_s).

    The law integrates its steering acceleration into the steering-rate command ω_s of a
    `drive_steer` command (dynamic extension, docs/seed003.md §8); ω_s is bounded by the robot's
    steering rate limit, the angle by its steering limit, T by 2 τ_max (two rear motors).
    0 < l_s <= d keeps p_bx = d - l_s >= 0, where det Φ = l_s (cos β_s + tan β_s sin β_s p_bx / L_w) > 0
    for every steering angle. Built for one robot; `stack` makes the channel of a block's rows.
    """

    kind = "drive_steer"

    def __init__(self, params: RobotParams, tau_max: float, steer_arm: float, steer_accel_max: float):
        if params.kind != CAR_LIKE:
            raise ValueError(f"robot {params.name!r} is not car-like")
        if not 0.0 < steer_arm <= params.lookahead + 1e-9:  # the compiled site position carries rounding
            raise ValueError(f"steer_arm must be in (0, lookahead = {params.lookahead:g}] m, got {steer_arm:g}")
        self.output = CarLikeOutput(reference_point(max(params.lookahead - steer_arm, 0.0), 0.0, 0.0),
                                    params.wheelbase, steer_arm)
        self.dynamics = CarLikeDynamics(params)
        self.tau_max: float | np.ndarray = tau_max  # a float per robot, (n,) in a stacked channel
        self.axle_max = params.n_wheels * tau_max
        self.accel_max = float(steer_accel_max)
        self.wheelbase, self.rate_limit, self.steer_limit = params.wheelbase, params.steer_rate_limit, params.steer_limit
        self.rate: float | np.ndarray = 0.0  # the steering-rate command in force (the extension's state)

    @classmethod
    def stack(cls, channels: Sequence[CarLikeChannel]) -> CarLikeChannel:
        """The channel of the robots of `channels`, row j robot j."""
        out = copy.copy(channels[0])
        out.output, out.dynamics = stacked([c.output for c in channels]), stacked([c.dynamics for c in channels])
        for key in ("tau_max", "axle_max", "accel_max", "wheelbase", "rate_limit", "steer_limit", "rate"):
            setattr(out, key, np.array([getattr(c, key) for c in channels], float))
        return out

    def reset(self) -> None:
        self.rate = np.zeros_like(self.rate)

    def h(self, own: RobotState) -> np.ndarray:
        """h of one robot (a channel built for one)."""
        return self.point(np.array([own.x, own.y, own.theta]), own.steer)

    def point(self, pose: np.ndarray, steer: float | np.ndarray) -> np.ndarray:
        return self.output.h(pose, steer)

    def velocities(self, theta: np.ndarray, steer: np.ndarray, h_dot: np.ndarray) -> np.ndarray:
        """η = (v, ω_s) = Φ⁻¹ ḣ."""
        return self.output.velocity(theta, steer, h_dot)

    def nn_input(self, steer: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """(v̂, yaw rate v̂ tan β_s / L_w): the same body-velocity grid as the unicycle's."""
        return pair(eta[..., 0], eta[..., 0] * np.tan(steer) / self.wheelbase)

    def known_drift(self, theta: np.ndarray, steer: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Φ̇ η̂ with the law's own ω_s: the steering kinematics are exact, the NN learns the rest [T]."""
        return self.dynamics.drift(self.output, theta, steer, pair(eta[..., 0], self.rate))

    def gain(self, theta: np.ndarray, steer: np.ndarray) -> np.ndarray:
        return self.dynamics.decoupling_matrix(self.output, theta, steer)

    def solve(self, theta: np.ndarray, steer: np.ndarray, h_acc: np.ndarray, gain: np.ndarray | None = None) -> np.ndarray:
        """u = Ĝ_h⁻¹ ḧ_cmd (`gain`: Ĝ_h where already known)."""
        return solve(self.gain(theta, steer) if gain is None else gain, h_acc)

    def limit(self, steer: np.ndarray, u: np.ndarray, dt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(applied u, was anything cut (n,), command values (T, ω_s)); the new ω_s is in force from now."""
        torque = np.clip(u[:, 0], -self.axle_max, self.axle_max)
        rate = self.rate + np.clip(u[:, 1], -self.accel_max, self.accel_max) * dt
        rate = np.clip(rate, -self.rate_limit, self.rate_limit)
        # no rate that would carry the wheel past its lock within the period
        rate = np.clip(rate, (-self.steer_limit - steer) / dt, (self.steer_limit - steer) / dt)
        applied = pair(torque, (rate - self.rate) / dt)
        self.rate = rate
        return applied, np.any(np.abs(applied - u) > 1e-12, axis=-1), pair(torque, rate)

    def applied_input(self, values: np.ndarray, u: np.ndarray) -> np.ndarray:
        return u  # command limits never cut drive_steer: the law's own u is the one applied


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
    kinds: ClassVar[tuple[str, ...]] = (UNICYCLE,)

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        reason = self.unsupported(params.name, params.robot_type, params.kind)
        if reason is not None:
            raise ValueError(reason)
        self.channel = make_channel(params, self.gains)
        self.tau_max = self.channel.tau_max


def block_channel(laws: Sequence[OutputFeedbackBase]) -> UnicycleChannel | CarLikeChannel:
    """The channel of a block's robots, which must be of one type: one command kind per block (the
    loop's groups never mix them, car-like and diff-drive robots have other drives)."""
    classes = {type(law.channel) for law in laws}
    if len(classes) > 1:
        names = ", ".join(f"{law.params.name} ({type(law.channel).__name__})" for law in laws)
        raise ValueError(f"{laws[0].name}: one block cannot mix car-like and diff-drive robots: {names}")
    channels: Any = [law.channel for law in laws]  # all of the one class `stack` belongs to (checked above)
    return classes.pop().stack(channels)


class _ObserverInput(NamedTuple):
    """What one explicit Euler step of the observer needs from the control step that precedes it, (n, ...) rows."""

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
        "Lambda": rate("filtered error e_dot + Lambda e is Hurwitz for Lambda > 0"),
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

    command_width = 2

    def setup(self) -> None:
        laws = self.members
        self.channel = block_channel(cast("tuple[OutputFeedbackBase, ...]", laws))  # a block's members are of its class
        self.command_kind = self.channel.kind
        self.Lambda, self.K, self.eps, self.gamma_a, self.a_max = (
            g[:, None] for g in gain_rows(laws, "Lambda", "K", "eps", "gamma_a", "a_max"))
        self.gamma_W, self.W_max = gain_rows(laws, "gamma_W", "W_max")
        self.observer_nn = np.array([bool(law.gains["observer_nn"]) for law in laws])
        self.freeze = np.array([bool(law.gains["freeze_on_saturation"]) for law in laws])
        self.period = np.array([law.control_period for law in laws])
        self.nn = VelocityNetworks([law.gains for law in laws])
        self.observer = SaturatedVelocityObserver(*gain_rows(laws, "k_o1", "k_o2", "eps_o"))
        n = len(laws)
        self.a_hat = np.zeros((n, 2))
        self._e = np.zeros((n, 2))
        self._pending: _ObserverInput | None = None

    def reset_rows(self, obs: BatchObservation) -> None:
        self.channel.reset()
        self.observer.reset(self.channel.point(obs.own[:, :3], steer_rows(obs)))
        self.nn.reset()
        self.a_hat = np.zeros_like(self.a_hat)
        self._pending = None

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        if self._pending is not None:
            self._propagate_observer()
        ch, own, steer = self.channel, obs.own, steer_rows(obs)
        theta = own[:, 2]
        h = ch.point(own[:, :3], steer)
        assert obs.leader is not None and obs.slots is not None  # a follower group always gets these
        h_d, hd_dot, hd_ddot = slot_references(obs.leader, obs.slots)
        e = h - h_d
        z_hat = self.observer.z_hat
        e_dot = z_hat - hd_dot
        r_hat = e_dot + self.Lambda * np.tanh(e)

        # NN input: estimated body velocities; the drift is R(θ) f_b(ν) (docs/seed003.md §3).
        eta_hat = ch.velocities(theta, steer, z_hat)
        phi = self.nn.features(ch.nn_input(steer, eta_hat))
        R = rotations(theta)
        f_nn = matvec(R, self.nn.output(phi))
        f_known = ch.known_drift(theta, steer, eta_hat)

        h_acc = (
            hd_ddot
            - self.Lambda * (1.0 - np.tanh(e) ** 2) * e_dot
            - f_nn
            - f_known
            - self.K * np.tanh(r_hat)
            - self.a_hat * np.tanh(r_hat / self.eps)
        )
        gain = ch.gain(theta, steer)
        u, cut, values = ch.limit(steer, ch.solve(theta, steer, h_acc, gain), self.period)

        # Conditional integration: while an input saturates, r̂ cannot follow the commanded
        # dynamics and the updates would wind Ŵ up into a wrong, slowly unlearned drift (docs §4.3).
        self._adapt(phi, R, r_hat, ~(self.freeze & cut))
        self._e = e
        f_model = np.where(self.observer_nn[:, None], f_nn, 0.0) + f_known
        self._pending = _ObserverInput(h, gain, f_model, u)
        return values

    def _adapt(self, phi: list[np.ndarray], R: np.ndarray, r_hat: np.ndarray, rows: np.ndarray) -> None:
        """One step of Ŵ (projection, eq. 19) and â (box, eq. 20) in the rows `rows`."""
        dt = self.period[:, None]
        self.nn.update_projection(phi, matvec(np.swapaxes(R, -1, -2), r_hat), self.gamma_W, self.W_max, self.period, rows)
        a_hat = update_box(self.a_hat, self.gamma_a * r_hat * np.tanh(r_hat / self.eps), self.a_max, dt)
        self.a_hat = a_hat if rows.all() else np.where(rows[:, None], a_hat, self.a_hat)

    def applied_rows(self, values: np.ndarray) -> None:
        # The observer must see the input actually applied after the loop's command limits.
        if self._pending is not None:
            self._pending = self._pending._replace(u=self.channel.applied_input(values, self._pending.u))

    def _propagate_observer(self) -> None:
        p = self._pending
        assert p is not None  # called only with an input pending
        self.observer.step(p.h, matvec(p.gain, p.u) + p.f_hat, self.period[:, None])
        self._pending = None

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        e, z, a = self._e, self.observer.z_hat, self.a_hat
        return {"e1": e[:, 0], "e2": e[:, 1], "zhat1": z[:, 0], "zhat2": z[:, 1], "W_norm": self.nn.norm,
                "a1": a[:, 0], "a2": a[:, 1]}


def steer_rows(obs: BatchObservation) -> np.ndarray:
    """The rows' steering angles (zeros where the observation carries none: no car-like robot)."""
    return np.zeros(len(obs.own)) if obs.steer is None else np.asarray(obs.steer, float)
