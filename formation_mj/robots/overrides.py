"""Preset overrides on a parsed robot file (`mujoco.MjSpec`): the edits every robot type shares.

Each function writes one named element of the robot file's contract (assets/mjcf/*/README.md):
the chassis geom and body, the `lookahead` site, the `motor*` actuators. A robot type's `apply`
calls `apply_common` and adds its own keys.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco

# The override keys `apply_common` reads, and the motor table's keys.
COMMON_KEYS = ("lookahead", "chassis_radius", "mass", "chassis_inertia", "motor")
MOTOR_KEYS = ("k", "resistance", "gear", "v_max", "i_max", "rotor_inertia")


def set_motor(model: mujoco.MjSpec, motor: Mapping[str, float]) -> None:
    """Write DC-motor constants (motor side: k, resistance, gear, v_max, i_max, rotor_inertia)
    into every `motor*` actuator in the `<general>` voltage form; the reflected rotor inertia
    N^2 J_rotor goes on the driven joint as armature (as in the robot files)."""
    k, r, n = motor["k"], motor["resistance"], motor["gear"]
    for act in model.actuators:
        if not act.name.startswith("motor"):
            continue
        act.gear = [n, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.gainprm = [k / r] + [0.0] * (len(act.gainprm) - 1)
        act.biasprm = [0.0, 0.0, -k * k / r] + [0.0] * (len(act.biasprm) - 3)
        act.ctrlrange = [-motor["v_max"], motor["v_max"]]
        act.forcerange = [-k * motor["i_max"], k * motor["i_max"]]
        model.joint(act.target).armature = n * n * motor["rotor_inertia"]


def set_mass(model: mujoco.MjSpec, mass: float) -> None:
    """Scale the chassis inertial so the robot's total mass, wheels included, becomes `mass`."""
    chassis = model.body("chassis")
    others = 0.0
    for body in chassis.find_all(mujoco.mjtObj.mjOBJ_BODY):  # wheels, rollers: an <inertial>, or mass on their geoms
        if body.explicitinertial:
            others += float(body.mass)
        else:
            others += sum(_geom_mass(g) for g in body.geoms)
    new = mass - others
    if new <= 0:
        raise ValueError(f"mass {mass} is less than the wheels' mass {others}")
    ratio = new / float(chassis.mass)
    chassis.mass = new
    chassis.inertia = [x * ratio for x in chassis.inertia]


def _geom_mass(geom: mujoco.MjsGeom) -> float:
    """A geom's stated mass (NaN when the file states none and its density decides: counted as 0)."""
    return float(geom.mass) if math.isfinite(geom.mass) else 0.0


def set_inertia(model: mujoco.MjSpec, diaginertia: Sequence[float]) -> None:
    """The chassis body's principal inertia [kg m^2]."""
    model.body("chassis").inertia = list(diaginertia)


def apply_common(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
    """The `COMMON_KEYS` overrides: look-ahead site, chassis radius, mass, chassis inertia, motor."""
    if "lookahead" in o:
        model.site("lookahead").pos = [o["lookahead"], 0.0, 0.0]
    if "chassis_radius" in o:
        geom = model.geom("chassis")
        geom.size = [o["chassis_radius"], *list(geom.size)[1:]]
    if "mass" in o:
        set_mass(model, o["mass"])
    if "chassis_inertia" in o:
        set_inertia(model, o["chassis_inertia"])
    if "motor" in o:
        set_motor(model, o["motor"])
