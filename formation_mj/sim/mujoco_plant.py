"""The MuJoCo plant: sensors -> robot states; drive-layer voltages -> `data.ctrl`; `mj_step`.

Index maps (sensor slices, actuator ids, qpos addresses) are computed once. Between control
instants the voltages are held, as a voltage-mode motor driver does, and the physics advances
with `mujoco.mj_step(model, data, nstep=k)`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from formation_mj.control.base import RobotState
from formation_mj.params import RobotParams
from formation_mj.robots.read_params import wheel_actuators
from formation_mj.safety import Bodies, bodies_of, geom_owners
from formation_mj.sim.mujoco_worlds import MujocoWorlds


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
        self.owner, self.n_robots, self.n_bodies = geom_owners(model, bodies), bodies.n_robots, len(bodies.names)
        self.ctrl = self.data.ctrl  # a view: each attribute read of `MjData` builds a new array object
        # the plant alone reads itself as the loop reads the plants of a batch: one implementation
        self.reads = MujocoWorlds([self])
        self.wheel_actuators = np.array([np.pad(ix.actuators, (0, self.reads.wheel_pad.shape[1] - len(ix.actuators)))
                                         for ix in self.index])
        mujoco.mj_forward(model, self.data)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def state_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`MujocoWorlds.state_arrays` of this plant alone."""
        return self.reads.state_arrays()

    @property
    def pos3(self) -> np.ndarray:
        return self.reads.pos3

    @property
    def quat(self) -> np.ndarray:
        return self.reads.quat

    def states(self) -> list[RobotState]:
        rows, rates, steer = self.state_arrays()
        t = self.time
        return [RobotState(*r.tolist(), wheel_rates=w[: len(ix.actuators)].copy(),  # type: ignore[misc]  # 8 columns
                           steer=float(st), stamp=t)
                for r, w, st, ix in zip(rows, rates, steer, self.index, strict=True)]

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
        return self.reads.delivered_torques()

    def chassis_contacts(self) -> np.ndarray:
        """`MujocoWorlds.chassis_contacts` of this plant alone."""
        return self.reads.chassis_contacts()[0]

    def advance(self, control_period: float) -> None:
        """Step the physics over one control period [s] (whole timesteps; the inputs set are held)."""
        steps = max(1, round(control_period / self.timestep))
        mujoco.mj_step(self.model, self.data, nstep=steps)

    def problem(self, arena_half_size: tuple[float, float]) -> str | None:
        """Why the run must stop (NaN, MuJoCo warning, tipped over, left the arena), else None."""
        return self.reads.problems(np.array([arena_half_size], float))[0]
