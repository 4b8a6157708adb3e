"""Robot types and presets: which MJCF file, and which named elements a preset changes.

A preset is a small set of overrides on the robot file's named elements (chassis size, wheel
radius and track, look-ahead site, chassis mass, motor constants). The file itself is the
`default` preset; every other number is read back from the compiled model (robots/params.py),
so nothing is typed twice. Each preset cites where its numbers come from.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco

from formation_mj.resources import mjcf_dir

ASSETS = mjcf_dir()


@dataclass(frozen=True)
class Preset:
    description: str
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotType:
    name: str
    kind: str  # Campion (m, s) type
    description: str
    files: Mapping[str, Path]  # fidelity level -> robot file
    presets: Mapping[str, Preset]
    apply: Callable[[mujoco.MjSpec, Mapping[str, Any]], None]  # a preset's overrides, on the parsed file
    floor_pairs: Callable[[mujoco.MjSpec], list[mujoco.MjsGeom]] | None = None
    drive: str = "formation_mj.robots.drive:Drive"  # "module:Class" of its drive layer
    holonomic: bool = False  # capabilities other rooms ask about instead of comparing type names
    steered: bool = False

    @property
    def fidelities(self) -> tuple[str, ...]:
        return tuple(self.files)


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


def _apply_common(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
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


def apply_diffdrive(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
    _apply_common(model, o)
    if "half_track" in o:
        for side, sign in (("wheel_left", 1.0), ("wheel_right", -1.0)):
            body = model.body(side)
            pos = body.pos
            body.pos = [pos[0], sign * o["half_track"], pos[2]]
    if "wheel_radius" in o:
        r = o["wheel_radius"]
        for side in ("wheel_left", "wheel_right"):
            geom = model.geom(side)
            geom.size = [r, *list(geom.size)[1:]]
        caster = model.geom("caster")
        pos = caster.pos
        caster.pos = [o.get("caster_x", pos[0]), pos[1], float(caster.size[0]) - r]
        model.body("chassis").pos = [0.0, 0.0, r]


def apply_omni(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
    _apply_common(model, o)


def apply_carlike(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
    _apply_common(model, o)


def omni_floor_pairs(model: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
    """The capsule wheels whose floor contact is an anisotropic `<pair>` (none for rollers)."""
    wheels = (model.geom(f"wheel_{n}") for n in range(4))
    return [g for g in wheels if g is not None and g.type == mujoco.mjtGeom.mjGEOM_CAPSULE]


_SEED002_MOTOR = {"k": 0.005, "resistance": 5.0, "gear": 20.0, "v_max": 12.0, "i_max": 0.5, "rotor_inertia": 1e-7}

ROBOT_TYPES: dict[str, RobotType] = {
    "diffdrive": RobotType(
        name="diffdrive",
        kind="(2,0)",
        description="differential drive: two driven wheels and a frictionless caster",
        files={"fast": ASSETS / "diffdrive" / "diffdrive.xml"},
        presets={
            "default": Preset("the robot file as it is: seed 002's round robot, radius 0.05 m, d = r = 0.05 m"),
            "seed002": Preset("seed 002: round robot of radius r = 0.05 m, d = r (docs/models.md §4.5); same as default"),
            "seed004": Preset(
                "seed 004: body radius 0.045 m to fit the 0.12 m triangle, castor offset d = 0.06 m (docs/models.md §6.4)",
                {"chassis_radius": 0.045, "half_track": 0.04, "lookahead": 0.06},
            ),
            "seed001": Preset(
                "seed 001: a larger, faster robot for the 1.5-2.5 m/s leader and ~3.5 m/s follower, d1 = 0.1 m",
                {
                    "chassis_radius": 0.15,
                    "half_track": 0.12,
                    "wheel_radius": 0.05,
                    "caster_x": -0.12,  # far behind the axle: the driven wheels carry most of the weight
                    "lookahead": 0.1,
                    "mass": 2.0,
                    # a uniform 1.96 kg disc of radius 0.15 m, 30 mm high
                    "chassis_inertia": [0.0112, 0.0112, 0.022],
                    # 0.2 N m per wheel (2 A): below the ~0.4 N m the tyres can transmit, so a
                    # saturated motor does not spin its wheel
                    "motor": {"k": 0.01, "resistance": 1.0, "gear": 10.0, "v_max": 24.0, "i_max": 2.0,
                              "rotor_inertia": 1e-6},
                },
            ),
            "seed003": Preset(
                "seed 003 example 2 (reconstruction, docs/seed003.md §9): a 10 kg robot of radius 0.25 m for the"
                " 2-4 m V of docs/models.md §5.5, d = 0.3 m, 0.75 N m per wheel",
                {
                    # [T] Not Fukao's robot (docs/models.md §5.1: 1.5 m track, CoM 0.3 m ahead of the axle): the robot
                    # file has a rear caster only and a preset cannot move its CoM (20 mm behind the axle),
                    # and 1.8 m chassis would crowd the 2 m V. 0.5 m across leaves >= 1.5 m between chassis.
                    "chassis_radius": 0.25,
                    "half_track": 0.2,
                    # small wheels keep the CoM low: braking lifts the caster only beyond
                    # g |d_c| / z_c = 9.81 * 0.0199 / 0.053 = 3.7 m/s^2 (diffdrive README, "Mass distribution")
                    "wheel_radius": 0.05,
                    "caster_x": -0.2,
                    "lookahead": 0.3,
                    "mass": 10.0,
                    # the chassis as a uniform ~10 kg disc of radius 0.25 m, 30 mm high
                    "chassis_inertia": [0.157, 0.157, 0.3125],
                    # 0.75 N m per wheel (1.5 A): at most 2 x 0.75 / 0.05 / 11.1 kg = 2.7 m/s^2, inside the
                    # 3.7 m/s^2 above; 2.4 m/s no-load; 5 m/s^2 of tyre traction (mu = 1) to spare
                    "motor": {"k": 0.02, "resistance": 1.0, "gear": 25.0, "v_max": 24.0, "i_max": 1.5,
                              "rotor_inertia": 2e-6},
                },
            ),
        },
        apply=apply_diffdrive,
    ),
    "omni": RobotType(
        name="omni",
        kind="(3,0)",
        description="four omni wheels at 0/90/180/270 deg (seed 000 eq. 5), driven axles, passive rollers",
        files={"fast": ASSETS / "omni" / "omni.xml", "rollers": ASSETS / "omni" / "omni_rollers.xml"},
        presets={"default": Preset("seed 000 as chosen in docs/models.md §2.5: D = 0.2 m, r_w = 0.05 m, 20 kg, d = l_c = 0.2 m")},
        apply=apply_omni,
        floor_pairs=omni_floor_pairs,
        holonomic=True,
    ),
    "carlike": RobotType(
        name="carlike",
        kind="(1,1)",
        description="car-like: steered front wheel on a position servo, driven rear axle (open differential)",
        files={"fast": ASSETS / "carlike" / "carlike.xml"},
        presets={"default": Preset("seed 003 example 1 as chosen in docs/models.md §5.5 (wheelbase 0.25 m)")},
        apply=apply_carlike,
        drive="formation_mj.robots.carlike:CarlikeDrive",
        steered=True,
    ),
}


def drive_class(rtype: RobotType) -> type:
    """The drive-layer class of a robot type (imported lazily: robots/drive.py needs no MJCF)."""
    import importlib

    module, _, cls = rtype.drive.partition(":")
    return getattr(importlib.import_module(module), cls)


def get_robot_type(name: str) -> RobotType:
    try:
        return ROBOT_TYPES[name]
    except KeyError:
        raise KeyError(f"unknown robot type {name!r}; known: {', '.join(ROBOT_TYPES)}") from None


# The override keys each type's `apply` reads; anything else would be silently ignored, so
# `register_preset` rejects it.
_COMMON_KEYS = ("lookahead", "chassis_radius", "mass", "chassis_inertia", "motor")
PRESET_KEYS: dict[str, tuple[str, ...]] = {
    "diffdrive": (*_COMMON_KEYS, "half_track", "wheel_radius", "caster_x"),
    "omni": _COMMON_KEYS,
    "carlike": _COMMON_KEYS,
}
MOTOR_KEYS = ("k", "resistance", "gear", "v_max", "i_max", "rotor_inertia")


def register_preset(robot_type: str, name: str, description: str, overrides: Mapping[str, Any] | None = None) -> Preset:
    """Add a named preset to a robot type, so scenario files can say `preset = "<name>"`.

    Args:
        robot_type: `diffdrive`, `omni` or `carlike`.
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
    rtype = ROBOT_TYPES[robot_type]
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"preset name must be an identifier, got {name!r}")
    o = dict(overrides or {})
    allowed = PRESET_KEYS.get(robot_type, _COMMON_KEYS)
    unknown = sorted(set(o) - set(allowed))
    if unknown:
        raise ValueError(f"{robot_type} preset {name!r}: unknown override(s) {unknown}; expected {sorted(allowed)}")
    for key, value in o.items():
        if key == "motor":
            if not isinstance(value, Mapping) or set(value) != set(MOTOR_KEYS):
                raise ValueError(f"{robot_type} preset {name!r}: motor must be a table of exactly {list(MOTOR_KEYS)}")
            o[key] = {k: _positive(v, f"motor.{k}", name) for k, v in value.items()}
        elif key == "chassis_inertia":
            if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
                raise ValueError(f"{robot_type} preset {name!r}: chassis_inertia must be 3 principal inertias")
            o[key] = [_positive(v, key, name) for v in value]
        elif key == "caster_x":  # a position along the body x axis: either sign
            if not _number(value):
                raise ValueError(f"preset {name!r}: caster_x must be a finite number, got {value!r}")
            o[key] = float(value)
        else:
            o[key] = _positive(value, key, name)
    preset = Preset(str(description), o)
    existing = rtype.presets.get(name)
    if existing is not None:
        if existing == preset:
            return existing
        raise ValueError(f"{robot_type} preset {name!r} is already registered ({existing.description})")
    for file in rtype.files.values():  # what the robot file rejects fails here, not at the first run
        rtype.apply(mujoco.MjSpec.from_file(str(file)), o)
    presets = rtype.presets
    if not isinstance(presets, dict):
        raise TypeError(f"{robot_type}: presets are not a dict")
    presets[name] = preset
    return preset


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _positive(value: Any, key: str, preset: str) -> float:
    if not _number(value) or value <= 0:
        raise ValueError(f"preset {preset!r}: {key} must be a positive number, got {value!r}")
    return float(value)
