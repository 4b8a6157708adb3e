"""What a robot type is, and the registries of robot types and their presets.

A robot type is data: its robot files (fidelity -> MJCF path), the override keys its presets may
set and how to apply them on the parsed file (`mujoco.MjSpec`), its floor pairs, its drive
class, and the capabilities other packages ask about (Campion kind, holonomic, steered, the
command kinds and widths its drive takes). Nothing outside robots/ compares type names.

A type registers with `register_robot_type`, called with the fields or used as a decorator on a
class whose attributes are the fields (robots/diffdrive.py); a user type parametrised by its own
robot file is the same call in a plugin. A preset is a small set of overrides on the robot file's
named elements; the file itself is the `default` preset; every other number is read back from
the compiled model (robots/read_params.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco

from formation_mj.kinds import KindCapabilities, is_holonomic, mobility_steerability
from formation_mj.registry import Registry
from formation_mj.robots.drive import Drive
from formation_mj.robots.overrides import COMMON_KEYS, MOTOR_KEYS, apply_common

# Body-level command kinds the base drive takes (robots/drive.py); "wheel_torque", one value per
# driven wheel, every drive takes.
BODY_COMMANDS = ("velocity", "acceleration", "wrench")


@dataclass(frozen=True)
class Preset:
    description: str
    overrides: Mapping[str, Any] = field(default_factory=dict)


def no_floor_pairs(model: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
    """A type whose wheels touch the floor through ordinary contacts: no `<pair>`."""
    return []


@dataclass(frozen=True)
class RobotType(KindCapabilities):
    """A registered robot type (build it with `register_robot_type`).

    Attributes:
        kind: Campion (m, s) class, e.g. "(2,0)" (kinds.py); holonomic and steered follow from it.
        files: fidelity level -> robot file.
        presets: the registry of its presets (`register_preset` adds to it).
        preset_keys: the override keys `apply` reads; a preset with any other key is rejected.
        apply: writes a preset's overrides on the parsed robot file.
        floor_pairs: the wheel geoms whose floor contact is an explicit `<pair>`.
        drive: the drive-layer class (robots/drive.py) that turns a law's command into torques.
        commands: body command kind -> widths its drive takes (`wheel_torque` is always taken).
    """

    name: str
    kind: str
    description: str
    files: Mapping[str, Path]
    presets: Registry[Preset]
    preset_keys: tuple[str, ...]
    apply: Callable[[mujoco.MjSpec, Mapping[str, Any]], None]
    floor_pairs: Callable[[mujoco.MjSpec], list[mujoco.MjsGeom]]
    drive: type[Drive]
    commands: Mapping[str, tuple[int, ...]]

    @property
    def fidelities(self) -> tuple[str, ...]:
        return tuple(self.files)

    def accepts(self, command: str, width: int, n_wheels: int) -> bool:
        """Whether its drive takes a `command` of `width` values (a robot with `n_wheels` driven wheels)."""
        if command == "wheel_torque":
            return width == n_wheels
        return width in self.commands.get(command, ())

    def declaration(self) -> tuple:
        """What makes two registrations the same type (a plugin imported twice registers it again)."""
        return (self.kind, self.description, tuple(self.files.items()), self.preset_keys,
                f"{self.drive.__module__}.{self.drive.__qualname__}", tuple(self.commands.items()))


ROBOT_TYPES: Registry[RobotType] = Registry("robot type", same=lambda a, b: a.declaration() == b.declaration())
_FIELDS = ("name", "kind", "description", "files", "presets", "preset_keys", "apply", "floor_pairs", "drive", "commands")


def register_robot_type(declaration: type | None = None, /, **fields: Any) -> RobotType:
    """Register a robot type, from keyword fields or as a decorator on a class declaring them.

    Fields: `name`, `kind` (kinds.py), `description`, `files` (fidelity -> robot file; a
    relative path is taken from the working directory), and optionally `presets` (name ->
    `Preset`; `default`, the file as it is, is added when missing), `preset_keys` (default
    `COMMON_KEYS`), `apply` (default `apply_common`), `floor_pairs` (default none), `drive`
    (default `Drive`), `commands` (default: the base drive's body commands, 3 wide as well on a
    holonomic robot). As a class decorator it returns the registered `RobotType`.

    Raises:
        ValueError: a bad field, a robot file that does not exist, or a name already taken by another type.
    """
    if declaration is not None:
        if fields:
            raise TypeError("register_robot_type takes a declaring class or keyword fields, not both")
        fields = {k: getattr(declaration, k) for k in _FIELDS if hasattr(declaration, k)}
    unknown = sorted(set(fields) - set(_FIELDS))
    if unknown:
        raise TypeError(f"register_robot_type: unknown field(s) {unknown}; expected {list(_FIELDS)}")
    rtype = _build(**fields)
    return ROBOT_TYPES.add(rtype.name, rtype)


def _build(name: str, kind: str, description: str, files: Mapping[str, str | Path],
           presets: Mapping[str, Preset] | None = None, preset_keys: Sequence[str] = COMMON_KEYS,
           apply: Callable[[mujoco.MjSpec, Mapping[str, Any]], None] = apply_common,
           floor_pairs: Callable[[mujoco.MjSpec], list[mujoco.MjsGeom]] = no_floor_pairs,
           drive: type[Drive] = Drive, commands: Mapping[str, Sequence[int]] | None = None) -> RobotType:
    mobility_steerability(kind)  # raises on an unknown kind
    if not files:
        raise ValueError(f"robot type {name!r}: expected at least one robot file (fidelity -> path)")
    paths = {str(f): Path(p).absolute() for f, p in files.items()}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise ValueError(f"robot type {name!r}: no robot file {', '.join(missing)}")
    if not (isinstance(drive, type) and issubclass(drive, Drive)):
        raise ValueError(f"robot type {name!r}: drive must be a subclass of robots.drive.Drive, got {drive!r}")
    if commands is None:
        body = (2, 3) if is_holonomic(kind) else (2,)
        commands = dict.fromkeys(BODY_COMMANDS, body)
    rtype = RobotType(name=name, kind=kind, description=str(description), files=paths,
                      presets=Registry("preset", same=lambda a, b: a == b), preset_keys=tuple(preset_keys), apply=apply,
                      floor_pairs=floor_pairs, drive=drive, commands={k: tuple(v) for k, v in commands.items()})
    given = dict(presets or {})
    given.setdefault("default", Preset("the robot file as it is"))
    for preset_name, preset in given.items():
        _add_preset(rtype, preset_name, preset.description, preset.overrides, trial=False)
    return rtype


def get_robot_type(name: str) -> RobotType:
    """The registered type; KeyError names the known ones."""
    return ROBOT_TYPES[name]


class _PresetKeys(Mapping[str, tuple[str, ...]]):
    """Robot type -> the override keys its presets may set (a live view of the registry)."""

    def __getitem__(self, name: str) -> tuple[str, ...]:
        return ROBOT_TYPES[name].preset_keys

    def __iter__(self) -> Iterator[str]:
        return iter(ROBOT_TYPES)

    def __len__(self) -> int:
        return len(ROBOT_TYPES)


PRESET_KEYS: Mapping[str, tuple[str, ...]] = _PresetKeys()


def register_preset(robot_type: str, name: str, description: str, overrides: Mapping[str, Any] | None = None) -> Preset:
    """Add a named preset to a robot type, so scenario files can say `preset = "<name>"`.

    Args:
        robot_type: a registered type (`diffdrive`, `omni`, `carlike`, or a plugin's).
        name: the preset's name (an identifier).
        description: one line for `formation-mj list`: what it models and where its numbers come from.
        overrides: element overrides on the robot file, keys of `PRESET_KEYS[robot_type]`: lengths
            [m] (`lookahead`, `chassis_radius`, `half_track`, `wheel_radius`, `caster_x`), `mass`
            [kg] of the bodies with an `<inertial>` (`set_mass`; wheels whose mass sits on their
            geoms add to it: 2 x 0.02 kg on the diffdrive), `chassis_inertia` [kg m^2] (3
            principal values), `motor` (a table of `MOTOR_KEYS`, motor side, see `set_motor`).
            Every other number is read back from the compiled model.

    Returns:
        The registered preset.

    Raises:
        ValueError: unknown robot type or key, a bad value, a name already taken (registering
            an identical preset again is a no-op), or overrides the robot file rejects.
    """
    if robot_type not in ROBOT_TYPES:
        raise ValueError(f"unknown robot type {robot_type!r}; known: {', '.join(ROBOT_TYPES)}")
    return _add_preset(ROBOT_TYPES[robot_type], name, description, overrides, trial=True)


def _add_preset(rtype: RobotType, name: str, description: str, overrides: Mapping[str, Any] | None,
                trial: bool) -> Preset:
    """Check and register a preset; `trial`: apply it to every robot file first (what the file rejects fails here)."""
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"preset name must be an identifier, got {name!r}")
    preset = Preset(str(description), _checked_overrides(rtype, name, dict(overrides or {})))
    existing = rtype.presets.get(name)
    if existing is not None:
        if existing == preset:
            return existing
        raise ValueError(f"{rtype.name} preset {name!r} is already registered ({existing.description})")
    if trial:
        for file in rtype.files.values():
            rtype.apply(mujoco.MjSpec.from_file(str(file)), preset.overrides)
    return rtype.presets.add(name, preset)


def _checked_overrides(rtype: RobotType, name: str, o: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(o) - set(rtype.preset_keys))
    if unknown:
        raise ValueError(f"{rtype.name} preset {name!r}: unknown override(s) {unknown}; expected {sorted(rtype.preset_keys)}")
    for key, value in o.items():
        if key == "motor":
            if not isinstance(value, Mapping) or set(value) != set(MOTOR_KEYS):
                raise ValueError(f"{rtype.name} preset {name!r}: motor must be a table of exactly {list(MOTOR_KEYS)}")
            o[key] = {k: _positive(v, f"motor.{k}", name) for k, v in value.items()}
        elif key == "chassis_inertia":
            if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
                raise ValueError(f"{rtype.name} preset {name!r}: chassis_inertia must be 3 principal inertias")
            o[key] = [_positive(v, key, name) for v in value]
        elif key == "caster_x":  # a position along the body x axis: either sign
            if not _number(value):
                raise ValueError(f"preset {name!r}: caster_x must be a finite number, got {value!r}")
            o[key] = float(value)
        else:
            o[key] = _positive(value, key, name)
    return o


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _positive(value: Any, key: str, preset: str) -> float:
    if not _number(value) or value <= 0:
        raise ValueError(f"preset {preset!r}: {key} must be a positive number, got {value!r}")
    return float(value)
