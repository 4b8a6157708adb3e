"""The generic robot types of file robots, one per drive class (robots/file_robot.py).

A file robot's scenario entry gives its own file and mapping, so its type has no robot file and
no presets of its own: `files` is empty (no fidelity to choose) and `default` is its only preset.
The capabilities are those of the built-in type of the same drive class: a differential robot,
with a caster or with four wheels skid-steering, is a unicycle (2,0) driven by the base `Drive`,
whose minimum-norm allocation spreads the body wrench over every wheel of a side; an omni robot
has the shipped omni's kind, drive and command kinds (robots/omni.py), a car-like robot the shipped
car's (robots/carlike.py: `CarlikeDrive`, with `drive_steer`). Their floor contacts are the
file's own (rollers, tyres): no floor `<pair>`s.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import cast

from formation_mj.kinds import UNICYCLE
from formation_mj.registry import Registry
from formation_mj.robots.carlike import Carlike
from formation_mj.robots.drive import Drive
from formation_mj.robots.omni import Omni
from formation_mj.robots.robot_type import BODY_COMMANDS, ROBOT_TYPES, Preset, RobotType, no_floor_pairs

# the registered types (`register_robot_type` binds each class name to its RobotType)
OMNI_TYPE, CARLIKE_TYPE = cast(RobotType, Omni), cast(RobotType, Carlike)


def _no_overrides(model: object, overrides: object) -> None:
    """A file robot takes no preset overrides: its mapping and its file say everything."""


def _file_type(drive_class: str, kind: str, description: str, drive: type[Drive] = Drive,
               commands: Mapping[str, tuple[int, ...]] | None = None) -> RobotType:
    presets: Registry[Preset] = Registry("preset", same=lambda a, b: a == b)
    presets.add("default", Preset("the robot file as it is"))
    return RobotType(name=f"file_{drive_class}", kind=kind, description=description, files={}, presets=presets,
                     preset_keys=(), apply=_no_overrides, floor_pairs=no_floor_pairs, drive=drive,
                     commands=dict(commands) if commands is not None else dict.fromkeys(BODY_COMMANDS, (2,)))


FILE_DIFFERENTIAL = ROBOT_TYPES.add("file_differential", _file_type(
    "differential", UNICYCLE, "a robot from its own MJCF or URDF file, differential drive (with casters or"
    " skid-steer); `file =` in a scenario (docs/own-robots.md)"))
FILE_OMNI = ROBOT_TYPES.add("file_omni", _file_type(
    "omni", OMNI_TYPE.kind, "a robot from its own MJCF or URDF file, omni wheels (three or more, each driving along "
    "one direction); `file =` in a scenario (docs/own-robots.md)", OMNI_TYPE.drive, OMNI_TYPE.commands))
FILE_CARLIKE = ROBOT_TYPES.add("file_carlike", _file_type(
    "carlike", CARLIKE_TYPE.kind, "a robot from its own MJCF or URDF file, car-like (driven rear wheels, one steering "
    "joint); `file =` in a scenario (docs/own-robots.md)", CARLIKE_TYPE.drive, CARLIKE_TYPE.commands))
