"""The `carlike` drive class of file robots (robots/file_robot.py): driven rear wheels and one
steering hinge, under the shipped car-like robot's contract (robots/carlike.py,
assets/mjcf/carlike/README.md), so that `CarlikeDrive` and the nominal bicycle model drive it.

- The rear wheels are the mapping's `wheels.left` and `wheels.right`; the origin is their axle's
  midpoint and forward is perpendicular to that axle, as for a differential robot. `CarlikeDrive`
  gives every driven wheel the same torque (an open differential), so each driven joint's axis is
  made to point left (a positive rate rolls forward); a reversed one is listed as a change.
- The steering is one joint (`steering.joint`: the front wheel or the whole front axle turns) or
  two (`steering.joints`, the left and the right knuckle of an Ackermann front axle), each turning
  about the vertical; each axis is made to point up (a positive angle turns left), each range must
  be symmetric about 0. The file's actuators on them are removed; formation-mj adds the shipped
  car's servo: a `<position>` actuator `steer` (gain `steering.kp`, critically damped), a
  `steer_pos` sensor and the `steer_rate_limit` numeric. One joint: the servo is on it, its range is
  the steering limit. Two: the servo is on a virtual steering joint at the knuckles' midpoint (the
  bicycle model's front wheel: armature `VIRTUAL_ARMATURE`, mass `VIRTUAL_MASS`), to which each
  knuckle is held by a joint equality with the Ackermann angle, tan d_L,R = tan d / (1 -+ k tan d),
  k = knuckle track / (2 wheelbase), as a 4th-order polynomial (MuJoCo's joint coupling); the
  steering limit is the bicycle angle at which the inner knuckle reaches its range.
- The wheelbase is the distance from the rear axle to the steering axis along forward, read by
  robots/read_params.py from the servo joint's anchor; it must lie on the centre line.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from formation_mj.robots.file_errors import RobotFileError

STEER_KP = 100.0  # N m/rad, the shipped car's servo
STEER_RATE_LIMIT = 2.0  # rad/s, the shipped car's
CENTRE_LINE_TOLERANCE = 1e-3  # m: how far the steering axis may sit off the centre line
VERTICAL_TOLERANCE = 1e-3  # 1 - |axis . z| at most this
KEY = "steering.joint"
VIRTUAL = "steer_virtual"  # the virtual steering joint (and its body) of a pair of knuckles
VIRTUAL_ARMATURE = 1e-3  # kg m^2, the shipped car's steering armature
VIRTUAL_MASS = 1e-10  # kg: MuJoCo wants a moving body to have mass; this adds nothing one can read
EQUALITY_TIMECONST = 0.005  # s: the knuckles follow the virtual joint 4 x stiffer than MuJoCo's default (0.02 s)


def check_steering(spec: mujoco.MjSpec, file: Path | str, joints: tuple[str, ...], wheels: tuple[str, ...]) -> None:
    """One steering joint or two (left, right), each existing, a hinge and not a driven wheel."""
    if not joints:
        raise RobotFileError(file, KEY, "a carlike robot needs its steering joint (steering = { joint = \"...\" })")
    if len(joints) > 2 or len(set(joints)) != len(joints):
        raise RobotFileError(file, KEY, f"expected one steering joint or two different ones (left, right knuckle), "
                             f"got {', '.join(joints)}")
    if spec.joint(VIRTUAL) is not None or spec.body(VIRTUAL) is not None:
        raise RobotFileError(file, "file", f"a joint or body is named {VIRTUAL!r}, a name formation-mj adds; rename it")
    for joint in joints:
        _check_one(spec, file, joint, wheels)


def _check_one(spec: mujoco.MjSpec, file: Path | str, joint: str, wheels: tuple[str, ...]) -> None:
    found = spec.joint(joint)
    if found is None:
        hinges = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE and j.name]
        raise RobotFileError(file, KEY, f"no joint {joint!r}; hinge joints in the file: {', '.join(hinges) or 'none'}")
    if found.type != mujoco.mjtJoint.mjJNT_HINGE:
        raise RobotFileError(file, KEY, f"joint {joint!r} is a {str(found.type).rsplit('_', 1)[-1].lower()} joint, "
                             "expected a hinge")
    if joint in wheels:
        raise RobotFileError(file, KEY, f"joint {joint!r} is also a driven wheel")


def orient(spec: mujoco.MjSpec, model: mujoco.MjModel, data: mujoco.MjData, rot: np.ndarray, file: Path | str,
           joints: tuple[str, ...], driven: tuple[str, ...], forward: np.ndarray) -> list[str]:
    """Make each driven wheel roll forward and each steering joint turn left for a positive rate or
    angle (reversing joint axes in the spec); check the steering ranges. Returns the changes made.
    `rot`: the chassis axes in the world; `forward`: (x, y) in the chassis frame."""
    changes = []
    for name in driven:
        axle = rot.T @ data.xaxis[model.joint(name).id]
        drive = np.cross(axle, [0.0, 0.0, 1.0])[:2]
        if float(drive @ forward) < 0.0:
            reverse_joint(spec.joint(name))
            changes.append(f"wheel joint {name!r}: axis reversed, so that a positive rate rolls forward "
                           "(the open differential gives both wheels one torque)")
    for joint in joints:
        up = float((rot.T @ data.xaxis[model.joint(joint).id])[2])
        if 1.0 - abs(up) > VERTICAL_TOLERANCE:
            raise RobotFileError(file, KEY, f"joint {joint!r} does not turn about the vertical (axis . z = {up:.3g})")
        joint_range(model, file, joint)
        if up < 0.0:
            reverse_joint(spec.joint(joint))
            changes.append(f"steering joint {joint!r}: axis reversed to point up, so that a positive angle turns left")
    return changes


def joint_range(model: mujoco.MjModel, file: Path | str, joint: str) -> float:
    """The steering joint's limit [rad]: its range, which must be symmetric about 0."""
    steer = model.joint(joint)
    low, high = (float(v) for v in model.jnt_range[steer.id])
    if not model.jnt_limited[steer.id] or high <= 0.0:
        raise RobotFileError(file, KEY, f"joint {joint!r} has no range; its range is the steering limit")
    if not math.isclose(-low, high, rel_tol=1e-9):
        raise RobotFileError(file, KEY, f"joint {joint!r} has the range [{low:.4g}, {high:.4g}] rad; expected one "
                             "symmetric about 0 (the steering limit)")
    return high


def axle_geometry(anchors: list[np.ndarray], origin: tuple[float, float], forward: np.ndarray, file: Path | str,
                  joints: tuple[str, ...]) -> tuple[float, float]:
    """(wheelbase, knuckle track) of the steering axes (anchors in the chassis frame): ahead of the
    rear axle, on the centre line (one joint) or symmetric about it, the left knuckle first (two)."""
    left = np.array([-forward[1], forward[0]])
    offsets = [a[:2] - np.asarray(origin) for a in anchors]
    ahead = [float(o @ forward) for o in offsets]
    aside = [float(o @ left) for o in offsets]
    if min(ahead) <= 0.0:
        raise RobotFileError(file, KEY, f"joint {joints[int(np.argmin(ahead))]!r} is {min(ahead):.4g} m ahead of the "
                             "rear axle: no wheelbase")
    if len(joints) == 2 and (aside[0] <= 0.0 or abs(ahead[0] - ahead[1]) > CENTRE_LINE_TOLERANCE):
        raise RobotFileError(file, KEY, f"expected the left knuckle, then the right one, across the car from each "
                             f"other; {joints[0]!r} and {joints[1]!r} are {aside[0]:.4g} and {aside[1]:.4g} m left "
                             f"of the centre line, {ahead[0]:.4g} and {ahead[1]:.4g} m ahead")
    if abs(sum(aside)) > CENTRE_LINE_TOLERANCE * len(joints):
        where = "sits" if len(joints) == 1 else "and its partner sit, on average,"
        raise RobotFileError(file, KEY, f"joint {joints[0]!r} {where} {sum(aside) / len(joints):.4g} m off the centre "
                             "line; the bicycle model steers on it")
    return float(np.mean(ahead)), aside[0] - aside[-1]


def add_servo(spec: mujoco.MjSpec, joints: tuple[str, ...], kp: float, rate_limit: float,
              knuckles: tuple[np.ndarray, float, float, float] | None = None) -> list[str]:
    """formation-mj's steering servo in place of the file's actuators on the steering joints; the
    changes made. Two knuckles need `knuckles`: (their anchors' midpoint in the chassis frame, the
    wheelbase, the knuckle track, the smaller knuckle limit [rad])."""
    changes = []
    for act in list(spec.actuators):
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in joints:
            changes.append(f"removed the file's actuator {act.name or '(unnamed)'!r} on steering joint {act.target!r} "
                           "(formation-mj's servo steers it)")
            spec.delete(act)
    servo_joint = joints[0] if knuckles is None else _virtual(spec, joints, *knuckles, changes)
    servo = spec.add_actuator(name="steer", target=servo_joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    servo.set_to_position(kp=kp, dampratio=1.0, inheritrange=True)  # ctrlrange = the joint's range, in radians
    spec.add_sensor(name="steer_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                    objname=servo_joint)
    numeric = spec.numeric("steer_rate_limit")
    if numeric is not None:
        spec.delete(numeric)
    spec.add_numeric(name="steer_rate_limit", data=[rate_limit], size=1)
    return changes


def ackermann(delta: np.ndarray, k: float, side: float) -> np.ndarray:
    """The knuckle angle of the left (side +1) or right (-1) wheel for the bicycle angle delta:
    tan d = tan delta / (1 - side k tan delta), k = knuckle track / (2 wheelbase)."""
    tan = np.tan(delta)
    return np.arctan2(tan, 1.0 - side * k * tan)


def _virtual(spec: mujoco.MjSpec, joints: tuple[str, ...], mid: np.ndarray, wheelbase: float, track: float,
             limit: float, changes: list[str]) -> str:
    """The virtual steering joint at the knuckles' midpoint, each knuckle coupled to it (module docstring)."""
    k = track / (2.0 * wheelbase)
    bicycle = float(np.arctan(np.tan(limit) / (1.0 + k * np.tan(limit))))  # the inner knuckle reaches `limit`
    body = spec.body("chassis").add_body(name=VIRTUAL, pos=[float(c) for c in mid])
    unit = math.degrees(1.0) if spec.compiler.degree else 1.0  # the file's angle unit
    body.add_joint(name=VIRTUAL, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0], armature=VIRTUAL_ARMATURE,
                   range=[-bicycle * unit, bicycle * unit], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    body.explicitinertial = True
    body.mass, body.inertia = VIRTUAL_MASS, [VIRTUAL_MASS * 1e-4] * 3
    grid = np.linspace(-bicycle, bicycle, 201)
    for joint, side in zip(joints, (1.0, -1.0), strict=True):
        coef = np.polynomial.polynomial.polyfit(grid, ackermann(grid, k, side), 4)
        equality = spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=joint, name2=VIRTUAL)
        equality.data[:5] = [float(c) for c in coef]
        equality.solref = [EQUALITY_TIMECONST, 1.0]
        changes.append(f"steering joint {joint!r}: held to the Ackermann angle of a virtual steering joint "
                       f"{VIRTUAL!r} (knuckle track {track:.4g} m, wheelbase {wheelbase:.4g} m; limit "
                       f"+-{bicycle:.4g} rad)")
    return VIRTUAL


def check_steer_name(spec: mujoco.MjSpec, file: Path | str, joints: tuple[str, ...]) -> None:
    """The plant takes an actuator named `steer` as the steering servo: the file's must be on a
    steering joint (then it is replaced) or be renamed."""
    act = spec.actuator("steer")
    if act is not None and act.target not in joints:
        raise RobotFileError(file, "actuation", "an actuator is named 'steer', the name of formation-mj's steering "
                             "servo; rename it")


def reverse_joint(joint: mujoco.MjsJoint) -> None:
    """A joint's positive direction turned round: its axis and its range mirrored."""
    joint.axis = [-float(c) for c in joint.axis]
    if joint.range[1] > joint.range[0]:
        joint.range = [-float(joint.range[1]), -float(joint.range[0])]
