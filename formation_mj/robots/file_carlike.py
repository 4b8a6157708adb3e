"""The `carlike` drive class of file robots (robots/file_robot.py): driven rear wheels and one
steering hinge, under the shipped car-like robot's contract (robots/carlike.py,
assets/mjcf/carlike/README.md), so that `CarlikeDrive` and the nominal bicycle model drive it.

- The rear wheels are the mapping's `wheels.left` and `wheels.right`; the origin is their axle's
  midpoint and forward is perpendicular to that axle, as for a differential robot. `CarlikeDrive`
  gives every driven wheel the same torque (an open differential), so each driven joint's axis is
  made to point left (a positive rate rolls forward); a reversed one is listed as a change.
- The steering joint (`steering.joint`) turns the front wheel or the whole front axle about the
  vertical; its axis is made to point up (a positive angle turns left), its range must be symmetric
  about 0 and is the steering limit. The file's actuators on it are removed; formation-mj adds the
  shipped car's servo: a `<position>` actuator `steer` (gain `steering.kp`, critically damped,
  ctrlrange the joint's range), a `steer_pos` sensor and the `steer_rate_limit` numeric.
- The wheelbase is the distance from the rear axle to the steering axis along forward, read by
  robots/read_params.py from the joint's anchor; the steering axis must lie on the centre line.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from formation_mj.robots.file_errors import RobotFileError

STEER_KP = 100.0  # N m/rad, the shipped car's servo
STEER_RATE_LIMIT = 2.0  # rad/s, the shipped car's
CENTRE_LINE_TOLERANCE = 1e-3  # m: how far the steering axis may sit off the centre line
VERTICAL_TOLERANCE = 1e-3  # 1 - |axis . z| at most this
KEY = "steering.joint"


def check_steering(spec: mujoco.MjSpec, file: object, joint: str | None, wheels: tuple[str, ...]) -> None:
    """The steering joint must be given, exist, be a hinge and not be a driven wheel."""
    if not joint:
        raise RobotFileError(file, KEY, "a carlike robot needs its steering joint (steering = { joint = \"...\" })")
    found = spec.joint(joint)
    if found is None:
        hinges = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE and j.name]
        raise RobotFileError(file, KEY, f"no joint {joint!r}; hinge joints in the file: {', '.join(hinges) or 'none'}")
    if found.type != mujoco.mjtJoint.mjJNT_HINGE:
        raise RobotFileError(file, KEY, f"joint {joint!r} is a {str(found.type).rsplit('_', 1)[-1].lower()} joint, "
                             "expected a hinge")
    if joint in wheels:
        raise RobotFileError(file, KEY, f"joint {joint!r} is also a driven wheel")


def orient(spec: mujoco.MjSpec, model: mujoco.MjModel, data: mujoco.MjData, rot: np.ndarray, file: object,
           joint: str, driven: tuple[str, ...], forward: np.ndarray) -> list[str]:
    """Make each driven wheel roll forward and the steering turn left for a positive rate or angle
    (reversing joint axes in the spec); check the steering range. Returns the changes made.
    `rot`: the chassis axes in the world; `forward`: (x, y) in the chassis frame."""
    changes = []
    for name in driven:
        axle = rot.T @ data.xaxis[model.joint(name).id]
        drive = np.cross(axle, [0.0, 0.0, 1.0])[:2]
        if float(drive @ forward) < 0.0:
            _reverse(spec.joint(name))
            changes.append(f"wheel joint {name!r}: axis reversed, so that a positive rate rolls forward "
                           "(the open differential gives both wheels one torque)")
    steer = model.joint(joint)
    up = float((rot.T @ data.xaxis[steer.id])[2])
    if 1.0 - abs(up) > VERTICAL_TOLERANCE:
        raise RobotFileError(file, KEY, f"joint {joint!r} does not turn about the vertical (axis . z = {up:.3g})")
    low, high = (float(v) for v in model.jnt_range[steer.id])
    if not model.jnt_limited[steer.id] or high <= 0.0:
        raise RobotFileError(file, KEY, f"joint {joint!r} has no range; its range is the steering limit")
    if not math.isclose(-low, high, rel_tol=1e-9):
        raise RobotFileError(file, KEY, f"joint {joint!r} has the range [{low:.4g}, {high:.4g}] rad; expected one "
                             "symmetric about 0 (the steering limit)")
    if up < 0.0:
        _reverse(spec.joint(joint))
        changes.append(f"steering joint {joint!r}: axis reversed to point up, so that a positive angle turns left")
    return changes


def check_axis_position(anchor: np.ndarray, origin: tuple[float, float], forward: np.ndarray, file: object,
                        joint: str) -> None:
    """The steering axis (its anchor, chassis frame) must lie ahead of the rear axle on the centre line."""
    offset = anchor[:2] - np.asarray(origin)
    ahead = float(offset @ forward)
    aside = float(offset @ np.array([-forward[1], forward[0]]))
    if ahead <= 0.0:
        raise RobotFileError(file, KEY, f"joint {joint!r} is {ahead:.4g} m ahead of the rear axle: no wheelbase")
    if abs(aside) > CENTRE_LINE_TOLERANCE:
        raise RobotFileError(file, KEY, f"joint {joint!r} sits {aside:.4g} m off the centre line; the bicycle model "
                             "steers on it")


def add_servo(spec: mujoco.MjSpec, joint: str, kp: float, rate_limit: float) -> list[str]:
    """formation-mj's steering servo in place of the file's actuators on the joint; the changes made."""
    changes = []
    for act in list(spec.actuators):
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target == joint:
            changes.append(f"removed the file's actuator {act.name or '(unnamed)'!r} on steering joint {joint!r} "
                           "(formation-mj's servo steers it)")
            spec.delete(act)
    servo = spec.add_actuator(name="steer", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    servo.set_to_position(kp=kp, dampratio=1.0, inheritrange=1.0)  # ctrlrange = the joint's range, in radians
    spec.add_sensor(name="steer_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                    objname=joint)
    numeric = spec.numeric("steer_rate_limit")
    if numeric is not None:
        spec.delete(numeric)
    spec.add_numeric(name="steer_rate_limit", data=[rate_limit], size=1)
    return changes


def check_steer_name(spec: mujoco.MjSpec, file: object, joint: str | None) -> None:
    """The plant takes an actuator named `steer` as the steering servo: the file's must be on the
    steering joint (then it is replaced) or be renamed."""
    act = spec.actuator("steer")
    if act is not None and (joint is None or act.target != joint):
        raise RobotFileError(file, "actuation", "an actuator is named 'steer', the name of formation-mj's steering "
                             "servo; rename it")


def _reverse(joint: mujoco.MjsJoint) -> None:
    joint.axis = [-float(c) for c in joint.axis]
    if joint.range[1] > joint.range[0]:
        joint.range = [-float(joint.range[1]), -float(joint.range[0])]
