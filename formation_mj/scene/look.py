"""What a scene looks like: each robot's shell in its own colour and the cameras every exported
scene and video share. Visual only: rgba and cameras change nothing the physics computes."""

from __future__ import annotations

import math

from dm_control import mjcf

from formation_mj.record.colours import robot_rgb
from formation_mj.robots.types import attr

# The chase camera sits behind and above the chassis, pitched down, in units of the chassis radius.
CHASE_BACK, CHASE_UP, CHASE_PITCH_DEG = 9.0, 4.5, 25.0
TOP_CAMERA = "top"
CHASE_CAMERA = "chase"  # `<robot>/chase` once attached


def paint(robot: mjcf.RootElement, index: int) -> None:
    """The robot's `shell` material (its chassis) in robot `index`'s colour; wheels keep theirs."""
    shell = robot.find("material", "shell")
    if shell is not None:
        shell.rgba = [*robot_rgb(index), 1.0]


def add_chase_camera(robot: mjcf.RootElement) -> None:
    """A camera fixed to the chassis, behind it and looking forward and down: turns with the robot."""
    chassis = robot.find("body", "chassis")
    geom = robot.find("geom", "chassis")
    size = attr(geom, "size") if geom is not None else None
    radius = float(size[0]) if size is not None else 0.1
    a = math.radians(CHASE_PITCH_DEG)
    # camera looks along its -z: (cos a, 0, -sin a) in the body frame; image right = -y (robot's right)
    chassis.add("camera", name=CHASE_CAMERA, pos=[-CHASE_BACK * radius, 0.0, CHASE_UP * radius],
                xyaxes=[0.0, -1.0, 0.0, math.sin(a), 0.0, math.cos(a)], fovy=60)


def add_top_camera(root: mjcf.RootElement, height: float) -> None:
    """A world camera straight down that follows the centre of mass of all robots (`trackcom`)."""
    root.worldbody.add("camera", name=TOP_CAMERA, mode="trackcom", pos=[0.0, 0.0, height], xyaxes=[1, 0, 0, 0, 1, 0],
                       fovy=45)
