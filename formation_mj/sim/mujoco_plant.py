"""The MuJoCo plant: sensors -> robot states; drive-layer voltages -> `data.ctrl`; `mj_step`.

Index maps (sensor slices, actuator ids, qpos addresses) are computed once. Between control
instants the voltages are held, as a voltage-mode motor driver does, and the physics advances
with `mujoco.mj_step(model, data, nstep=k)`.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from formation_mj.control.base import RobotState
from formation_mj.params import RobotParams
from formation_mj.robots.params import wheel_actuators
from formation_mj.safety import Bodies, bodies_of, geom_owners


@contextlib.contextmanager
def quiet_warnings() -> Iterator[None]:
    """MuJoCo's warnings silenced while a run steps: `problem()` reads the same warning from the
    model's counters and fails the run with one formation-mj line, instead of the dozens of log
    lines MuJoCo's handler would print, one per step, before the loop stops."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: None)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


@dataclass(frozen=True)
class RobotIndex:
    """Where one robot lives in the compiled model."""

    name: str
    root_body: int
    qpos: int  # address of the free joint's qpos (x, y, z, qw, qx, qy, qz)
    actuators: np.ndarray  # wheel-motor actuator ids
    gears: np.ndarray
    pos: slice
    quat: slice
    vel: slice
    gyro: slice
    wheel_vel: np.ndarray  # sensordata addresses of the wheel rates
    steer_actuator: int = -1
    steer_pos: int = -1


def index_robot(model: mujoco.MjModel, name: str) -> RobotIndex:
    prefix = f"{name}/"

    def sensor(s: str) -> slice:
        sid = model.sensor(f"{prefix}{s}").id
        adr = model.sensor_adr[sid]
        return slice(adr, adr + model.sensor_dim[sid])

    acts = np.array(wheel_actuators(model, prefix))
    wheel_vel = []
    for a in acts:
        joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0])
        wheel_vel.append(sensor(f"{joint.removeprefix(prefix)}_vel").start)
    root = model.body(f"{prefix}chassis").id
    free = model.body_jntadr[model.body_rootid[root]]
    steer_act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{prefix}steer")
    steer_pos = sensor("steer_pos").start if steer_act >= 0 else -1
    return RobotIndex(
        name=name,
        root_body=root,
        qpos=int(model.jnt_qposadr[free]),
        actuators=acts,
        gears=model.actuator_gear[acts, 0].copy(),
        pos=sensor("pos"),
        quat=sensor("quat"),
        vel=sensor("vel"),
        gyro=sensor("gyro"),
        wheel_vel=np.array(wheel_vel),
        steer_actuator=steer_act,
        steer_pos=steer_pos,
    )


NO_CONTACTS = np.zeros((0, 3))
COS_TIPPED = float(np.cos(np.radians(45.0)))  # a chassis tilted more than 45 deg has tipped over


class MujocoPlant:
    """Steps the composed scene; reads sensors; writes voltages."""

    def __init__(self, model: mujoco.MjModel, params: Sequence[RobotParams], bodies: Bodies | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = list(params)
        self.index = [index_robot(model, p.name) for p in self.params]
        self.timestep = float(model.opt.timestep)
        # the body (robot or static geom, `formation_mj.safety.Bodies`) of each footprint geom, so
        # reading the touching pairs is one fancy index per step
        bodies = bodies if bodies is not None else bodies_of(model, self.params)
        self._owner = geom_owners(model, bodies)
        self._n_robots = bodies.n_robots
        self._n_bodies = len(bodies.names)
        # one sensordata gather per step: pos (3), quat (4), u, w, omega, the wheel rates (W_max), steer
        w_max = max(len(ix.actuators) for ix in self.index)
        self.wheel_pad = np.array([[j >= len(ix.actuators) for j in range(w_max)] for ix in self.index])
        self._padded = bool(self.wheel_pad.any())
        pad = lambda a, fill: np.array([np.pad(x, (0, w_max - len(x)), constant_values=fill) for x in a])  # noqa: E731
        self.wheel_actuators = pad([ix.actuators for ix in self.index], 0)
        self._gears = pad([ix.gears for ix in self.index], np.nan)
        wheel_rows = pad([ix.wheel_vel for ix in self.index], 0)
        self._gather = np.array([[*range(ix.pos.start, ix.pos.stop), *range(ix.quat.start, ix.quat.stop),
                                  ix.vel.start, ix.vel.start + 1, ix.gyro.start + 2, *rows, max(ix.steer_pos, 0)]
                                 for ix, rows in zip(self.index, wheel_rows, strict=True)])
        self._check_gather = self._gather[:, [0, 1, 4, 5]].copy()
        self._warnings = self.data.warning.number  # a view: the counts as MuJoCo updates them
        # views of the data's buffers, which never move: each attribute read of `MjData` builds a
        # new array object, and the loop reads these every control step
        self.ctrl, self._sensordata = self.data.ctrl, self.data.sensordata
        self._qpos, self._qvel, self._force = self.data.qpos, self.data.qvel, self.data.actuator_force
        self._has_steer = np.array([ix.steer_pos >= 0 for ix in self.index])
        self._w_max = w_max
        # qpos of each driven wheel's hinge, in the wheel order of the rates (padding reads qpos[0])
        self._wheel_qpos = pad([[model.jnt_qposadr[model.actuator_trnid[a, 0]] for a in ix.actuators]
                                for ix in self.index], 0).astype(int)
        self.pos3, self.quat = np.zeros((len(self.index), 3)), np.zeros((len(self.index), 4))
        mujoco.mj_forward(model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every robot's state from the sensors in one gather; also sets `pos3` and `quat`.

        Returns:
            (R, 6) rows (x, y, theta, u, w, omega); (R, W_max) wheel rates, NaN past a robot's
            wheels; (R,) steering angles (0 for robots without steering).
        """
        g = self._sensordata[self._gather]
        q = self.quat = g[:, 3:7]
        self.pos3 = g[:, :3]
        rows = np.empty((len(g), 6))
        rows[:, :2] = g[:, :2]
        rows[:, 2] = np.arctan2(2.0 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1.0 - 2.0 * (q[:, 2] ** 2 + q[:, 3] ** 2))
        rows[:, 3:] = g[:, 7:10]
        rates = g[:, 10:10 + self._w_max]
        if self._padded:
            rates[self.wheel_pad] = np.nan
        return rows, rates, np.where(self._has_steer, g[:, -1], 0.0)

    def states(self) -> list[RobotState]:
        rows, rates, steer = self.state_arrays()
        t = self.time
        return [RobotState(*r.tolist(), wheel_rates=w[: len(ix.actuators)].copy(), steer=float(st), stamp=t)
                for r, w, st, ix in zip(rows, rates, steer, self.index, strict=True)]

    def wheel_angles(self) -> np.ndarray:
        """(R, W_max) driven-wheel joint angles [rad] (NaN padding): the wheels as simulated."""
        angles = self._qpos[self._wheel_qpos]
        angles[self.wheel_pad] = np.nan
        return angles

    def set_velocities(self, velocities: Sequence[tuple[float, float, float]]) -> None:
        """Initial body velocities (u, w, omega), with the wheels rolling to match."""
        m, d = self.model, self.data
        for ix, p, vel in zip(self.index, self.params, velocities, strict=True):
            if not any(vel):
                continue
            qw, qz = d.qpos[ix.qpos + 3], d.qpos[ix.qpos + 6]
            yaw = 2.0 * np.arctan2(qz, qw)
            u, w, om = vel
            dof = m.jnt_dofadr[m.body_jntadr[m.body_rootid[ix.root_body]]]
            d.qvel[dof:dof + 6] = (u * np.cos(yaw) - w * np.sin(yaw), u * np.sin(yaw) + w * np.cos(yaw), 0, 0, 0, om)
            for a, rate in zip(ix.actuators, p.rolling_rates(np.array(vel)), strict=True):
                d.qvel[m.jnt_dofadr[m.actuator_trnid[a, 0]]] = rate
        mujoco.mj_forward(m, d)

    def apply_voltages(self, robot: int, voltages: np.ndarray) -> None:
        self.data.ctrl[self.index[robot].actuators] = voltages

    def apply_steer(self, robot: int, angle: float) -> None:
        self.data.ctrl[self.index[robot].steer_actuator] = angle

    def delivered_torques(self, robot: int) -> np.ndarray:
        """Wheel torques the motors delivered in the last physics step [N m]."""
        ix = self.index[robot]
        return self.data.actuator_force[ix.actuators] * ix.gears

    def all_delivered_torques(self) -> np.ndarray:
        """(R, W_max) `delivered_torques` of every robot, NaN past a robot's wheels."""
        return self._force[self.wheel_actuators] * self._gears

    def chassis_contacts(self) -> np.ndarray:
        """(m, 3) rows (body a, body b, penetration depth [m]), a < b, one per pair of footprint
        geoms' owners in contact now (depth of the pair's deepest contact, -dist)."""
        d = self.data
        if d.ncon == 0:
            return NO_CONTACTS
        owner = self._owner[d.contact.geom]
        keep = (owner.min(axis=1) >= 0) & (owner.min(axis=1) < self._n_robots) & (owner[:, 0] != owner[:, 1])
        if not keep.any():
            return NO_CONTACTS
        ab = np.sort(owner[keep], axis=1)
        key, inverse = np.unique(ab[:, 0] * self._n_bodies + ab[:, 1], return_inverse=True)
        depth = np.full(len(key), -np.inf)
        np.maximum.at(depth, inverse, -d.contact.dist[keep])
        return np.column_stack([key // self._n_bodies, key % self._n_bodies, depth])

    def advance(self, control_period: float) -> None:
        """Step the physics over one control period [s] (whole timesteps; the inputs set are held)."""
        steps = max(1, round(control_period / self.timestep))
        mujoco.mj_step(self.model, self.data, nstep=steps)

    def problem(self, arena_half_size: tuple[float, float]) -> str | None:
        """Why the run must stop (NaN, MuJoCo warning, tipped over, left the arena), else None."""
        d = self.data
        if not math.isfinite(float(self._qpos.sum() + self._qvel.sum())):
            return "NaN or Inf in the simulation state"
        counts = self._warnings
        if counts.any():
            w = int(counts.nonzero()[0][0])
            return f"MuJoCo warning {mujoco.mjtWarning(w).name} at t = {d.time:.3f} s"
        g = self._sensordata[self._check_gather]  # x, y, q_x, q_y of each chassis
        up = 1.0 - 2.0 * (g[:, 2] ** 2 + g[:, 3] ** 2)  # world-z component of each body z axis
        tipped = up < COS_TIPPED
        out = np.abs(g[:, :2]) > arena_half_size  # (R, 2); whole-array reductions are the cheap ones
        if not (tipped.any() or out.any()):
            return None
        out = out.any(axis=1)
        if tipped.any():
            return f"robot {self.index[int(np.argmax(tipped))].name!r} tipped over at t = {d.time:.3f} s"
        return f"robot {self.index[int(np.argmax(out))].name!r} left the arena at t = {d.time:.3f} s"
