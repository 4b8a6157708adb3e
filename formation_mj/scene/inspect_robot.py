"""What formation-mj reads from a file robot (`formation-mj inspect` and `validate`): the robot
composed alone into an arena, compiled, and its `RobotParams` read as in a run."""

from __future__ import annotations

import numpy as np

from formation_mj.params import RobotParams
from formation_mj.robots.file_robot import FileRobot, load_file_robot
from formation_mj.robots.read_params import circumradius, read_params
from formation_mj.scenario.schema import RobotSpec
from formation_mj.scene.builder import compile_scene, compose


def inspect_robot(robot: FileRobot, name: str = "robot") -> tuple[RobotParams, tuple[str, ...], str]:
    """(the robot's nominal parameters, the collision changes made, the look-ahead rule)."""
    loaded = load_file_robot(robot)
    spec = RobotSpec(name=name, robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0),
                     controller="", fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    return read_params(model, f"{name}/", robot.type_name), loaded.changes, loaded.lookahead_rule


def describe(params: RobotParams, changes: tuple[str, ...], rule: str) -> list[str]:
    """The lines `inspect` and `validate` print: what was read, in SI units, and each change."""
    pos = params.wheel_positions
    left, right = pos[pos[:, 1] > 0], pos[pos[:, 1] < 0]
    track = float(np.mean(left[:, 1]) - np.mean(right[:, 1])) if len(left) and len(right) else 0.0
    xs = pos[:, 0]
    fp = params.footprint
    lines = [
        f"mass {params.mass:.4g} kg, yaw inertia about the origin {params.inertia_z:.4g} kg m^2, "
        f"centre of mass {params.com_offset:+.4g} m ahead of the origin",
        f"{params.n_wheels} driven wheels, radius {params.wheel_radius:.4g} m, track {track:.4g} m, "
        f"wheelbase {float(xs.max() - xs.min()):.4g} m",
        f"footprint: {len(fp.vertices)} vertices + {fp.radius:.4g} m disc, circumradius {circumradius(fp):.4g} m "
        f"(slot at 2.5 x: {2.5 * circumradius(fp):.4g} m)",
        f"origin: the driven axle's midpoint unless given; heading along the origin's x axis; "
        f"look-ahead {params.lookahead:.4g} m ({rule})",
        f"motor: k {params.motor.k:g}, R {params.motor.resistance:g} ohm, gear {params.motor.gear:g}, "
        f"{params.motor.v_max:g} V, {params.motor.i_max:g} A: no-load speed "
        f"{params.motor.v_max / params.motor.k_wheel * params.wheel_radius:.3g} m/s",
    ]
    lines += [f"changed: {c}" for c in changes] or ["changed: nothing"]
    return lines


