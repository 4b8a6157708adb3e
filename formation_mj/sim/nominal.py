"""The papers' own nominal plant: rigid-body kinematics with a dynamic extension, RK4, no MuJoCo.

State per robot: pose (x, y, theta) and body-frame velocities (u, w, omega). A unicycle-type
robot (diffdrive, carlike) keeps w = 0. Command kinds map onto this model as the papers assume:
`velocity` sets the velocities (kinematic model), `acceleration` integrates them (seed 002's
double-integrator l-psi dynamics follow), `wrench` and `wheel_torque` pass through the nominal
rigid-body dynamics of docs/models.md §7.1-7.2 built from `RobotParams`.

A skid-steer robot (a differential file robot with wheels at more than one place along each
side, no caster) is the unicycle with a skid factor chi: yaw rate = chi (v_R - v_L) / track, its
wheels turning as on an ideal differential drive of track T / chi (sim/nominal_skid.py: the
factor from the scenario's `skid_factor`, else from the wheel layout; 1 for every shipped robot).

A car-like robot (type (1,1)) is the bicycle model about its rear-axle midpoint, with the
steering angle delta as a seventh state: x' = v cos theta, y' = v sin theta,
theta' = v tan(delta) / L, delta' = the steering rate, held over each control period and limited
in rate and angle exactly as `formation_mj.robots.carlike_drive.CarlikeDrive` commands its servo;
v' = F / m_e from the rear-wheel torques (`wheel_torque`, `drive_steer`), or v follows a
`velocity` command as for the unicycle, with delta slewed toward atan(omega L / v).

The paper's model options act here as in MuJoCo (sim/perturb.py computes them for both plants):
external loads (F_x, F_y, M_z), world frame, held over the control period, act at the chassis'
centre of mass (as MuJoCo's `xfrc_applied`); a unicycle's wheels take the lateral part, so only
its forward part and its moment about the origin act. Mass and inertia errors scale the chassis'
mass and inertia (`set_inertia_factors`): the true m_e, I_e and first moment m d_c change, while
the commands keep meaning what the nominal model makes of them (an acceleration is the nominal
wrench m_e a - m d_c w^2, I_e beta + m d_c u w that the drive layer asks for).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from formation_mj.control.base import Command, RobotState
from formation_mj.params import RobotParams
from formation_mj.robots.steering import slew_steer, steer_for_yaw_rate
from formation_mj.sim.nominal_skid import skid_steer


def wrench_to_acceleration(params: RobotParams, wrench: np.ndarray, u: float, w: float, omega: float) -> np.ndarray:
    """Inverse of the drive layer's dynamics: body accelerations (u_dot, w_dot, omega_dot)."""
    m_e, i_e, md = params.mass_effective, params.inertia_effective, params.mass * params.com_offset
    f_u, f_w, mom = wrench
    if params.holonomic:
        return np.array([f_u / m_e + omega * w, f_w / m_e - omega * u, mom / i_e])
    return np.array([(f_u + md * omega**2) / m_e, 0.0, (mom - md * u * omega) / i_e])


@dataclass(frozen=True)
class ChassisInertials:
    """Per robot, the chassis body's share of the inertials (the part an uncertainty scales):
    mass [kg], own yaw inertia about its centre of mass [kg m^2], and that centre (x, y) in the
    robot frame [m] (where an external load acts). (R,) arrays."""

    mass: np.ndarray
    inertia_z: np.ndarray
    x: np.ndarray
    y: np.ndarray


class NominalPlant:
    """RK4 integration of N robots' nominal models under zero-order-held commands.

    Args:
        params: nominal parameters per robot.
        poses: (n_robots, 3) initial poses (x, y, theta).
        velocities: (n_robots, 3) initial body velocities (u, w, omega); zero by default.
        timestep: integration step [s]; commands are held over the control period `advance` is given.
        chassis: the chassis inertials (`perturb.chassis_inertials`), needed for mass and inertia
            errors and for where loads act (None: at the origin, no errors).
        skid: each robot's skid factor chi (sim/nominal_skid.py): a skid-steer robot is the unicycle
            whose wheels turn as on a track T / chi; None: 1 for every robot (no skid).
    """

    def __init__(self, params: Sequence[RobotParams], poses: np.ndarray, timestep: float = 1e-3,
                 velocities: np.ndarray | None = None, chassis: ChassisInertials | None = None,
                 skid: Sequence[float] | None = None):
        self.params = list(params) if skid is None else [skid_steer(p, f) for p, f in zip(params, skid, strict=True)]
        self.timestep = float(timestep)
        n = len(self.params)
        zeros = np.zeros(n)
        self.chassis = chassis if chassis is not None else ChassisInertials(zeros, zeros, zeros, zeros)
        # the true inertials: the nominal ones until `set_inertia_factors`
        self.mass = np.array([p.mass for p in self.params])
        self._m_e = np.array([p.mass_effective for p in self.params])
        self._i_e = np.array([p.inertia_effective for p in self.params])
        self._md = np.array([p.mass * p.com_offset for p in self.params])
        self._varied = False
        self.loads: np.ndarray | None = None  # (n, 3) world-frame (F_x, F_y, M_z) held over this period
        self.x = np.zeros((n, 6))  # x, y, theta, u, w, omega
        self.x[:, :3] = np.asarray(poses, float).reshape(n, 3)
        if velocities is not None:
            self.x[:, 3:6] = np.asarray(velocities, float).reshape(n, 3)
        self.time = 0.0
        # car-like robots: steering angle (straight at the start, as the MuJoCo servo), its rate
        # over the current hold, the forward acceleration, and the integrated yaw-rate reference
        # of acceleration commands (as the drive's)
        self.steer = np.zeros(n)
        self._carlike = np.array([p.carlike for p in self.params])
        self._wheelbase = np.array([p.wheelbase for p in self.params])[self._carlike]
        self._steer_rate = np.zeros(n)
        self._accel = np.zeros(n)
        self._omega_ref: list[float | None] = [None] * n
        self._sync_yaw_rates()

    def state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R, 6) state rows, (R, W_max) wheel rates (NaN-padded) and (R,) steering angles, as
        `MujocoPlant.state_arrays`."""
        rates = [p.rolling_rates(s[3:6]) for p, s in zip(self.params, self.x, strict=True)]
        table = np.full((len(rates), max(len(r) for r in rates)), np.nan)
        for i, r in enumerate(rates):
            table[i, : len(r)] = r
        return self.x.copy(), table, self.steer.copy()

    def states(self) -> list[RobotState]:
        """Exact states (no noise): accelerations are filled by the loop."""
        out = []
        for i, (p, s) in enumerate(zip(self.params, self.x, strict=True)):
            rates = p.rolling_rates(s[3:6])
            out.append(RobotState(s[0], s[1], s[2], u=s[3], w=s[4], omega=s[5], wheel_rates=rates, steer=float(self.steer[i]),
                                  stamp=self.time))
        return out

    def set_inertia_factors(self, mass: np.ndarray, inertia: np.ndarray) -> None:
        """Scale each chassis' mass and yaw inertia by these (R,) factors (the parallel-axis part
        with the mass), from the nominal values."""
        c = self.chassis
        dm = (np.asarray(mass, float) - 1.0) * c.mass
        nominal = [(p.mass, p.mass_effective, p.inertia_effective, p.mass * p.com_offset) for p in self.params]
        m0, m_e0, i_e0, md0 = (np.array(col) for col in zip(*nominal, strict=True))
        self.mass = m0 + dm
        self._m_e = m_e0 + dm
        self._i_e = i_e0 + (np.asarray(inertia, float) - 1.0) * c.inertia_z + dm * (c.x**2 + c.y**2)
        self._md = md0 + dm * c.x
        self._varied = True

    def advance(self, commands: Sequence[Command], control_period: float, loads: np.ndarray | None = None) -> None:
        """Hold `commands` and the (n, 3) world-frame `loads` (F_x, F_y, M_z) for one control period [s]."""
        self.loads = None if loads is None else np.asarray(loads, float)
        for i, (p, cmd) in enumerate(zip(self.params, commands, strict=True)):
            if self._carlike[i]:
                self._set_carlike(i, p, cmd, control_period)
            else:
                self._set_kinematic(i, p, cmd)
        self._hold(commands)
        steps = max(1, round(control_period / self.timestep))
        h = control_period / steps
        z = np.column_stack([self.x, self.steer])
        for _ in range(steps):
            k1 = self._deriv(z)
            k2 = self._deriv(z + 0.5 * h * k1)
            k3 = self._deriv(z + 0.5 * h * k2)
            k4 = self._deriv(z + h * k3)
            z = z + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.x, self.steer = z[:, :6], z[:, 6]
        # the steering rate was chosen to land inside the limit; clip the last rounding
        self.steer[self._carlike] = np.clip(self.steer[self._carlike], *self._steer_bounds())
        self._sync_yaw_rates()
        self.time += control_period

    def _steer_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lim = np.array([p.steer_limit for p, c in zip(self.params, self._carlike, strict=True) if c])
        return -lim, lim

    def _sync_yaw_rates(self) -> None:
        """A car-like robot's yaw rate is v tan(delta) / L, never an independent state."""
        for i in np.flatnonzero(self._carlike):
            self.x[i, 4] = 0.0
            self.x[i, 5] = self.x[i, 3] * np.tan(self.steer[i]) / self.params[i].wheelbase

    def _set_carlike(self, i: int, p: RobotParams, cmd: Command, control_period: float) -> None:
        """Forward acceleration and the steering rate held over this period (as CarlikeDrive commands)."""
        values = np.asarray(cmd.values, float)
        delta = float(self.steer[i])
        target = delta
        if cmd.kind != "acceleration":
            self._omega_ref[i] = None
        if cmd.kind == "velocity":
            _check_pair(p, values)
            self.x[i, 3] = values[0]
            self._accel[i] = 0.0
            target = steer_for_yaw_rate(values[0], values[1], p.wheelbase)
        elif cmd.kind == "acceleration":
            _check_pair(p, values)
            self._accel[i] = values[0] * (p.mass_effective / self._m_e[i])  # the drive's m_e a on the true m_e
            ref = self.x[i, 5] if self._omega_ref[i] is None else self._omega_ref[i]
            self._omega_ref[i] = ref + values[1] * control_period
            target = steer_for_yaw_rate(self.x[i, 3] + values[0] * control_period, self._omega_ref[i], p.wheelbase)
        elif cmd.kind == "drive_steer":
            _check_pair(p, values)
            self._accel[i] = values[0] / (p.wheel_radius * self._m_e[i])
            target = delta + values[1] * control_period
        elif cmd.kind == "wheel_torque":
            self._accel[i] = p.wheel_wrench(values)[0] / self._m_e[i]
        else:
            raise ValueError(f"nominal plant: command kind {cmd.kind!r} is not supported for {p.robot_type}")
        nxt = slew_steer(delta, target, p.steer_limit, p.steer_rate_limit, control_period)
        self._steer_rate[i] = (nxt - delta) / control_period

    def _set_kinematic(self, i: int, p: RobotParams, cmd: Command) -> None:
        if cmd.kind == "velocity":
            u, w, om = _body3(p, cmd.values)
            self.x[i, 3:6] = (u, w, om)
        elif np.asarray(cmd.values).shape == (2,) and cmd.kind != "wheel_torque":
            self.x[i, 4] = 0.0  # unicycle command: no lateral velocity

    def _hold(self, commands: Sequence[Command]) -> None:
        """Coefficients of the body accelerations over one hold, constant while the commands are held:

        u' = (F_u + q_u w_z^2) / m_u + h_u w_z w,   w' = F_w / m_w - h_w w_z u,   w_z' = (M - q_z u w_z) / m_z,

        with (F, m) = (the command's accelerations, 1) or (its wrench, the nominal m_e, I_e), q the
        first moment m d_c of a unicycle-type robot under a wrench, h = 1 for the rotating-frame
        terms of holonomic motion (wrench_to_acceleration). With mass and inertia errors an
        acceleration command is the nominal wrench on the true inertials: F scaled by the nominal
        over the true m_e, I_e, and q the change of m d_c over them.
        """
        n = len(self.params)
        F, den, q, rot = np.zeros((n, 3)), np.ones((n, 3)), np.zeros((n, 2)), np.zeros((n, 2))
        self._lateral = np.zeros(n, bool)  # moves sideways: an external load's lateral part acts
        for i, (p, cmd) in enumerate(zip(self.params, commands, strict=True)):
            # a unicycle-type command (2 values) drives any robot as the unicycle its law assumes
            # (on an omni robot the drive layer's lateral hold does this in MuJoCo)
            holonomic = p.holonomic
            unicycle = not holonomic or np.asarray(cmd.values).shape == (2,)
            self._lateral[i] = holonomic and not self._carlike[i] and (not unicycle or cmd.kind == "wheel_torque")
            if self._carlike[i] or cmd.kind == "velocity":
                continue
            if cmd.kind == "acceleration":
                F[i] = _body3(p, cmd.values)
                if unicycle:
                    F[i, 1] = 0.0
                else:
                    rot[i] = 1.0
                if self._varied:
                    F[i] *= (p.mass_effective / self._m_e[i], p.mass_effective / self._m_e[i],
                             p.inertia_effective / self._i_e[i])
                    if unicycle:
                        dq = self._md[i] - p.mass * p.com_offset
                        q[i] = (dq / self._m_e[i], dq / self._i_e[i])
            elif cmd.kind in ("wrench", "wheel_torque"):
                F[i] = _body3(p, cmd.values) if cmd.kind == "wrench" else p.wheel_wrench(cmd.values)
                den[i] = (self._m_e[i], self._m_e[i], self._i_e[i])
                if holonomic:
                    rot[i] = (1.0, 0.0 if unicycle and cmd.kind == "wrench" else 1.0)
                    if unicycle and cmd.kind == "wrench":
                        F[i, 1] = 0.0
                else:
                    F[i, 1] = 0.0
                    q[i] = self._md[i]
            else:
                raise ValueError(f"nominal plant: command kind {cmd.kind!r} is not supported for {p.robot_type}")
        self._F, self._den, self._q, self._rot = F, den, q, rot

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        """Rates of the (n, 7) state (x, y, theta, u, w, omega, steering angle) under the held commands."""
        dx = np.zeros_like(x)
        th, u, w, om = x[:, 2], x[:, 3], x[:, 4], x[:, 5]
        c, s = np.cos(th), np.sin(th)
        dx[:, 0] = u * c - w * s
        dx[:, 1] = u * s + w * c
        dx[:, 2] = om
        F, den, q, rot = self._F, self._den, self._q, self._rot
        dx[:, 3] = (F[:, 0] + q[:, 0] * om**2) / den[:, 0] + rot[:, 0] * om * w
        dx[:, 4] = F[:, 1] / den[:, 1] - rot[:, 1] * om * u
        dx[:, 5] = (F[:, 2] - q[:, 1] * u * om) / den[:, 2]
        loaded = self.loads is not None
        if loaded:
            dx[:, 3:6] += self._load_rates(c, s)
        car = self._carlike
        if car.any():
            dx[car, 2] = u[car] * np.tan(x[car, 6]) / self._wheelbase  # omega is re-derived after each period
            dx[car, 3] = self._accel[car] + (dx[car, 3] if loaded else 0.0)  # only the forward load acts
            dx[car, 4:6] = 0.0
            dx[car, 6] = self._steer_rate[car]
        return dx

    def _load_rates(self, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(n, 3) body accelerations from the world-frame loads at the chassis' centre of mass at
        headings (cos, sin): forward part / m_e; lateral part / m_e where the robot moves sideways
        (else the wheels take it); moment about the origin, the lever's included, / I_e."""
        loads = self.loads
        assert loads is not None  # called only while loads are held
        f_x, f_y, m_z = loads.T
        f_u, f_w = f_x * c + f_y * s, -f_x * s + f_y * c
        moment = m_z + self.chassis.x * f_w - self.chassis.y * f_u
        return np.column_stack([f_u / self._m_e, np.where(self._lateral, f_w / self._m_e, 0.0), moment / self._i_e])


def _check_pair(params: RobotParams, values: np.ndarray) -> None:
    if values.shape != (2,):
        raise ValueError(f"a {params.robot_type} robot takes 2 command values, got shape {values.shape}")


def _body3(params: RobotParams, values: np.ndarray) -> tuple[float, float, float]:
    """(2,) unicycle values -> (first, 0, second); (3,) holonomic values as they are."""
    v = np.asarray(values, float)
    if v.shape == (2,):
        return float(v[0]), 0.0, float(v[1])
    if v.shape == (3,) and params.holonomic:
        return float(v[0]), float(v[1]), float(v[2])
    raise ValueError(f"a {params.robot_type} robot takes 2 command values, got shape {v.shape}")
