"""The scenario keys of a file robot (docs/own-robots.md): `file`, `drive_class`, `wheels`,
`actuation`, `motor`, and optionally `chassis`, `origin`, `lookahead`, `heading_deg`, `skid_factor`.

The robot file is loaded and its mapping checked here, at parse time, so that a bad mapping is
the one-line scenario error of every other bad key (exit 2), before anything is composed.

A robot file and its mapping used by several robots is written once as a named definition,
`[robot_definitions.<name>]` holding the file keys, and each robot says `definition = "<name>"`
with its own name, pose, law and slot (`parse_definitions`, `robot_file_of`). The definition is
parsed and its file loaded once; its robots share the one `FileRobot`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from formation_mj.paths import check_name
from formation_mj.robots.file_robot import ACTUATIONS, DRIVE_CLASSES, FileRobot, RobotFileError, load_file_robot
from formation_mj.robots.overrides import MOTOR_KEYS
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_float, get_str, get_table, get_vector, join, require_table

FILE_KEYS = ["file", "drive_class", "wheels", "actuation", "motor", "chassis", "origin", "lookahead", "heading_deg",
             "skid_factor"]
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
    _check_actuation(get_str(r, "actuation", path, "dc_motor"), file, join(path, "actuation"))
    wheels = get_table(r, "wheels", path)
    wpath = join(path, "wheels")
    check_keys(wheels, ["left", "right"], wpath)
    sides = {side: _names(wheels, side, wpath) for side in ("left", "right")}
    motor = get_table(r, "motor", path, {})  # none: the file's own DC motors, if it has them (robots/file_robot.py)
    mpath = join(path, "motor")
    check_keys(motor, list(MOTOR_KEYS), mpath)
    missing = [k for k in MOTOR_KEYS if k not in motor]
    if missing and "motor" in r:
        raise ScenarioError(f"missing {', '.join(missing)}; expected a table of {', '.join(MOTOR_KEYS)}", mpath)
    robot = FileRobot(
        file=file, drive_class=drive_class, left=sides["left"], right=sides["right"],
        motor={k: get_float(motor, k, mpath, positive=True) for k in MOTOR_KEYS if k in motor},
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
    if actuation in ACTUATIONS:
        return
    if actuation == "model":
        why = ("a URDF has no actuators (MuJoCo's URDF import creates none)" if file.suffix.lower() == ".urdf"
               else "the file's own actuators are not commanded yet")
        raise ScenarioError(f"{file}: actuation 'model' is refused: {why}; expected 'dc_motor' with a motor table", path)
    raise ScenarioError(f"expected one of {', '.join(ACTUATIONS)}, got {actuation!r}", path)


def _names(table: Mapping[str, Any], side: str, path: str) -> tuple[str, ...]:
    value = table.get(side)
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise ScenarioError(f"expected a list of wheel joint names, got {value!r}", join(path, side))
    return tuple(value)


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
