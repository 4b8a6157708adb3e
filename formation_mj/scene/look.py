"""What a scene looks like: each robot's shell in its own colour and the cameras every exported
scene and video share. Visual only: rgba and cameras change nothing the physics computes."""

from __future__ import annotations

import math

import mujoco

from formation_mj.record.colours import robot_rgb

# The chase camera sits behind and above the chassis, pitched down, in units of the chassis radius.
CHASE_BACK, CHASE_UP, CHASE_PITCH_DEG = 9.0, 4.5, 25.0
TOP_CAMERA = "top"
CHASE_CAMERA = "chase"  # `<robot>/chase` once attached


def paint(robot: mujoco.MjSpec, index: int) -> None:
    """The robot's `shell` material (its chassis) in robot `index`'s colour; wheels keep theirs."""
    shell = robot.material("shell")
    if shell is not None:
        shell.rgba = [*robot_rgb(index), 1.0]


def add_chase_camera(robot: mujoco.MjSpec) -> None:
    """A camera fixed to the chassis, behind it and looking forward and down: turns with the robot."""
    geom = robot.geom("chassis")
    radius = float(geom.size[0]) if geom is not None else 0.1
    a = math.radians(CHASE_PITCH_DEG)
    # camera looks along its -z: (cos a, 0, -sin a) in the body frame; image right = -y (robot's right)
    camera = robot.body("chassis").add_camera(name=CHASE_CAMERA, pos=[-CHASE_BACK * radius, 0.0, CHASE_UP * radius],
                                              fovy=60)
    _xyaxes(camera, [0.0, -1.0, 0.0, math.sin(a), 0.0, math.cos(a)])


def add_top_camera(root: mujoco.MjSpec, height: float) -> None:
    """A world camera straight down that follows the centre of mass of all robots (`trackcom`)."""
    camera = root.worldbody.add_camera(name=TOP_CAMERA, mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                                       pos=[0.0, 0.0, height], fovy=45)
    _xyaxes(camera, [1, 0, 0, 0, 1, 0])


def _xyaxes(camera: mujoco.MjsCamera, xyaxes: list[float]) -> None:
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = xyaxes
