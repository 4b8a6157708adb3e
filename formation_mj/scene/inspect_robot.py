"""What formation-mj reads from a file robot (`formation-mj inspect` and `validate`): the robot
composed alone into an arena, compiled, and its `RobotParams` read as in a run."""

from __future__ import annotations

import math

import numpy as np

from formation_mj.params import RobotParams
from formation_mj.robots.file_robot import FileRobot, Loaded, load_file_robot
from formation_mj.robots.model_actuation import actuation_line
from formation_mj.robots.read_params import circumradius, read_params
from formation_mj.scenario.schema import RobotSpec
from formation_mj.scene.builder import compile_scene, compose
from formation_mj.sim.nominal_skid import skid_rule


def inspect_robot(robot: FileRobot, name: str = "robot") -> tuple[RobotParams, Loaded]:
    """(the robot's nominal parameters, what loading its file did: changes, origin, look-ahead rule)."""
    loaded = load_file_robot(robot)
    spec = RobotSpec(name=name, robot_type=robot.type_name, preset="default", pose=(0.0, 0.0, 0.0),
                     controller="", fidelity="", robot_file=robot)
    model = compile_scene(compose([spec]))
    return read_params(model, f"{name}/", robot.type_name), loaded


def describe(params: RobotParams, loaded: Loaded) -> list[str]:
    """The lines `inspect` and `validate` print: what was read, in SI units, and each change."""
    pos = np.round(params.wheel_positions, 12)  # no 1e-17 of rounding in the printed lengths
    left, right = pos[pos[:, 1] > 0], pos[pos[:, 1] < 0]
    track = float(np.mean(left[:, 1]) - np.mean(right[:, 1])) if len(left) and len(right) else 0.0
    xs = pos[:, 0]
    fp = params.footprint
    outline = (f"footprint: {len(fp.vertices)} vertices + {fp.radius:.4g} m disc, circumradius {circumradius(fp):.4g} m "
               f"(slot at 2.5 x: {2.5 * circumradius(fp):.4g} m)") if fp else "footprint: none (no chassis collision geom)"
    lines = [
        f"mass {params.mass:.4g} kg, yaw inertia about the origin {params.inertia_z:.4g} kg m^2, "
        f"centre of mass {round(params.com_offset, 12) + 0.0:+.4g} m ahead of the origin",  # no 1e-18 of rounding
        _wheel_line(params, track, float(xs.max() - xs.min())),
        outline,
        f"origin ({loaded.origin[0]:.4g}, {loaded.origin[1]:.4g}) m in the file's chassis frame, forward "
        f"{math.degrees(loaded.heading):.4g} deg from its x axis; look-ahead {params.lookahead:.4g} m ({loaded.lookahead_rule})",
        f"motor: k {params.motor.k:g}, R {params.motor.resistance:g} ohm, gear {params.motor.gear:g}, "
        f"{params.motor.v_max:g} V, {params.motor.i_max:g} A: no-load speed "
        f"{params.motor.v_max / params.motor.k_wheel * params.wheel_radius:.3g} m/s"
        if params.actuators is None else actuation_line(params),
    ]
    if not (params.holonomic or params.steered) and skid_rule(params) < 1.0:  # a differential base
        lines.append(f"nominal plant: skid factor {skid_rule(params):.3g} (b^2 / (b^2 + a^2) of the wheel layout; "
                     "skid_factor overrides it)")
    lines += [f"changed: {c}" for c in loaded.changes] or ["changed: nothing"]
    return lines


def _wheel_line(params: RobotParams, track: float, spread: float) -> str:
    """The driven wheels: radius and track, and the wheelbase (the driven wheels' spread along x; a
    car: rear axle to steering axis, with the steering's limits); an omni robot's wheel distance
    from the centre and drive directions."""
    head = f"{params.n_wheels} driven wheels, radius {params.wheel_radius:.4g} m"
    if params.holonomic:
        distance = np.hypot(*np.round(params.wheel_positions, 12).T)
        spread_d = f"{distance.min():.4g}" if np.ptp(distance) < 1e-9 else f"{distance.min():.4g} to {distance.max():.4g}"
        directions = ", ".join(f"{math.degrees(math.atan2(a[1], a[0])):.4g}" for a in params.wheel_axes)
        return f"{head}, distance from the centre {spread_d} m, drive directions {directions} deg"
    if params.steered:
        return (f"{head}, track {track:.4g} m, wheelbase {params.wheelbase:.4g} m; steering limit "
                f"+-{params.steer_limit:.4g} rad, rate limit {params.steer_rate_limit:.4g} rad/s")
    return f"{head}, track {track:.4g} m, wheelbase {spread:.4g} m"
