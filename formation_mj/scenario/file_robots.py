"""The scenario keys of a file robot (docs/own-robots.md): `file`, `drive_class`, `wheels`,
`actuation`, `motor` (with `actuation = "dc_motor"`), for a carlike robot `steering`, and optionally
`chassis`, `origin`, `lookahead`, `heading_deg`, `package_paths`.

The robot file is loaded and its mapping checked here, at parse time, so that a bad mapping is
the one-line scenario error of every other bad key (exit 2), before anything is composed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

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
from formation_mj.scenario.fields import check_keys, get_float, get_str, get_table, get_vector, join

FILE_KEYS = ["file", "drive_class", "wheels", "actuation", "motor", "chassis", "origin", "lookahead", "heading_deg",
             "package_paths", "steering"]
PACKAGE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")  # a ROS package name
STEERING_KEYS = ("joint", "joints", "kp", "rate_limit")
REFUSED_BESIDE_FILE = ("type", "preset", "fidelity")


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
    )
    try:
        load_file_robot(robot)
    except RobotFileError as exc:
        raise ScenarioError(f"{exc.file}: {exc.found}", join(path, exc.key)) from None
    return robot


def _check_actuation(actuation: str, file: Path, path: str) -> None:
    why = model_refusal(file) if actuation == "model" else None
    if why is not None:  # before the motor table it makes unwanted
        raise ScenarioError(f"{file}: {why}", path)
    if actuation not in ACTUATIONS:
        raise ScenarioError(f"expected one of {', '.join(ACTUATIONS)}, got {actuation!r}", path)


def _motor(r: Mapping[str, Any], path: str, actuation: str) -> dict[str, float]:
    """The DC-motor table of `actuation = "dc_motor"`; none beside `actuation = "model"` (the file's actuators drive)."""
    mpath = join(path, "motor")
    if actuation == "model":
        if "motor" in r:
            raise ScenarioError("actuation 'model' drives the wheels with the file's own actuators: drop 'motor' "
                                "(or give actuation 'dc_motor')", mpath)
        return {}
    motor = get_table(r, "motor", path)
    check_keys(motor, list(MOTOR_KEYS), mpath)
    missing = [k for k in MOTOR_KEYS if k not in motor]
    if missing:
        raise ScenarioError(f"missing {', '.join(missing)}; expected a table of {', '.join(MOTOR_KEYS)}", mpath)
    return {k: get_float(motor, k, mpath, positive=True) for k in MOTOR_KEYS}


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
