"""The robot types: the registry (robots/robot_type.py) with the built-in types registered.

Import robot types from here: importing this module registers `diffdrive`, `omni` and
`carlike` (one module each in robots/), in that order. Plugins add theirs with
`register_robot_type` and `register_preset`.
"""

from __future__ import annotations

import importlib

from formation_mj.kinds import KIND_NAMES, kind_name
from formation_mj.robots.overrides import COMMON_KEYS, MOTOR_KEYS, apply_common, set_inertia, set_mass, set_motor
from formation_mj.robots.robot_type import (
    PRESET_KEYS,
    ROBOT_TYPES,
    Preset,
    RobotType,
    get_robot_type,
    no_floor_pairs,
    register_preset,
    register_robot_type,
)

BUILTIN = ("diffdrive", "omni", "carlike", "gternal")  # modules, in registration order (`formation-mj list`'s)
for _module in BUILTIN:
    importlib.import_module(f"formation_mj.robots.{_module}")
importlib.import_module("formation_mj.robots.file_types")  # the generic types of file robots, after the built-ins

__all__ = [
    "COMMON_KEYS",
    "KIND_NAMES",
    "MOTOR_KEYS",
    "PRESET_KEYS",
    "ROBOT_TYPES",
    "Preset",
    "RobotType",
    "apply_common",
    "get_robot_type",
    "kind_name",
    "no_floor_pairs",
    "register_preset",
    "register_robot_type",
    "set_inertia",
    "set_mass",
    "set_motor",
]
