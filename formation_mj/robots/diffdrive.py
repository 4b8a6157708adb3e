"""The differential-drive robot type (2,0): two driven wheels and a frictionless caster.

Its presets reproduce the robots of the seed papers (docs/models.md); each cites where its
numbers come from. Beyond the common overrides (robots/overrides.py) a preset may move the
wheels (`half_track`), change their radius (`wheel_radius`, which also lowers the chassis and
resizes nothing else) and move the caster (`caster_x`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco

from formation_mj.kinds import UNICYCLE
from formation_mj.resources import mjcf_dir
from formation_mj.robots.drive import Drive
from formation_mj.robots.overrides import COMMON_KEYS, apply_common
from formation_mj.robots.robot_type import Preset, register_robot_type

PRESETS = {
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
}


@register_robot_type  # the name binds to the registered RobotType
class Diffdrive:
    name = "diffdrive"
    kind = UNICYCLE
    description = "differential drive: two driven wheels and a frictionless caster"
    files = {"fast": mjcf_dir() / "diffdrive" / "diffdrive.xml"}
    presets = PRESETS
    preset_keys = (*COMMON_KEYS, "half_track", "wheel_radius", "caster_x")
    drive = Drive

    @staticmethod
    def apply(model: mujoco.MjSpec, o: Mapping[str, Any]) -> None:
        apply_common(model, o)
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

