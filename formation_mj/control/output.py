"""Seed 003's output h (eq. 7, reading A): a body-fixed virtual reference point, its Jacobian Φ
and the decoupling matrix G_h of the second-order model ḧ = f_h + G_h τ (eqs. 8-11).

Reconstruction (docs/models.md §5.2, docs/seed003.md §2): h = p_o + R(θ) p_b with
p_b = (L + ρ cos φ, ρ sin φ). For a unicycle (type (2,0)) ḣ = Φ(θ) ν with ν = (v, ω),
Φ = R(θ) P, P = [[1, -p_by], [0, p_bx]], det Φ = p_bx. With the nominal rigid-body model of
`formation_mj.sim.nominal` (M_ν ν̇ = B τ + q(ν)) this gives G_h = Φ M_ν⁻¹ B and the known part of
the drift f_h = Φ̇ ν + Φ M_ν⁻¹ q(ν).

The maps the seed 003 laws use (`h`, `jacobian`, `velocity`, `decoupling_matrix`, the car-like
`drift`) take one robot (a (2,) point, float angles) or the rows of a block of robots: `stacked`
objects, (n, 3) poses, (n,) angles. Row j is then, to the last bit, robot j's own numbers: every
product is the 2-D one of a robot, stacked (`matvec`, `@` on (n, 2, 2)), never a hand-written sum.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from formation_mj.control.geometry import matvec, pair, pow2, rot, rotations
from formation_mj.params import RobotParams

# J = R(π/2): d/dθ R(θ) = R(θ) J.
J = np.array([[0.0, -1.0], [1.0, 0.0]])

T = TypeVar("T")


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a⁻¹ b of one (2, 2) matrix and (2,) vector, or row by row of (n, 2, 2) and (n, 2) (LAPACK's gesv each)."""
    return np.linalg.solve(a, b[..., None])[..., 0]


def stacked(parts: Sequence[T]) -> T:
    """One object of the class of `parts` (one robot each) whose every attribute is theirs stacked
    along a new first axis: floats to (n,), (2,) vectors to (n, 2), (2, 2) matrices to (n, 2, 2)."""
    out = copy.copy(parts[0])
    for key in vars(out):
        setattr(out, key, np.stack([np.asarray(getattr(p, key), float) for p in parts]))
    return out


def _col(x: float | np.ndarray) -> np.ndarray:
    """A float, or (n,) values one per row, against (..., 2) vectors."""
    return np.asarray(x, float)[..., None]


def reference_point(lookahead: float, rho: float, phi: float) -> np.ndarray:
    """Body-frame virtual reference point of eq. 7, p_b = (L + ρ cos φ, ρ sin φ) [m], shape (2,)."""
    return np.array([lookahead + rho * np.cos(phi), rho * np.sin(phi)])


class DiffDriveOutput:
    """Type (2,0) output h = p_o + R(θ) p_b of the axle midpoint p_o.

    Args:
        p_b: (2,) body-frame reference point.

    Raises:
        ValueError: if p_bx = 0, where det Φ = p_bx vanishes and h cannot be decoupled.
    """

    def __init__(self, p_b: np.ndarray):
        self.p_b = np.asarray(p_b, float).reshape(2)
        if abs(self.p_b[0]) < 1e-9:
            raise ValueError(
                f"seed 003 output: L + rho cos(phi) = {self.p_b[0]:.3g} must be nonzero "
                "(det Phi = L + rho cos(phi); the decoupling matrix is singular)"
            )
        px, py = self.p_b
        self.P = np.array([[1.0, -py], [0.0, px]])
        self._P_inv = np.array([[1.0, py / px], [0.0, 1.0 / px]])

    def h(self, pose: np.ndarray) -> np.ndarray:
        """h of pose (x, y, θ), shape (2,) (rows: (n, 3) poses, (n, 2))."""
        pose = np.asarray(pose, float)
        return pose[..., :2] + matvec(rotations(pose[..., 2]), self.p_b)

    def jacobian(self, theta: float | np.ndarray) -> np.ndarray:
        """Φ(θ), (2, 2): ḣ = Φ (v, ω)."""
        return rotations(theta) @ self.P

    def jacobian_rate(self, theta: float | np.ndarray, omega: float | np.ndarray) -> np.ndarray:
        """Φ̇ = ω R(θ) J P, (2, 2)."""
        return _col(omega)[..., None] * rotations(theta) @ J @ self.P

    def velocity(self, theta: float | np.ndarray, h_dot: np.ndarray) -> np.ndarray:
        """ν = (v, ω) = Φ⁻¹ ḣ, shape (2,)."""
        return matvec(self._P_inv, matvec(np.swapaxes(rotations(theta), -1, -2), h_dot))


class OmniOutput:
    """Type (3,0) output h = (p_o + R(θ) p_b, θ): the rotation-offset map, always invertible.

    The heading is a third output because an omni robot has three mobility degrees; ν = (u, w, ω).
    """

    def __init__(self, p_b: np.ndarray):
        self.p_b = np.asarray(p_b, float).reshape(2)

    def h(self, pose: np.ndarray) -> np.ndarray:
        """h of pose (x, y, θ), shape (3,)."""
        x, y, th = pose
        return np.array([*(np.array([x, y]) + rot(th) @ self.p_b), th])

    def jacobian(self, theta: float) -> np.ndarray:
        """Φ(θ) = [[R, R J p_b], [0, 1]], (3, 3); det Φ = 1."""
        phi = np.zeros((3, 3))
        r = rot(theta)
        phi[:2, :2] = r
        phi[:2, 2] = r @ J @ self.p_b
        phi[2, 2] = 1.0
        return phi

    def jacobian_rate(self, theta: float, omega: float) -> np.ndarray:
        """Φ̇ = ω [[R J, -R p_b], [0, 0]], (3, 3)."""
        phi = np.zeros((3, 3))
        r = rot(theta)
        phi[:2, :2] = r @ J
        phi[:2, 2] = -(r @ self.p_b)
        return omega * phi

    def velocity(self, theta: float, h_dot: np.ndarray) -> np.ndarray:
        """ν = (u, w, ω) = Φ⁻¹ ḣ, shape (3,)."""
        om = h_dot[2]
        uw = rot(theta).T @ h_dot[:2] - om * (J @ self.p_b)
        return np.array([*uw, om])


class CarLikeOutput:
    """Type (1,1) output h = p_o + R(θ) p_b + l_s e(θ + β_s), p_o the rear-axle midpoint.

    The steering angle β_s must enter h, or the input matrix in η = (v, ω_s) is singular
    (docs/models.md §5.2, after Wang & Xu 2003). Kinematics: θ̇ = v tan β_s / L_w, β̇_s = ω_s.

    Args:
        p_b: (2,) body-frame point, normally (L_w + ρ cos φ, ρ sin φ) (from the steering axis).
        wheelbase: L_w [m].
        steer_arm: l_s [m], the offset along the steered wheel's heading.
    """

    def __init__(self, p_b: np.ndarray, wheelbase: float, steer_arm: float):
        self.p_b = np.asarray(p_b, float).reshape(2)
        self.wheelbase = float(wheelbase)
        self.steer_arm = float(steer_arm)
        if self.wheelbase <= 0.0 or self.steer_arm == 0.0:  # one robot's (rows are `stacked` after)
            raise ValueError("seed 003 car-like output needs wheelbase > 0 and steer_arm != 0")

    def h(self, pose: np.ndarray, steer: float | np.ndarray) -> np.ndarray:
        """h of pose (x, y, θ) and steering angle β_s, shape (2,) (rows: (n, 3) poses, (n,) angles)."""
        pose = np.asarray(pose, float)
        th = pose[..., 2]
        a = th + steer
        return pose[..., :2] + matvec(rotations(th), self.p_b) + _col(self.steer_arm) * pair(np.cos(a), np.sin(a))

    def jacobian(self, theta: float | np.ndarray, steer: float | np.ndarray) -> np.ndarray:
        """Φ(θ, β_s), (2, 2): ḣ = Φ (v, ω_s); det Φ = l_s[cos β + tan β (p_bx sin β - p_by cos β)/L_w]."""
        a = theta + steer
        e_perp = pair(-np.sin(a), np.cos(a))
        yaw_gain = np.tan(steer) / self.wheelbase
        yaw_velocity = matvec(rotations(theta) @ J, self.p_b) + _col(self.steer_arm) * e_perp
        col_v = pair(np.cos(theta), np.sin(theta)) + _col(yaw_gain) * yaw_velocity
        return np.stack([col_v, _col(self.steer_arm) * e_perp], axis=-1)

    def jacobian_rate(self, theta: float | np.ndarray, steer: float | np.ndarray, v: float | np.ndarray,
                      steer_rate: float | np.ndarray) -> np.ndarray:
        """Φ̇ along the motion (θ̇ = v tan β_s / L_w, β̇_s = ω_s), (2, 2)."""
        a = theta + steer
        e_a, e_perp = pair(np.cos(a), np.sin(a)), pair(-np.sin(a), np.cos(a))
        yaw = v * np.tan(steer) / self.wheelbase
        a_dot = yaw + steer_rate
        k, k_dot = np.tan(steer) / self.wheelbase, steer_rate / (self.wheelbase * pow2(np.cos(steer)))
        r, arm = rotations(theta), _col(self.steer_arm)
        d_col_v = (_col(yaw) * pair(-np.sin(theta), np.cos(theta))
                   + _col(k_dot) * (matvec(r @ J, self.p_b) + arm * e_perp)
                   - _col(k) * (_col(yaw) * matvec(r, self.p_b) + _col(self.steer_arm * a_dot) * e_a))
        return np.stack([d_col_v, _col(-self.steer_arm * a_dot) * e_a], axis=-1)

    def velocity(self, theta: float | np.ndarray, steer: float | np.ndarray, h_dot: np.ndarray) -> np.ndarray:
        """η = (v, ω_s) = Φ⁻¹ ḣ, shape (2,)."""
        return solve(self.jacobian(theta, steer), h_dot)


class UnicycleDynamics:
    """Nominal (v, ω) dynamics M_ν ν̇ = B τ + q(ν) of a differential drive, from `RobotParams`.

    M_ν = diag(m_e, I_e) with m_e = m + 2 I_w/r², I_e = I_z + 2 I_w b²/r² (`RobotParams`), and
    q(ν) = (m d_c ω², -m d_c v ω): the wheel-space model M η̇ + C η = τ of Fukao et al. written
    in ν = T_η η (docs/seed003.md §1), the same model `NominalPlant` integrates.
    """

    def __init__(self, params: RobotParams):
        if params.n_wheels != 2:
            raise ValueError(f"unicycle dynamics need 2 driven wheels, {params.name} has {params.n_wheels}")
        self.m_e = params.mass_effective
        self.i_e = params.inertia_effective
        self.md = params.mass * params.com_offset
        self.B = params.wheel_matrix[[0, 2]]
        self.M_inv = np.diag([1.0 / self.m_e, 1.0 / self.i_e])

    def coriolis(self, nu: np.ndarray) -> np.ndarray:
        """q(ν) = (m d_c ω², -m d_c v ω), shape (2,)."""
        v, om = nu
        return np.array([self.md * om * om, -self.md * v * om])

    def decoupling_matrix(self, output: DiffDriveOutput, theta: float | np.ndarray) -> np.ndarray:
        """G_h = Φ M_ν⁻¹ B, (2, 2): ḧ = f_h + G_h τ."""
        return output.jacobian(theta) @ self.M_inv @ self.B

    def drift(self, output: DiffDriveOutput, theta: float, nu: np.ndarray) -> np.ndarray:
        """Nominal f_h = Φ̇ ν + Φ M_ν⁻¹ q(ν), shape (2,)."""
        return output.jacobian_rate(theta, nu[1]) @ nu + output.jacobian(theta) @ (self.M_inv @ self.coriolis(nu))

    def body_drift(self, output: DiffDriveOutput, nu: np.ndarray) -> np.ndarray:
        """R(θ)ᵀ f_h = ω J P ν + P M_ν⁻¹ q(ν): the drift in the body frame depends on ν only."""
        return nu[1] * (J @ (output.P @ nu)) + output.P @ (self.M_inv @ self.coriolis(nu))


class CarLikeDynamics:
    """Nominal type (1,1) model with the steering as a dynamic extension, η̇ = B u.

    u = (T, ω̇_s): the rear-axle torque drives m_e v̇ = T / r_w (`RobotParams.mass_effective`,
    the bicycle model of `formation_mj.sim.nominal`); the steering-rate command ω_s, a servo
    input, is integrated from the law's ω̇_s so both channels of ḣ have relative degree two
    (docs/seed003.md §2). Then ḧ = Φ̇ η + Φ B u.
    """

    def __init__(self, params: RobotParams):
        if not params.carlike:
            raise ValueError(f"car-like dynamics need a carlike robot, {params.name} is {params.robot_type}")
        self.B = np.diag([1.0 / (params.wheel_radius * params.mass_effective), 1.0])

    def decoupling_matrix(self, output: CarLikeOutput, theta: float | np.ndarray, steer: float | np.ndarray) -> np.ndarray:
        """G_h = Φ B, (2, 2)."""
        return output.jacobian(theta, steer) @ self.B

    def drift(self, output: CarLikeOutput, theta: float | np.ndarray, steer: float | np.ndarray, eta: np.ndarray) -> np.ndarray:
        """Nominal f_h = Φ̇ η, shape (2,)."""
        return matvec(output.jacobian_rate(theta, steer, eta[..., 0], eta[..., 1]), eta)
