"""Read a robot's nominal `RobotParams` from the unperturbed compiled model.

Nothing here is typed twice: wheel radius and positions come from the wheel geoms and bodies,
drive directions from the wheel joint axes, mass and yaw inertia from the bodies of the robot's
subtree, motor constants from its `<general>` DC-motor actuators, the look-ahead distance from
the `lookahead` site. Names follow the robot files' contract (assets/mjcf/*/README.md).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from formation_mj.footprint import Footprint, chassis_geoms, geom_outline, union
from formation_mj.params import MotorParams, RobotParams, WheelActuators
from formation_mj.robots.model_actuation import MARKER, motor_equivalent, read_wheel_actuators
from formation_mj.robots.types import get_robot_type


def subtree_bodies(model: mujoco.MjModel, root: int) -> list[int]:
    """Ids of `root` and every body below it, ascending.

    MuJoCo stores bodies in depth-first order, so a subtree is the run of ids after `root` whose
    parents are in it: the cost is the subtree's size, not the model's (many-robot scenes).
    """
    out, members = [root], {root}
    parent = model.body_parentid
    for b in range(root + 1, model.nbody):
        if int(parent[b]) not in members:
            break
        out.append(b)
        members.add(b)
    return out


def motor_actuators(model: mujoco.MjModel) -> dict[str, list[int]]:
    """Ids of every robot's wheel-motor actuators (`<robot>/motor*`, in file order), keyed by the
    prefix `<robot>/`: one pass over the actuators per scene, not one per robot."""
    out: dict[str, list[int]] = {}
    for a in range(model.nu):
        robot, slash, local = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or "").rpartition("/")
        if slash and local.startswith("motor"):
            out.setdefault(f"{robot}/", []).append(a)
    return out


def wheel_actuators(model: mujoco.MjModel, prefix: str, motors: dict[str, list[int]] | None = None) -> list[int]:
    """Ids of the robot's wheel-motor actuators (`<prefix>motor*`), in file order."""
    return list((motor_actuators(model) if motors is None else motors).get(prefix, []))


def motor_params(model: mujoco.MjModel, actuator: int) -> MotorParams:
    """Invert the `<general>` voltage form: gain = K/R, bias[2] = -K^2/R, gear N; the rotor
    inertia from the armature reflected onto the wheel joint (N^2 J_rotor), plus any actuator armature."""
    gain = float(model.actuator_gainprm[actuator, 0])
    k = -float(model.actuator_biasprm[actuator, 2]) / gain
    gear = float(model.actuator_gear[actuator, 0])
    dof = model.jnt_dofadr[model.actuator_trnid[actuator, 0]]
    return MotorParams(
        k=k,
        resistance=k / gain,
        gear=gear,
        v_max=float(model.actuator_ctrlrange[actuator, 1]),
        i_max=float(model.actuator_forcerange[actuator, 1]) / k,
        rotor_inertia=float(model.dof_armature[dof]) / gear**2 + float(model.actuator_armature[actuator]),
    )


def scratch_data(model: mujoco.MjModel) -> mujoco.MjData:
    """A fresh `MjData` with the kinematics at qpos0: what `read_params` evaluates."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def read_all_params(model: mujoco.MjModel, robots: list[tuple[str, str]]) -> list[RobotParams]:
    """`read_params` of every (name, robot type), sharing one scratch `MjData` and the actuator
    names: linear in the robot count (one `MjData` per robot would make it quadratic)."""
    data, motors = scratch_data(model), motor_actuators(model)
    return [read_params(model, f"{name}/", rtype, data=data, motors=motors) for name, rtype in robots]


def read_params(model: mujoco.MjModel, prefix: str, robot_type: str, *, data: mujoco.MjData | None = None,
                motors: dict[str, list[int]] | None = None) -> RobotParams:
    """Nominal parameters of the robot whose element names start with `prefix` (e.g. `f1/`).

    Evaluates the model at qpos0 on a scratch `MjData` (`data`, from `scratch_data`, or a new
    one), so it never disturbs a running simulation.
    """
    data = scratch_data(model) if data is None else data
    name = prefix.rstrip("/")
    root = model.body(f"{prefix}chassis").id
    origin = model.site(f"{prefix}origin").id
    o_pos, o_rot = data.site_xpos[origin], data.site_xmat[origin].reshape(3, 3)

    def local(p: np.ndarray) -> np.ndarray:
        return (o_rot.T @ (p - o_pos))[:2]

    actuators = wheel_actuators(model, prefix, motors)
    if not actuators:
        raise ValueError(f"robot {name!r}: no actuators named '{prefix}motor*'")
    positions, axes, radii, spin = _wheels(model, data, actuators, o_rot, local)
    look = model.site(f"{prefix}lookahead").id
    chassis_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{prefix}chassis")
    steered = get_robot_type(robot_type).steered
    wheelbase, steer_limit, steer_rate = _steering(model, data, prefix, local) if steered else (0.0, 0.0, 0.0)
    footprint = union([geom_outline(model, data, g, local) for g in chassis_geoms(model, root)])
    motor, own = _actuation(model, prefix, actuators)
    return RobotParams(
        name=name,
        robot_type=robot_type,
        kind=get_robot_type(robot_type).kind,
        mass=float(model.body_subtreemass[root]),
        inertia_z=_yaw_inertia(model, data, root, local),
        com_offset=float(local(data.subtree_com[root])[0]),
        wheel_radius=float(np.mean(radii)),
        wheel_positions=np.array(positions),
        wheel_axes=np.array(axes),
        wheel_spin_inertia=float(np.mean(spin)),
        lookahead=float(local(data.site_xpos[look])[0]),
        body_radius=_body_radius(model, chassis_geom, footprint),
        motor=motor,
        wheelbase=wheelbase,
        steer_limit=steer_limit,
        steer_rate_limit=steer_rate,
        footprint=footprint,
        actuators=own,
    )


def _actuation(model: mujoco.MjModel, prefix: str, actuators: list[int]) -> tuple[MotorParams, WheelActuators | None]:
    """formation-mj's DC motors, or (a file robot with `actuation = "model"`, marked by a numeric)
    the file's own actuators and the DC-motor constants of their limits (robots/model_actuation.py)."""
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, f"{prefix}{MARKER}") < 0:
        return motor_params(model, actuators[0]), None
    own = read_wheel_actuators(model, actuators)
    a = actuators[0]
    dof = model.jnt_dofadr[model.actuator_trnid[a, 0]]
    rotor = float(model.dof_armature[dof]) / float(own.gear[0]) ** 2 + float(model.actuator_armature[a])
    return motor_equivalent(own, rotor), own


def _body_radius(model: mujoco.MjModel, chassis_geom: int, footprint: Footprint | None) -> float:
    """The `chassis` geom's radius; a file robot has none: its footprint's circumradius about the origin."""
    if chassis_geom >= 0:
        return float(model.geom_size[chassis_geom, 0])
    return circumradius(footprint) if footprint is not None else 0.0


def circumradius(footprint: Footprint) -> float:
    """Radius of the smallest disc about the origin that holds the footprint [m]."""
    return float(np.max(np.linalg.norm(footprint.vertices, axis=1)) + footprint.radius)


Local = Callable[[np.ndarray], np.ndarray]  # a world point -> (x, y) in the robot's origin frame


def _yaw_inertia(model: mujoco.MjModel, data: mujoco.MjData, root: int, local: Local) -> float:
    """Yaw inertia of the robot's subtree about its origin (parallel-axis theorem, body by body)."""
    inertia_z = 0.0
    for b in subtree_bodies(model, root):
        rot = data.ximat[b].reshape(3, 3)
        inertia_world = rot @ np.diag(model.body_inertia[b]) @ rot.T
        r = local(data.xipos[b])
        inertia_z += inertia_world[2, 2] + model.body_mass[b] * float(r @ r)
    return inertia_z


def _wheels(model: mujoco.MjModel, data: mujoco.MjData, actuators: list[int], o_rot: np.ndarray,
            local: Local) -> tuple[list, list, list[float], list]:
    """Per driven wheel: position and drive direction in the robot frame, radius, spin inertia
    (the wheel's own about its axle, plus joint and reflected actuator armature)."""
    positions, axes, radii, spin = [], [], [], []
    for a in actuators:
        joint = model.actuator_trnid[a, 0]
        body = model.jnt_bodyid[joint]
        axis_world = data.xaxis[joint]
        drive = np.cross(axis_world, [0.0, 0.0, 1.0])
        axes.append((o_rot.T @ drive)[:2] / np.linalg.norm(drive[:2]))
        positions.append(local(data.xpos[body]))
        wheel_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, model.body(body).name)
        radii.append(float(model.geom_size[wheel_geom, 0]) if wheel_geom >= 0 else _roller_wheel_radius(model, data, body))
        rot = data.ximat[body].reshape(3, 3)
        i_axis = float(axis_world @ rot @ np.diag(model.body_inertia[body]) @ rot.T @ axis_world)
        dof = model.jnt_dofadr[joint]
        spin.append(i_axis + model.dof_armature[dof] + model.actuator_armature[a] * model.actuator_gear[a, 0] ** 2)
    return positions, axes, radii, spin


def _steering(model: mujoco.MjModel, data: mujoco.MjData, prefix: str, local: Local) -> tuple[float, float, float]:
    """(wheelbase, steer limit, steer rate limit) of a steered type: its file has a `steer` servo (on the
    shipped car the joint `steer`; on a file robot its steering joint) and the rate-limit numeric."""
    servo = model.actuator(f"{prefix}steer")
    wheelbase = float(local(data.xanchor[servo.trnid[0]])[0])
    steer_limit = float(servo.ctrlrange[1])
    steer_rate = float(_numeric(model, f"{prefix}steer_rate_limit", default=np.inf))
    return wheelbase, steer_limit, steer_rate


def _roller_wheel_radius(model: mujoco.MjModel, data: mujoco.MjData, wheel_body: int) -> float:
    """Rolling radius of a roller wheel: how far its colliding geoms reach below the hub."""
    hub_z = data.xpos[wheel_body, 2]
    low = np.inf
    for g in range(model.ngeom):
        if model.geom_conaffinity[g] == 0 or wheel_body not in _ancestors(model, model.geom_bodyid[g]):
            continue
        rot = data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            size = np.full(3, size[0])
        low = min(low, data.geom_xpos[g, 2] - float(np.linalg.norm(rot[2] * size)))
    return float(hub_z - low)


def _ancestors(model: mujoco.MjModel, body: int) -> set[int]:
    out = {body}
    while body > 0:
        body = model.body_parentid[body]
        out.add(body)
    return out


def _numeric(model: mujoco.MjModel, name: str, default: float) -> float:
    try:
        return float(model.numeric(name).data[0])
    except KeyError:
        return default
