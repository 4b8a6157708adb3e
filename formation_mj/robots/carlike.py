"""The car-like robot type (1,1): steered front wheel on a position servo, driven rear axle.

Its drive (robots/carlike_drive.py) realises a yaw rate by steering, so it takes no wrench and adds the
`drive_steer` command (rear-axle torque, steering rate).
"""

from __future__ import annotations

from formation_mj.kinds import CAR_LIKE
from formation_mj.resources import mjcf_dir
from formation_mj.robots.carlike_drive import CarlikeDrive
from formation_mj.robots.robot_type import Preset, register_robot_type


@register_robot_type  # the name binds to the registered RobotType
class Carlike:
    name = "carlike"
    kind = CAR_LIKE
    description = "car-like: steered front wheel on a position servo, driven rear axle (open differential)"
    files = {"fast": mjcf_dir() / "carlike" / "carlike.xml"}
    presets = {"default": Preset("seed 003 example 1 as chosen in docs/models.md §5.5 (wheelbase 0.25 m)")}
    drive = CarlikeDrive
    commands = {"velocity": (2,), "acceleration": (2,), "drive_steer": (2,)}

