"""The scenario keys of a file robot (docs/own-robots.md): `file`, `drive_class`, `wheels`,
`actuation`, `motor` (with `actuation = "dc_motor"`; none: the file's own DC motors, if it has
them), for a carlike robot `steering`, and optionally `chassis`, `origin`, `lookahead`,
`heading_deg`, `package_paths`, `skid_factor`.

The robot file is loaded and its mapping checked here, at parse time, so that a bad mapping is
the one-line scenario error of every other bad key (exit 2), before anything is composed.

A robot file and its mapping used by several robots is written once as a named definition,
`[robot_definitions.<name>]` holding the file keys, and each robot says `definition = "<name>"`
with its own name, pose, law and slot (`parse_definitions`, `robot_file_of`). The definition is
parsed and its file loaded once; its robots share the one `FileRobot`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from formation_mj.paths import check_name
from formation_mj.robots.file_carlike import STEER_KP, STEER_RATE_LIMIT
from formation_mj.robots.file_robot import (
    ACTUATIONS,
    DRIVE_CLASSES,
    STEERING_CLASSES,
    WHEEL_KEYS,
    FileRobot,
    RobotFileError,
    load_file_robot,
    model_refusal,
)
from formation_mj.robots.overrides import MOTOR_KEYS
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_float, get_str, get_table, get_vector, join, require_table

FILE_KEYS = ["file", "drive_class", "wheels", "actuation", "motor", "chassis", "origin", "lookahead", "heading_deg",
             "package_paths", "steering", "skid_factor"]
PACKAGE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")  # a ROS package name
STEERING_KEYS = ("joint", "joints", "kp", "rate_limit")
REFUSED_BESIDE_FILE = ("type", "preset", "fidelity")
DEFINITIONS = "robot_definitions"  # the top-level table of named robot definitions
DEFINITION = "definition"  # the robot key naming one


def parse_file_robot(r: Mapping[str, Any], path: str, base: Path) -> FileRobot:
    """The `FileRobot` of a scenario robot with `file`; `base` is the scenario file's folder."""
    for key in REFUSED_BESIDE_FILE:
        if key in r:
            raise ScenarioError(f"a file robot takes no {key!r}: its file is the robot (drop {key!r} or 'file')",
                                join(path, key))
    file = (base / get_str(r, "file", path)).resolve()
    drive_class = get_str(r, "drive_class", path, choices=DRIVE_CLASSES)
    actuation = get_str(r, "actuation", path, "dc_motor")
    _check_actuation(actuation, file, join(path, "actuation"))
    wheels = _wheels(r, drive_class, path)
    robot = FileRobot(
        file=file, drive_class=drive_class, **wheels, **_steering(r, drive_class, path),
        motor=_motor(r, path, actuation), actuation=actuation, package_paths=_package_paths(r, path, base),
        chassis=get_str(r, "chassis", path, None),
        origin=get_vector(r, "origin", path, 2) if "origin" in r else None,
        lookahead=get_float(r, "lookahead", path, positive=True) if "lookahead" in r else None,
        heading=math.radians(get_float(r, "heading_deg", path)) if "heading_deg" in r else None,
        skid_factor=_skid_factor(r, path),
    )
    try:
        load_file_robot(robot)
    except RobotFileError as exc:
        raise ScenarioError(f"{exc.file}: {exc.found}", join(path, exc.key)) from None
    return robot


def _skid_factor(r: Mapping[str, Any], path: str) -> float | None:
    """The nominal plant's skid factor chi of a skid-steer robot, in (0, 1] (sim/nominal_skid.py)."""
    if "skid_factor" not in r:
        return None
    chi = get_float(r, "skid_factor", path, positive=True)
    if chi > 1.0:
        raise ScenarioError(f"expected a number in (0, 1] (the yaw rate over the no-slip rate), got {chi:g}",
                            join(path, "skid_factor"))
    return chi


def _check_actuation(actuation: str, file: Path, path: str) -> None:
    why = model_refusal(file) if actuation == "model" else None
    if why is not None:  # before the motor table it makes unwanted
        raise ScenarioError(f"{file}: {why}", path)
    if actuation not in ACTUATIONS:
        raise ScenarioError(f"expected one of {', '.join(ACTUATIONS)}, got {actuation!r}", path)


def _motor(r: Mapping[str, Any], path: str, actuation: str) -> dict[str, float]:
    """The DC-motor table of `actuation = "dc_motor"` (none: the file's own DC motors); none beside
    `actuation = "model"` (the file's actuators drive)."""
    mpath = join(path, "motor")
    if actuation == "model":
        if "motor" in r:
            raise ScenarioError("actuation 'model' drives the wheels with the file's own actuators: drop 'motor' "
                                "(or give actuation 'dc_motor')", mpath)
        return {}
    motor = get_table(r, "motor", path, {})  # none: the file's own DC motors, if it has them (robots/file_robot.py)
    check_keys(motor, list(MOTOR_KEYS), mpath)
    missing = [k for k in MOTOR_KEYS if k not in motor]
    if missing and "motor" in r:
        raise ScenarioError(f"missing {', '.join(missing)}; expected a table of {', '.join(MOTOR_KEYS)}", mpath)
    return {k: get_float(motor, k, mpath, positive=True) for k in MOTOR_KEYS if k in motor}


def _package_paths(r: Mapping[str, Any], path: str, base: Path) -> dict[str, Path]:
    """ROS package name -> its folder, relative to the scenario file (`base`), for `package://` meshes."""
    table = get_table(r, "package_paths", path, {})
    ppath = join(path, "package_paths")
    out = {}
    for name in table:
        where = join(ppath, name)
        if not PACKAGE_NAME.fullmatch(name):
            raise ScenarioError(f"expected a ROS package name (a letter, then letters, digits or _), got {name!r}", where)
        folder = (base / get_str(table, name, ppath)).resolve()
        if not folder.is_dir():
            raise ScenarioError(f"no folder {folder}", where)
        out[name] = folder
    return out


def _names(table: Mapping[str, Any], side: str, path: str) -> tuple[str, ...]:
    value = table.get(side)
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise ScenarioError(f"expected a list of wheel joint names, got {value!r}", join(path, side))
    return tuple(value)


def _wheels(r: Mapping[str, Any], drive_class: str, path: str) -> dict[str, Any]:
    """The `FileRobot` fields of the `wheels` table: sides (differential, carlike) or one list of
    joints with their drive directions optionally given (omni, robots/file_omni.py)."""
    wheels = get_table(r, "wheels", path)
    wpath = join(path, "wheels")
    check_keys(wheels, list(WHEEL_KEYS[drive_class]), wpath)
    if "joints" not in WHEEL_KEYS[drive_class]:  # by side
        return {side: _names(wheels, side, wpath) for side in ("left", "right")}
    joints = _names(wheels, "joints", wpath)
    if "directions_deg" not in wheels:
        return {"joints": joints}
    degrees = get_vector(wheels, "directions_deg", wpath, len(joints))
    return {"joints": joints, "directions": tuple(math.radians(d) for d in degrees)}


def _steering(r: Mapping[str, Any], drive_class: str, path: str) -> dict[str, Any]:
    """The `FileRobot` fields of a car's `steering` table (robots/file_carlike.py): the joint (or the
    left and right knuckles, `joints`), the servo's gain [N m/rad] and rate limit [rad/s], by
    default the shipped car's."""
    spath = join(path, "steering")
    if drive_class not in STEERING_CLASSES:
        if "steering" in r:
            raise ScenarioError(f"only a carlike robot steers; this one is {drive_class}", spath)
        return {}
    table = get_table(r, "steering", path, {})  # no joint: the robot file's loader says so, naming the file
    check_keys(table, list(STEERING_KEYS), spath)
    if "joint" in table and "joints" in table:
        raise ScenarioError("give the steering joint (joint) or the two knuckles (joints), not both", spath)
    joint = get_str(table, "joint", spath, None)
    joints = _names(table, "joints", spath) if "joints" in table else ((joint,) if joint else ())
    return {"steering": joints,
            "steer_kp": get_float(table, "kp", spath, STEER_KP, positive=True),
            "steer_rate_limit": get_float(table, "rate_limit", spath, STEER_RATE_LIMIT, positive=True)}


def parse_definitions(data: Mapping[str, Any], base: Path) -> dict[str, FileRobot]:
    """Each `[robot_definitions.<name>]` table (the file keys of a file robot) as its `FileRobot`,
    its file loaded and checked once; `base` is the scenario file's folder."""
    out = {}
    for name, table in get_table(data, DEFINITIONS, "", {}).items():
        path = join(DEFINITIONS, name)
        check_name(name, path)
        table = require_table(table, path)
        check_keys(table, FILE_KEYS, path)
        if "file" not in table:
            raise ScenarioError("missing required string: a robot definition names its robot file", join(path, "file"))
        out[name] = parse_file_robot(table, path, base)
    return out


def robot_file_of(r: Mapping[str, Any], path: str, base: Path, definitions: Mapping[str, FileRobot]) -> FileRobot | None:
    """The `FileRobot` of scenario robot `r`: its own file keys, the definition it names (shared,
    not loaded again), or None for a robot of a registered type."""
    if DEFINITION not in r:
        return parse_file_robot(r, path, base) if "file" in r else None
    name = get_str(r, DEFINITION, path)
    if name not in definitions:
        known = ", ".join(sorted(definitions)) or "none"
        raise ScenarioError(f"no robot definition {name!r}; defined: {known} ([{DEFINITIONS}.<name>])",
                            join(path, DEFINITION))
    for key in (*FILE_KEYS, *REFUSED_BESIDE_FILE):
        if key in r:  # one place for each number: the definition's robots differ only in what a robot is
            raise ScenarioError(f"the robot takes {key!r} from its definition {DEFINITIONS}.{name}: give it there "
                                f"(a robot of another file or mapping is another definition)", join(path, key))
    return definitions[name]
