"""Robots from a user's own MJCF or URDF file, brought under the robot-file contract on the parsed spec.

A file robot names its file, its drive class and its wheel joints (`FileRobot`); `load_file_robot`
parses the file with MuJoCo (`MjSpec.from_file` reads MJCF and URDF), checks the mapping, and edits
the spec into what the shipped robots give (assets/mjcf/*/README.md), so that everything downstream
(robots/read_params.py, the plant, the metrics) reads it as it reads a shipped robot:
- the chassis (the one top-level body, or the body named by `chassis`) is renamed `chassis`, its free
  joint removed, and placed so that the origin sits at the attach frame with the wheels on the floor;
- the file's world geoms (floors), lights and sensors are removed (the arena has its own);
- `origin` and `lookahead` sites are added: the origin at the midpoint of the driven wheels' axle
  (left-wheel centroid to right-wheel centroid), forward perpendicular to that axle, the look-ahead
  point on the forward axis at the footprint's front edge (`LOOKAHEAD_RULE`); each can be given;
  a file that has them on its chassis already (a shipped robot's file) keeps them (`_file_sites`);
- the drive class's own checks and joint orientations: `omni` (robots/file_omni.py: the origin at
  the wheels' centroid, forward the chassis x axis, drive directions read or given) and `carlike`
  (robots/file_carlike.py: the steering joint and formation-mj's steering servo on it);
- `actuation = "dc_motor"`: the file's actuators on the wheel joints are removed and formation-mj's
  voltage-driven DC motors (`motor_<joint>`, in `<general>` voltage form, robots/overrides.py
  `set_motor`) put on them; `actuation = "model"`: the file's own actuator on each wheel joint is
  kept, renamed `motor_<joint>`, and must be one the drive layer can command
  (robots/model_actuation.py); without a `motor` table, a file whose wheel actuators already are
  formation-mj's DC motors keeps them (`_file_motors`), so a shipped robot's file compiles as the
  shipped robot does;
- collision bits are set as in the shipped robots: chassis shell contype 2 / conaffinity 3 with
  friction (condim 3), wheels and floor supports (casters) conaffinity 1 only; each change is listed;
- mesh, texture and height-field files are resolved relative to the robot file, a URDF's
  `package://name/...` meshes through `package_paths`; one outside the robot file's folder and
  those folders is refused.
Everything else (mass, inertia, wheel radius, track, footprint) is read back from the compiled
model by robots/read_params.py, never typed here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from formation_mj.robots import file_carlike, file_omni
from formation_mj.robots.file_errors import RobotFileError
from formation_mj.robots.model_actuation import MARKER, classify
from formation_mj.robots.overrides import MOTOR_KEYS, set_motor

DRIVE_CLASSES = ("differential", "omni", "carlike")
# the keys of a file robot's `wheels` table by drive class, and the classes that steer (`steering`)
WHEEL_KEYS = {"differential": ("left", "right"), "omni": ("joints", "directions_deg"), "carlike": ("left", "right")}
STEERING_CLASSES = ("carlike",)
ACTUATIONS = ("dc_motor", "model")
SUFFIXES = (".xml", ".mjcf", ".urdf")
SHELL_CONTYPE, SHELL_CONAFFINITY = 2, 3  # the shipped chassis: touches other chassis, obstacles, walls
FLOOR_ONLY = (0, 1)  # wheels and casters: touch the floor (contype 1) only
GROUND_TOLERANCE = 1e-3  # a chassis geom reaching this close to the floor is a support (caster) [m]
LOOKAHEAD_RULE = "the footprint's front edge on the forward axis"


@dataclass(frozen=True)
class FileRobot:
    """A robot file and its mapping (the scenario keys of docs/own-robots.md).

    Attributes:
        file: the MJCF or URDF file (absolute).
        drive_class: "differential", "omni" or "carlike".
        left, right: the wheel joints driving each side (differential; carlike: the driven rear wheels).
        joints: the omni wheel joints (omni).
        directions: the omni wheels' drive directions in the chassis frame [rad]; None: read from their axles.
        steering: the steering joint, or the left and the right knuckle (carlike).
        steer_kp, steer_rate_limit: the steering servo's gain [N m/rad] and rate limit [rad/s] (carlike).
        motor: the DC-motor constants (`MOTOR_KEYS`, motor side).
        chassis: the chassis body; None: the file's one top-level body.
        origin: (x, y) of the origin in the chassis frame [m]; None: the driven axle's midpoint (omni: the
            centroid of the wheel centres).
        lookahead: distance of the look-ahead point ahead of the origin [m]; None: `LOOKAHEAD_RULE`.
        heading: forward direction in the chassis frame [rad]; None: perpendicular to the axle (omni: the
            chassis frame's x axis).
        actuation: "dc_motor" (formation-mj's motors, `motor`) or "model" (the file's own actuators).
        package_paths: ROS package name -> its folder (absolute), for a URDF's `package://` meshes.
        skid_factor: the nominal plant's skid factor chi of a skid-steer robot (sim/nominal_skid.py);
            None: its rule from the wheel positions.
    """

    file: Path
    drive_class: str
    left: tuple[str, ...] = ()
    right: tuple[str, ...] = ()
    motor: Mapping[str, float] = field(default_factory=dict)
    chassis: str | None = None
    origin: tuple[float, float] | None = None
    lookahead: float | None = None
    heading: float | None = None
    actuation: str = "dc_motor"
    package_paths: Mapping[str, Path] = field(default_factory=dict)
    joints: tuple[str, ...] = ()
    directions: tuple[float, ...] | None = None
    steering: tuple[str, ...] = ()
    steer_kp: float = file_carlike.STEER_KP
    steer_rate_limit: float = file_carlike.STEER_RATE_LIMIT
    skid_factor: float | None = None

    @property
    def type_name(self) -> str:
        """The registered generic robot type of its drive class (robots/file_types.py)."""
        return f"file_{self.drive_class}"

    @property
    def wheels(self) -> tuple[str, ...]:
        """The driven wheel joints, in motor order."""
        return (*self.left, *self.right, *self.joints)

    @property
    def wheel_groups(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """(mapping key under `wheels`, joints) of each group of driven wheels."""
        return (("joints", self.joints),) if self.drive_class == "omni" else (("left", self.left), ("right", self.right))


@dataclass(frozen=True)
class Loaded:
    """The spec under the contract, and the changes made to the file's collision settings."""

    spec: mujoco.MjSpec
    changes: tuple[str, ...]
    lookahead_rule: str
    origin: tuple[float, float]  # in the file's chassis frame [m]
    heading: float  # forward in the file's chassis frame [rad]


def load_file_robot(robot: FileRobot) -> Loaded:
    """The robot file as a spec under the robot-file contract (module docstring).

    Raises:
        RobotFileError: the file cannot be parsed or compiled, or the mapping does not fit it.
    """
    if robot.drive_class not in DRIVE_CLASSES:
        raise RobotFileError(robot.file, "drive_class", f"unknown drive class {robot.drive_class!r}; "
                             f"expected one of {', '.join(DRIVE_CLASSES)}")
    spec = _parse(robot.file)
    _resolve_assets(spec, robot)
    _compile(spec, robot.file, "file")
    chassis = _chassis(spec, robot)
    _strip_world(spec, chassis)
    _check_reserved(spec, robot)
    _check_class(spec, robot)
    wheel_bodies = _check_wheels(spec, robot)
    if robot.actuation not in ACTUATIONS:
        raise RobotFileError(robot.file, "actuation", f"unknown actuation {robot.actuation!r}; expected one of "
                             f"{', '.join(ACTUATIONS)}")
    model_actuation = robot.actuation == "model"
    kept = not model_actuation and _file_motors(spec, robot)
    changes: list[str] = []  # kept: the file's own DC motors stay as they are
    if model_actuation:
        changes = _keep_wheel_actuators(spec, robot)
    elif not kept:
        changes = _remove_wheel_actuators(spec, robot)
    geometry = _Geometry(_compile(spec, robot.file, "file"), robot)
    if model_actuation:
        _check_model_actuators(geometry.model, robot)
    changes += _orient(spec, robot, geometry)
    changes += _fix_collisions(spec, chassis, wheel_bodies, geometry)
    rule, origin, heading = _place(spec, chassis, robot, geometry)
    if not (model_actuation or kept):
        _add_motors(spec, robot)
    _add_sensors(spec, robot)
    if robot.drive_class in STEERING_CLASSES:
        changes += _add_steering(spec, robot, geometry)
    _compile(spec, robot.file, "file", " with formation-mj's sites, motors and sensors added")  # e.g. a site named 'origin'
    return Loaded(spec, tuple(changes), rule, origin, heading)


def _parse(path: Path) -> mujoco.MjSpec:
    if path.suffix.lower() not in SUFFIXES:
        raise RobotFileError(path, "file", f"expected an MJCF (.xml) or URDF (.urdf) file, got {path.suffix or 'no suffix'!r}")
    if not path.is_file():
        raise RobotFileError(path, "file", "no such file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo's parser raises ValueError with the file's line
        raise RobotFileError(path, "file", f"MuJoCo rejects it: {_first_line(exc)}") from None
    spec.compiler.fusestatic = False  # a URDF's root link is static until the free joint: keep it a body
    return spec


def _compile(spec: mujoco.MjSpec, path: Path, key: str, after: str = "") -> mujoco.MjModel:
    try:
        return spec.compile()
    except Exception as exc:
        raise RobotFileError(path, key, f"MuJoCo's compiler rejects it{after}: {_first_line(exc)}") from None


def _first_line(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _chassis(spec: mujoco.MjSpec, robot: FileRobot) -> mujoco.MjsBody:
    tops = list(spec.worldbody.bodies)
    if robot.chassis is not None:
        body = spec.body(robot.chassis)
        if body is None:
            raise RobotFileError(robot.file, "chassis", f"no body {robot.chassis!r}; top-level bodies: "
                                 f"{', '.join(b.name or '(unnamed)' for b in tops)}")
        if robot.chassis not in [b.name for b in tops]:
            raise RobotFileError(robot.file, "chassis", f"body {robot.chassis!r} is not a top-level body of the file")
    elif len(tops) != 1:
        raise RobotFileError(robot.file, "chassis", f"the file has {len(tops)} top-level bodies; name the chassis")
    else:
        body = tops[0]
    clash = spec.body("chassis")
    if clash is not None and clash.name != body.name:
        raise RobotFileError(robot.file, "chassis", "another body is named 'chassis'; name it as the chassis")
    if not np.allclose(body.quat, [1.0, 0.0, 0.0, 0.0]) or body.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
        raise RobotFileError(robot.file, "chassis", f"body {body.name!r} is rotated in the file; expected it upright")
    body.name = "chassis"
    for i, sub in enumerate(body.find_all(mujoco.mjtObj.mjOBJ_BODY)):
        if not sub.name:  # the collision pass finds each body's geoms in the model by its name
            if spec.body(f"body_{i}") is not None:
                raise RobotFileError(robot.file, "chassis", f"body name 'body_{i}' is taken; name the file's bodies")
            sub.name = f"body_{i}"
    for joint in list(body.joints):
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            spec.delete(joint)
    return body


def _strip_world(spec: mujoco.MjSpec, chassis: mujoco.MjsBody) -> None:
    """Floors, lights and other top-level bodies of the file are not the robot's; its sensors name
    elements the contract's own sensors replace. Its options are MuJoCo's defaults: the arena's rule, and
    MuJoCo warns of each option that differs when the robot is attached."""
    spec.option = mujoco.MjSpec().option
    for element in [*spec.worldbody.geoms, *spec.worldbody.lights, *spec.worldbody.sites, *spec.worldbody.cameras]:
        spec.delete(element)
    for body in list(spec.worldbody.bodies):
        if body.name != chassis.name:
            spec.delete(body)
    for sensor in list(spec.sensors):
        spec.delete(sensor)


RESERVED_SITES = ("origin", "lookahead")  # what `_place` adds
RESERVED_CAMERAS = ("chase",)  # scene/look.py's chase camera


def _check_reserved(spec: mujoco.MjSpec, robot: FileRobot) -> None:
    """The names formation-mj adds to the robot must be free in the file, or be the contract's own
    element: an `origin` or `lookahead` site on the chassis is the robot's (`_file_sites`)."""
    for name in RESERVED_SITES:
        site = spec.site(name)
        if site is not None and site.parent.name != "chassis":
            raise RobotFileError(robot.file, "file", f"a site is named {name!r}, a name formation-mj adds, on body "
                                 f"{site.parent.name!r}, not on the chassis; rename it or put it on the chassis")
    for name in RESERVED_CAMERAS:
        if spec.camera(name) is not None:
            raise RobotFileError(robot.file, "file", f"a camera is named {name!r}, a name formation-mj adds; rename it")


def _check_class(spec: mujoco.MjSpec, robot: FileRobot) -> None:
    """The mapping keys of the robot's drive class (robots/file_omni.py, robots/file_carlike.py)."""
    if robot.drive_class == "omni":
        file_omni.check_mapping(robot.joints, {"left": robot.left, "right": robot.right}, robot.file)
    elif robot.joints:
        raise RobotFileError(robot.file, "wheels.joints", f"a {robot.drive_class} robot names its wheels by side "
                             "(wheels.left, wheels.right)")
    if robot.drive_class in STEERING_CLASSES:
        for key, value in (("origin", robot.origin), ("heading_deg", robot.heading)):
            if value is not None:  # the bicycle model's reference point: the laws and the wheelbase assume it
                raise RobotFileError(robot.file, key, "a carlike robot's origin is its rear axle's midpoint, forward "
                                     "perpendicular to that axle (the bicycle model); drop the key")
        file_carlike.check_steering(spec, robot.file, robot.steering, robot.wheels)
    elif robot.steering:
        raise RobotFileError(robot.file, "steering", f"only a carlike robot steers; this one is {robot.drive_class}")
    if robot.directions is not None and robot.drive_class != "omni":
        raise RobotFileError(robot.file, "wheels.directions_deg", "only an omni robot's wheels take drive directions")
    if robot.skid_factor is not None and robot.drive_class != "differential":
        raise RobotFileError(robot.file, "skid_factor", "only a differential robot skid-steers; drop the key")
    file_carlike.check_steer_name(spec, robot.file, robot.steering if robot.drive_class in STEERING_CLASSES else ())


def _orient(spec: mujoco.MjSpec, robot: FileRobot, geometry: _Geometry) -> list[str]:
    """The drive class's checks on the compiled file, and the joint axes it reverses (the changes):
    omni wheels' drive directions, a car's rear wheels and steering joint."""
    model, data, rot = geometry.model, geometry.data, geometry.rot
    if robot.drive_class == "omni":
        read = file_omni.drive_directions(model, data, robot.joints, rot, robot.file)
        file_omni.check_span(np.array([geometry.centre[j][:2] for j in robot.joints]), read, robot.joints, robot.file)
        return file_omni.orient_wheels(spec, robot.joints, robot.directions, read, robot.file)
    if robot.drive_class in STEERING_CLASSES:
        changes = file_carlike.orient(spec, model, data, rot, robot.file, robot.steering, robot.wheels,
                                      _forward(geometry, robot))
        _steering_axle(geometry, robot)
        return changes
    return []


def _forward(geometry: _Geometry, robot: FileRobot) -> np.ndarray:
    heading = _frame(geometry, robot)[3]
    return np.array([math.cos(heading), math.sin(heading)])


def _steering_axle(geometry: _Geometry, robot: FileRobot) -> tuple[np.ndarray, float, float]:
    """The steering axes' midpoint (chassis frame), the wheelbase and the knuckle track (robots/file_carlike.py)."""
    model, data = geometry.model, geometry.data
    anchors = [geometry.local(data.xanchor[model.joint(j).id]) for j in robot.steering]
    ox, oy = _frame(geometry, robot)[:2]
    wheelbase, track = file_carlike.axle_geometry(anchors, (ox, oy), _forward(geometry, robot), robot.file,
                                                  robot.steering)
    return np.mean(anchors, axis=0), wheelbase, track


def _add_steering(spec: mujoco.MjSpec, robot: FileRobot, geometry: _Geometry) -> list[str]:
    """formation-mj's steering servo: on the one steering joint, or on a virtual one the two knuckles follow."""
    knuckles = None
    if len(robot.steering) == 2:
        limit = min(file_carlike.joint_range(geometry.model, robot.file, j) for j in robot.steering)
        knuckles = (*_steering_axle(geometry, robot), limit)
    return file_carlike.add_servo(spec, robot.steering, robot.steer_kp, robot.steer_rate_limit, knuckles)


def _check_wheels(spec: mujoco.MjSpec, robot: FileRobot) -> dict[str, mujoco.MjsBody]:
    """Wheel joint -> its body; each joint must exist, be a hinge under the chassis, be named once and
    carry a collision geom (on its body or, for rollers, below it)."""
    key = "wheels"
    if robot.drive_class != "omni" and (not robot.left or not robot.right):
        raise RobotFileError(robot.file, key, "expected at least one wheel joint on each side (left, right)")
    seen: dict[str, str] = {}
    bodies = {}
    for side, names in robot.wheel_groups:
        for name in names:
            where = f"{key}.{side}"
            if name in seen:
                raise RobotFileError(robot.file, where, f"joint {name!r} is given twice ({seen[name]} and {side})")
            seen[name] = side
            joint = spec.joint(name)
            if joint is None:
                hinges = [j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE and j.name]
                raise RobotFileError(robot.file, where, f"no joint {name!r}; hinge joints in the file: "
                                     f"{', '.join(hinges) or 'none'}")
            if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
                raise RobotFileError(robot.file, where, f"joint {name!r} is a {_joint_kind(joint)} joint, expected a hinge")
            body = joint.parent
            if not any(_collides(g) for b in (body, *body.find_all(mujoco.mjtObj.mjOBJ_BODY)) for g in b.geoms):
                raise RobotFileError(robot.file, where, f"joint {name!r} moves body {body.name!r}, which has no "
                                     "collision geom (a wheel needs one to roll on)")
            bodies[name] = body
            _name_wheel_geom(spec, body)
    return bodies


def _name_wheel_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody) -> None:
    """The contract names a wheel's round geom as its body (read_params takes its radius from it);
    a wheel of another shape keeps its name and is measured by how far it reaches below the hub."""
    if spec.geom(body.name) is not None:
        return
    for geom in body.geoms:
        if _collides(geom) and geom.type in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_SPHERE):
            geom.name = body.name
            return


def _joint_kind(joint: mujoco.MjsJoint) -> str:
    return str(joint.type).rsplit("_", 1)[-1].lower()


def _collides(geom: mujoco.MjsGeom) -> bool:
    return bool(geom.contype or geom.conaffinity)


def _resolve_assets(spec: mujoco.MjSpec, robot: FileRobot) -> None:
    """Mesh, texture and height-field files as absolute paths inside the robot file's folder or a
    `package_paths` folder: the scene compiles from elsewhere. MuJoCo keeps only a URDF mesh's file
    name (its path, `package://` included, is stripped), so a URDF's `package://` references are
    read from the URDF itself (`_urdf_meshes`) and resolved here; every other file is looked up as
    MuJoCo looks it up: its (stripped) name beside the file, or in its meshdir."""
    path = robot.file
    folder = path.parent.resolve()
    roots = [folder, *(Path(p).resolve() for p in robot.package_paths.values())]
    urdf = _urdf_meshes(path) if path.suffix.lower() == ".urdf" else {}
    for kind, elements, subdir in (("mesh", spec.meshes, spec.meshdir), ("texture", spec.textures, spec.texturedir),
                                   ("hfield", spec.hfields, spec.meshdir)):
        for element in elements:
            if not element.file:
                continue
            ref = _urdf_reference(urdf, element.file, robot) if kind == "mesh" else element.file
            beside = (folder / (subdir or "") / element.file).resolve()  # where MuJoCo itself looks
            target = _package_target(ref, robot, beside) if ref.startswith(PACKAGE) else beside
            ref = ref if ref.startswith(PACKAGE) else element.file
            if not any(target.is_relative_to(root) for root in roots):
                where = "the robot file's folder" + (" and the package_paths folders" if robot.package_paths else "")
                raise RobotFileError(path, kind, f"{ref!r} lies outside {where} ({', '.join(map(str, roots))})")
            if not target.is_file():
                raise RobotFileError(path, kind, f"no file {target}")
            element.file = str(target)
    spec.meshdir = spec.texturedir = ""


PACKAGE = "package://"


def _urdf_meshes(path: Path) -> dict[str, set[str]]:
    """A URDF's mesh references (`<mesh filename=...>`) by the file name MuJoCo keeps of them."""
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as exc:
        raise RobotFileError(path, "file", f"not readable as XML: {_first_line(exc)}") from None
    out: dict[str, set[str]] = {}
    for mesh in root.iter("mesh"):
        ref = mesh.get("filename")
        if ref:
            out.setdefault(ref.replace("\\", "/").rsplit("/", 1)[-1], set()).add(ref)
    return out


def _urdf_reference(urdf: Mapping[str, set[str]], file: str, robot: FileRobot) -> str:
    """The URDF's own reference of a mesh whose path MuJoCo stripped to `file`."""
    refs = urdf.get(file.replace("\\", "/").rsplit("/", 1)[-1], set())
    if len(refs) > 1:
        raise RobotFileError(robot.file, "mesh", f"meshes {', '.join(sorted(refs))} share the file name {file!r}, "
                             "which MuJoCo's URDF import keeps alone; rename one")
    return next(iter(refs)) if refs else file


def _package_target(ref: str, robot: FileRobot, beside: Path) -> Path:
    """The file a `package://name/rest` reference names through `package_paths`; a package not
    given there, the file MuJoCo finds by the stripped name (`beside`), when there is one."""
    name, _, rest = ref.removeprefix(PACKAGE).partition("/")
    if name not in robot.package_paths:
        if beside.is_file():
            return beside
        known = ", ".join(sorted(robot.package_paths)) or "none given"
        raise RobotFileError(robot.file, "package_paths", f"mesh {ref!r} names package {name!r}, which is not in "
                             f"package_paths ({known})")
    return (Path(robot.package_paths[name]) / rest).resolve()


def model_refusal(file: Path) -> str | None:
    """Why `actuation = "model"` is refused for this file whatever it holds; None when it is not."""
    if file.suffix.lower() == ".urdf":
        return ("actuation 'model' is refused: a URDF has no actuators (MuJoCo's URDF import creates none); "
                "expected 'dc_motor' with a motor table")
    return None


def _keep_wheel_actuators(spec: mujoco.MjSpec, robot: FileRobot) -> list[str]:
    """`actuation = "model"`: each wheel joint's one actuator of the file, renamed `motor_<joint>` (the
    contract's wheel motors), and the marker numeric that tells robots/read_params.py to read them as they are."""
    why = model_refusal(robot.file)
    if why is not None:
        raise RobotFileError(robot.file, "actuation", why)
    changes = []
    on: dict[str, list[mujoco.MjsActuator]] = {j: [] for j in robot.wheels}
    for act in spec.actuators:
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in on:
            on[act.target].append(act)
        elif act.name.startswith("motor"):
            raise RobotFileError(robot.file, "actuation", f"actuator {act.name!r} is on no wheel joint but its name "
                                 "starts with 'motor', the prefix of the wheel motors; rename it")
    for joint, acts in on.items():
        if len(acts) != 1:
            raise RobotFileError(robot.file, "actuation", f"wheel joint {joint!r} has {len(acts)} actuators in the file; "
                                 "actuation 'model' commands exactly one per wheel (or give actuation 'dc_motor')")
        act = acts[0]
        changes.append(f"kept the file's actuator {act.name or '(unnamed)'!r} on wheel joint {joint!r} as "
                       f"'motor_{joint}' (actuation model)")
        act.name = f"motor_{joint}"
    if any(n.name == MARKER for n in spec.numerics):
        raise RobotFileError(robot.file, "file", f"a numeric is named {MARKER!r}, a name formation-mj adds; rename it")
    spec.add_numeric(name=MARKER, data=[1.0], size=1)
    return changes


def _check_model_actuators(model: mujoco.MjModel, robot: FileRobot) -> None:
    """Every kept wheel actuator is one the drive layer commands, all of one kind (robots/model_actuation.py)."""
    kinds = {}
    for joint in robot.wheels:
        kind, words = classify(model, model.actuator(f"motor_{joint}").id)
        if not kind:
            raise RobotFileError(robot.file, "actuation", f"the actuator on wheel joint {joint!r} cannot be commanded: "
                                 f"{words}; expected torque actuators or velocity servos, or actuation 'dc_motor'")
        kinds[joint] = kind
    if len(set(kinds.values())) > 1:
        raise RobotFileError(robot.file, "actuation", "the wheel actuators are of different kinds ("
                             + ", ".join(f"{j}: {k}" for j, k in kinds.items()) + "); expected one kind on every wheel")


def _remove_wheel_actuators(spec: mujoco.MjSpec, robot: FileRobot) -> list[str]:
    changes = []
    for act in list(spec.actuators):
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in robot.wheels:
            changes.append(f"removed the file's actuator {act.name or '(unnamed)'!r} on wheel joint {act.target!r} "
                           "(dc_motor drives it)")
            spec.delete(act)
        elif act.name.startswith("motor"):
            raise RobotFileError(robot.file, "actuation", f"actuator {act.name!r} is on no wheel joint but its name "
                                 "starts with 'motor', the prefix of formation-mj's wheel motors; rename it")
    return changes


class _Geometry:
    """The file's geometry at qpos0, in the chassis frame: wheel centres, ground height, geom bottoms."""

    def __init__(self, model: mujoco.MjModel, robot: FileRobot):
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        chassis = model.body("chassis").id
        self.rot, self.pos = data.xmat[chassis].reshape(3, 3), data.xpos[chassis].copy()
        self.model, self.data = model, data
        self.centre = {j: self.local(data.xanchor[model.joint(j).id]) for j in robot.wheels}
        # the sides' centroids (none for an omni robot)
        self.left = np.mean([self.centre[j] for j in robot.left], axis=0) if robot.left else None
        self.right = np.mean([self.centre[j] for j in robot.right], axis=0) if robot.right else None
        self.wheel_bodies = _below(model, {int(model.jnt_bodyid[model.joint(j).id]) for j in robot.wheels})
        self.wheel_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in self.wheel_bodies
                            and _collides_m(model, g)]
        self.ground = min(self.bottom(g) for g in self.wheel_geoms)

    def local(self, p: np.ndarray) -> np.ndarray:
        """A world point in the file's chassis frame."""
        return self.rot.T @ (np.asarray(p) - self.pos)

    def bottom(self, g: int) -> float:
        """Lowest z of geom g in the chassis frame: of the geom itself for a sphere or an ellipsoid (a
        turned roller's bounding box reaches lower than the roller), else of its bounding box."""
        rot = self.rot.T @ self.data.geom_xmat[g].reshape(3, 3)
        if self.model.geom_type[g] in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
            size = self.model.geom_size[g]
            semi = np.full(3, size[0]) if self.model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else size
            return float(self.local(self.data.geom_xpos[g])[2] - np.linalg.norm(rot[2] * semi))
        centre, half = self.model.geom_aabb[g, :3], self.model.geom_aabb[g, 3:]
        z_row = rot[2]
        return float(self.local(self.data.geom_xpos[g])[2] + z_row @ centre - np.abs(z_row) @ half)

    def chassis_geom_ids(self) -> list[int]:
        chassis = self.model.body("chassis").id
        start, count = int(self.model.body_geomadr[chassis]), int(self.model.body_geomnum[chassis])
        return list(range(start, start + count)) if start >= 0 else []


def _collides_m(model: mujoco.MjModel, g: int) -> bool:
    return bool(model.geom_contype[g] or model.geom_conaffinity[g])


def _below(model: mujoco.MjModel, roots: set[int]) -> set[int]:
    """The bodies `roots` and every body below them (a wheel's rollers)."""
    out = set(roots)
    for b in range(model.nbody):  # parents come before their children
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def _fix_collisions(spec: mujoco.MjSpec, chassis: mujoco.MjsBody, wheel_bodies: Mapping[str, mujoco.MjsBody],
                    geometry: _Geometry) -> list[str]:
    """Collision bits as the shipped robots have them (module docstring); the list of changes made.

    A colliding geom is a wheel's (on a wheel body or below it: rollers), a floor support's (reaching the floor: a caster,
    frictionless like the shipped caster when it is welded to the chassis), or the chassis shell's
    (on the chassis or a body welded to it); geoms on other jointed bodies are left as they are."""
    changes: list[str] = []
    wheels = {b.name for b in wheel_bodies.values()} | {geometry.model.body(b).name for b in geometry.wheel_bodies}
    for body in [chassis, *chassis.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        start = int(geometry.model.body(body.name).geomadr[0])
        welded = body.name != chassis.name and not list(body.joints)
        for offset, geom in enumerate(body.geoms):
            if not _collides(geom):
                continue
            if body.name in wheels:
                _set_bits(geom, FLOOR_ONLY, "wheel", changes)
                _set_condim(geom, 3, "wheel", "a frictionless wheel cannot drive", changes)
            elif geometry.bottom(start + offset) <= geometry.ground + GROUND_TOLERANCE:
                _set_bits(geom, FLOOR_ONLY, "floor support (caster)", changes)
                if welded or body.name == chassis.name:
                    _set_condim(geom, 1, "caster", "a caster fixed to the chassis slides on the floor", changes)
                    geom.priority, geom.friction = 1, [0.0, 0.0, 0.0]  # its condim 1 wins over the floor's 3
            elif welded or body.name == chassis.name:
                _set_bits(geom, (SHELL_CONTYPE, SHELL_CONAFFINITY), "chassis shell", changes)
                _set_condim(geom, 3, "chassis", "a frictionless shell slides through other robots' contacts", changes)
    return changes


def _set_condim(geom: mujoco.MjsGeom, condim: int, role: str, why: str, changes: list[str]) -> None:
    if int(geom.condim) != condim and (condim == 1 or int(geom.condim) == 1):
        changes.append(f"{role} geom {_label(geom)}: condim {int(geom.condim)} -> {condim} ({why})")
        geom.condim = condim


def _label(geom: mujoco.MjsGeom) -> str:
    return repr(geom.name) if geom.name else f"(unnamed, in body {geom.parent.name!r})"


def _set_bits(geom: mujoco.MjsGeom, bits: tuple[int, int], role: str, changes: list[str]) -> None:
    before = (int(geom.contype), int(geom.conaffinity))
    if before != bits:
        geom.contype, geom.conaffinity = bits
        changes.append(f"{role} geom {_label(geom)}: contype/conaffinity {before[0]}/{before[1]} -> {bits[0]}/{bits[1]}")


def _place(spec: mujoco.MjSpec, chassis: mujoco.MjsBody, robot: FileRobot,
           geometry: _Geometry) -> tuple[str, tuple[float, float], float]:
    """Add the origin and look-ahead sites the file lacks; place the chassis so that the origin is
    the attach frame (the start pose) with the wheels on the floor. Returns how the look-ahead
    distance was chosen, the origin and the heading in the file's chassis frame."""
    own, ahead = _file_sites(robot, geometry)
    frame = _frame(geometry, robot)
    if own is not None and robot.drive_class in STEERING_CLASSES and not (
            math.hypot(own[0] - frame[0], own[1] - frame[1]) < 1e-6 and abs(math.remainder(own[3] - frame[3], math.tau)) < 1e-6):
        raise RobotFileError(robot.file, "file", "site 'origin' is not at the rear axle's midpoint facing forward, where a "
                             "carlike robot's origin is (the bicycle model); move or rename the site")
    ox, oy, z, heading = own if own is not None else frame
    c, s = math.cos(heading), math.sin(heading)
    if ahead is not None:
        d, rule = ahead, "the file's site 'lookahead'"
    elif robot.lookahead is not None:
        d, rule = robot.lookahead, "given"
    else:
        d, rule = _front_edge(geometry, (ox, oy), (c, s), robot), LOOKAHEAD_RULE
    quat = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
    if own is None:
        chassis.add_site(name="origin", pos=[ox, oy, z], quat=quat, size=[0.004, 0, 0], group=5)
    if ahead is None:
        chassis.add_site(name="lookahead", pos=[ox + d * c, oy + d * s, z], quat=quat, size=[0.004, 0, 0], group=5)
    _stand(chassis, (ox, oy), heading, geometry.ground)
    return rule, (float(ox), float(oy)), heading


def _frame(geometry: _Geometry, robot: FileRobot) -> tuple[float, float, float, float]:
    """The origin (x, y, z) and the heading in the file's chassis frame: the given ones, or the
    driven axle's midpoint with forward perpendicular to the axle (omni: the centroid of the wheel
    centres, forward along the chassis frame's x axis), at the wheels' height."""
    if robot.drive_class == "omni":
        mid, default = file_omni.centre(np.array([geometry.centre[j] for j in robot.joints])), 0.0
    else:
        assert geometry.left is not None and geometry.right is not None  # a side-driven class names both sides
        axle = geometry.left - geometry.right
        if np.hypot(axle[0], axle[1]) < 1e-9:
            raise RobotFileError(robot.file, "wheels", "the left and right wheels sit at the same place: no track")
        mid, default = (geometry.left + geometry.right) / 2.0, math.atan2(-axle[0], axle[1]) + 0.0  # no -0
    ox, oy = robot.origin if robot.origin is not None else (float(mid[0]), float(mid[1]))
    heading = robot.heading if robot.heading is not None else default
    return ox, oy, float(mid[2]), heading


SITE_TOLERANCE = 1e-9  # [m, rad] a file's look-ahead site this close to the origin's forward axis is on it


def _file_sites(robot: FileRobot, geometry: _Geometry) -> tuple[tuple[float, float, float, float] | None, float | None]:
    """The contract's sites the file has on its chassis already: the origin (x, y, z, heading) in the
    chassis frame and the look-ahead distance; None where the file has none. A key that would set
    what a site gives is refused, as is a tilted origin or a look-ahead site off its forward axis."""
    model = geometry.model
    ids = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name) for name in RESERVED_SITES}
    if ids["origin"] < 0:
        if ids["lookahead"] >= 0:
            raise RobotFileError(robot.file, "file", "a site is named 'lookahead' but none 'origin' (the look-ahead "
                                 "point lies ahead of the origin); add an 'origin' site or rename 'lookahead'")
        return None, None
    for key, value in (("origin", robot.origin), ("heading_deg", robot.heading)):
        if value is not None:
            raise RobotFileError(robot.file, key, "the file's site 'origin' gives the origin and heading; drop the key "
                                 "or rename the site")
    q = model.site_quat[ids["origin"]]
    if max(abs(q[1]), abs(q[2])) > SITE_TOLERANCE:
        raise RobotFileError(robot.file, "file", "site 'origin' is tilted: expected it turned about the vertical only")
    heading = math.remainder(2.0 * math.atan2(float(q[3]), float(q[0])), math.tau) + 0.0
    x, y, z = (float(v) for v in model.site_pos[ids["origin"]])
    if ids["lookahead"] < 0:
        return (x, y, z, heading), None
    if robot.lookahead is not None:
        raise RobotFileError(robot.file, "lookahead", "the file's site 'lookahead' gives it; drop the key or rename the site")
    dx, dy, dz = model.site_pos[ids["lookahead"]] - model.site_pos[ids["origin"]]
    ahead = math.cos(heading) * dx + math.sin(heading) * dy
    side = -math.sin(heading) * dx + math.cos(heading) * dy
    if ahead <= 0.0 or max(abs(side), abs(dz)) > SITE_TOLERANCE:
        raise RobotFileError(robot.file, "file", f"site 'lookahead' is not ahead of site 'origin' on its forward axis "
                             f"({ahead:.4g} m ahead, {side:.4g} m to the left, {dz:.4g} m up)")
    return (x, y, z, heading), float(ahead)


def _stand(chassis: mujoco.MjsBody, origin: tuple[float, float], heading: float, ground: float) -> None:
    """The chassis in the attach frame: the inverse of the origin's planar pose, lifted so that the
    wheels touch the floor. A file that stands so already keeps its own numbers, not the bounding-box
    pass's rounding of them (a shipped robot through `file =` compiles to the shipped model)."""
    c, s = math.cos(heading), math.sin(heading)
    ox, oy = origin
    pos = [-(c * ox + s * oy) + 0.0, -(-s * ox + c * oy) + 0.0, -ground]  # + 0.0: no -0 in the model
    quat = [math.cos(-heading / 2), 0.0, 0.0, math.sin(-heading / 2) + 0.0]
    if not np.allclose(chassis.pos, pos, rtol=0.0, atol=1e-12):
        chassis.pos = pos
    if not np.allclose(chassis.quat, quat, rtol=0.0, atol=1e-12):
        chassis.quat = quat


def _front_edge(geometry: _Geometry, origin: tuple[float, float], forward: tuple[float, float],
                robot: FileRobot) -> float:
    """How far the chassis shell reaches ahead of the origin (its geoms' bounding boxes)."""
    model, data = geometry.model, geometry.data
    reach = 0.0
    for g in geometry.chassis_geom_ids():
        if not (_collides_m(model, g) and geometry.bottom(g) > geometry.ground + GROUND_TOLERANCE):
            continue
        rot = geometry.rot.T @ data.geom_xmat[g].reshape(3, 3)
        centre = geometry.local(data.geom_xpos[g]) + rot @ model.geom_aabb[g, :3]
        direction = np.array([forward[0], forward[1], 0.0])
        ahead = float(direction @ centre[:3]) - (forward[0] * origin[0] + forward[1] * origin[1])
        reach = max(reach, ahead + float(np.abs(rot.T @ direction) @ model.geom_aabb[g, 3:]))
    if reach <= 0.0:
        raise RobotFileError(robot.file, "lookahead", "the chassis has no collision geom ahead of the origin; give it")
    return reach


def _file_motors(spec: mujoco.MjSpec, robot: FileRobot) -> bool:
    """Whether the file's own wheel motors are kept: no `motor` table is given, and every wheel joint
    carries one actuator, named `motor*`, in formation-mj's `<general>` voltage form (fixed gain
    K/R, affine bias -K^2/R on the joint velocity, limited control and force), as the shipped
    robots' files have them; the robot's motor constants are then read from them."""
    if robot.motor:
        return False
    on: dict[str, list[mujoco.MjsActuator]] = {}
    for act in spec.actuators:
        if act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in robot.wheels:
            on.setdefault(act.target, []).append(act)
        elif act.name.startswith("motor"):
            return False  # `_remove_wheel_actuators` refuses it with the reason
    return all(len(on.get(j, [])) == 1 and _dc_motor(spec, on[j][0]) for j in robot.wheels)


def _dc_motor(spec: mujoco.MjSpec, act: mujoco.MjsActuator) -> bool:
    """The `<general>` voltage form of robots/overrides.py `set_motor`."""
    def limited(flag: mujoco.mjtLimited, low: float, high: float) -> bool:
        auto = flag == mujoco.mjtLimited.mjLIMITED_AUTO and spec.compiler.autolimits
        return (flag == mujoco.mjtLimited.mjLIMITED_TRUE or auto) and low < high

    return (act.name.startswith("motor") and act.gaintype == mujoco.mjtGain.mjGAIN_FIXED and act.gainprm[0] > 0
            and act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and act.biasprm[0] == 0 and act.biasprm[1] == 0
            and act.biasprm[2] < 0 and act.gear[0] > 0 and limited(act.ctrllimited, *act.ctrlrange)
            and limited(act.forcelimited, *act.forcerange))


def _add_motors(spec: mujoco.MjSpec, robot: FileRobot) -> None:
    """formation-mj's wheel motors (left wheels first, in the mapping's order)."""
    missing = sorted(set(MOTOR_KEYS) - set(robot.motor))
    if missing:
        why = "" if robot.motor else " (the file's wheel actuators are not formation-mj's DC motors to keep)"
        raise RobotFileError(robot.file, "motor", f"missing {', '.join(missing)}{why}; expected a table of "
                             f"{', '.join(MOTOR_KEYS)}")
    for joint in robot.wheels:
        spec.add_actuator(name=f"motor_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE, forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    set_motor(spec, robot.motor)


def _add_sensors(spec: mujoco.MjSpec, robot: FileRobot) -> None:
    """The contract's sensors: the origin's pose and velocities, each wheel joint's rate."""
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name="pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=site, objname="origin")
    spec.add_sensor(name="quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=site, objname="origin")
    spec.add_sensor(name="vel", type=mujoco.mjtSensor.mjSENS_VELOCIMETER, objtype=site, objname="origin")
    spec.add_sensor(name="gyro", type=mujoco.mjtSensor.mjSENS_GYRO, objtype=site, objname="origin")
    for joint in robot.wheels:
        spec.add_sensor(name=f"{joint}_vel", type=mujoco.mjtSensor.mjSENS_JOINTVEL, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                        objname=joint)
