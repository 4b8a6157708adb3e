"""Compose the world with dm_control.mjcf: arena, robots attached under their names, obstacles.

Global options (timestep, integrator, cone, impratio) live in the arena, never in robot files. A
robot file may state the impratio its contacts need (`<custom><numeric name="arena_impratio">`,
the fast omni robot: 1); the arena uses the largest need over its robots, ArenaSpec.impratio for
robots that state none (docs/performance.md, omni README "Wheel contact").
Each robot file keeps its `<freejoint>` so it opens alone in the viewer; the builder removes it
before attaching and adds a free joint on the attachment frame. Floor contact pairs (the omni
wheels' anisotropic friction) are added here, referencing the attached wheel geoms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from formation_mj.robots.types import attr, get_robot_type
from formation_mj.scenario.options import FloorPatch
from formation_mj.scenario.schema import ObstacleSpec, RobotSpec
from formation_mj.scene import look
from formation_mj.scene.pymjcf import mjcf


@dataclass(frozen=True)
class ArenaSpec:
    half_size: tuple[float, float] = (10.0, 10.0)
    walls: bool = False
    timestep: float = 1e-3
    impratio: float = 10.0  # for robots whose file states no `arena_impratio` (see compose)
    floor_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)


def build_arena(spec: ArenaSpec, *, sparse: bool = False) -> mjcf.RootElement:
    arena = mjcf.RootElement(model="formation")
    arena.compiler.angle = "radian"
    arena.compiler.autolimits = True
    arena.option.timestep = spec.timestep
    arena.option.integrator = "implicitfast"
    arena.option.cone = "elliptic"
    arena.option.impratio = spec.impratio
    if sparse:  # roller wheels: 'auto' would pick a dense Jacobian (docs/mjcf-modeling.md §3)
        arena.option.jacobian = "sparse"
    arena.visual.__getattr__("global").offwidth = 1280
    arena.visual.__getattr__("global").offheight = 720
    arena.asset.add("texture", name="grid", type="2d", builtin="checker", rgb1=[0.2, 0.3, 0.4],
                    rgb2=[0.1, 0.2, 0.3], width=256, height=256)
    arena.asset.add("material", name="grid", texture="grid", texrepeat=[1, 1], texuniform=True)
    hx, hy = spec.half_size
    arena.worldbody.add("light", name="sun", pos=[0, 0, 10], dir=[0, 0, -1], directional=True)
    arena.worldbody.add("geom", name="floor", type="plane", size=[hx, hy, 0.05], material="grid",
                        contype=1, conaffinity=1, friction=list(spec.floor_friction))
    if spec.walls:
        for i, (pos, size) in enumerate(
            [((0, hy, 0.1), (hx, 0.02, 0.1)), ((0, -hy, 0.1), (hx, 0.02, 0.1)),
             ((hx, 0, 0.1), (0.02, hy, 0.1)), ((-hx, 0, 0.1), (0.02, hy, 0.1))]
        ):
            arena.worldbody.add("geom", name=f"wall_{i}", type="box", pos=list(pos), size=list(size),
                                contype=1, conaffinity=2, rgba=[0.5, 0.5, 0.5, 1])
    return arena


def load_robot(placement: RobotSpec) -> mjcf.RootElement:
    """The robot file with its preset applied, renamed to the robot's name."""
    rtype = get_robot_type(placement.robot_type)
    if placement.fidelity not in rtype.files:
        raise KeyError(f"unknown fidelity {placement.fidelity!r} for {rtype.name}; known: {', '.join(rtype.files)}")
    if placement.preset not in rtype.presets:
        raise KeyError(f"unknown preset {placement.preset!r} for {rtype.name}; known: {', '.join(rtype.presets)}")
    model = mjcf.from_path(str(rtype.files[placement.fidelity]))
    model.model = placement.name
    rtype.apply(model, rtype.presets[placement.preset].overrides)
    chassis = model.find("body", "chassis")
    free = [j for j in chassis.joint if j.type == "free"]
    if chassis.freejoint is not None:
        free.append(chassis.freejoint)
    for joint in free:
        joint.remove()
    return model


PATCH_BIT = 4  # collision bit shared only by floor patches and driven wheels (not casters)
PATCH_RISE = 0.0005  # a patch's top sits this far above the floor [m]


def compose(
    robots: Sequence[RobotSpec], obstacles: Sequence[ObstacleSpec] = (), arena: ArenaSpec | None = None,
    floor_patches: Sequence[FloorPatch] = (),
) -> mjcf.RootElement:
    """The whole scene as one PyMJCF model (not compiled).

    Floor patches (regions of other wheel friction) are thin boxes 0.5 mm proud of the floor that
    only the wheels touch, with priority over the wheels so the patch's coefficient is used; the
    frictionless casters stay on the floor. Anisotropic omni wheels (floor `<pair>`s) ignore them.
    """
    arena_spec = arena or ArenaSpec()
    root = build_arena(arena_spec, sparse=any(r.fidelity == "rollers" for r in robots))
    floor = root.find("geom", "floor")
    impratio_needs = []
    for index, placement in enumerate(robots):
        robot = load_robot(placement)
        look.paint(robot, index)
        look.add_chase_camera(robot)
        impratio_needs.append(robot_impratio(robot, arena_spec.impratio))
        x, y, yaw = placement.pose
        frame = root.worldbody.attach(robot)
        frame.pos = [x, y, 0.0]
        frame.quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        frame.add("freejoint", name="root")
        if floor_patches:
            _let_wheels_touch_patches(robot)
        rtype = get_robot_type(placement.robot_type)
        wheels = rtype.floor_pairs(robot) if rtype.floor_pairs is not None else []
        if wheels:  # the roller model has none: its rollers touch the floor themselves
            friction = _numeric(robot, "omni_pair_friction")
            for geom in wheels:
                root.contact.add("pair", geom1=floor, geom2=geom, condim=3, friction=friction)
    if impratio_needs:
        root.option.impratio = max(impratio_needs)
    look.add_top_camera(root, _overview_height(robots))
    for i, p in enumerate(floor_patches):
        root.worldbody.add("geom", name=f"floor_patch_{i}", type="box",
                           pos=[p.pos[0], p.pos[1], PATCH_RISE - 0.005], size=[p.half_size[0], p.half_size[1], 0.005],
                           friction=[p.friction, 0.005, 0.0001], priority=3, contype=PATCH_BIT, conaffinity=0,
                           rgba=[0.6, 0.5, 0.2, 1])
    for ob in obstacles:
        if ob.shape == "cylinder":
            root.worldbody.add("geom", name=ob.name, type="cylinder", pos=[ob.pos[0], ob.pos[1], ob.height / 2],
                               size=[ob.radius, ob.height / 2], contype=1, conaffinity=2, rgba=[0.8, 0.3, 0.2, 1])
        else:
            hx, hy, hz = ob.half_size
            root.worldbody.add("geom", name=ob.name, type="box", pos=[ob.pos[0], ob.pos[1], hz],
                               size=[hx, hy, hz], euler=[0, 0, ob.yaw], contype=1, conaffinity=2,
                               rgba=[0.8, 0.3, 0.2, 1])
    return root


def _overview_height(robots: Sequence[RobotSpec]) -> float:
    """Height of the top camera: the start formation's extent fills about half the view (fovy 45°)."""
    xs, ys = [r.pose[0] for r in robots], [r.pose[1] for r in robots]
    spread = max(max(xs) - min(xs), max(ys) - min(ys), 0.5) if robots else 1.0
    return 2.0 * spread / (2 * math.tan(math.radians(22.5)))


def robot_impratio(robot: mjcf.RootElement, default: float) -> float:
    """The impratio a robot file states its contacts need, else `default`.

    impratio hardens friction against the normal direction to suppress creep of isotropic tyres
    (docs/mjcf-modeling.md §1). The fast omni wheel's anisotropic pair gains nothing from it: its
    rim-direction friction rows already get R = R_normal / impratio * (0.005 / 0.8)^2 from the
    elliptic cone's scaling (25 600 times harder than an isotropic tyre's), and its roller
    direction is meant to slide. impratio 10 there only makes the Newton solver take 3-6
    iterations per step instead of 1 (docs/performance.md).
    """
    element = robot.find("numeric", "arena_impratio")
    return default if element is None else float(np.atleast_1d(element.data)[0])


def _let_wheels_touch_patches(robot: mjcf.RootElement) -> None:
    """Driven and passive wheels (and rollers) get the patch bit; casters and chassis do not."""
    for geom in robot.find_all("geom"):
        if geom.name == "caster" or attr(geom, "contype") not in (0, None):
            continue
        affinity = attr(geom, "conaffinity")
        if affinity not in (0, None):
            geom.conaffinity = int(affinity) | PATCH_BIT


def compile_scene(root: mjcf.RootElement) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())


def _numeric(robot: mjcf.RootElement, name: str) -> list[float]:
    element = robot.find("numeric", name)
    if element is None:
        raise ValueError(f"robot file {robot.model!r} lacks <custom><numeric name={name!r}>")
    return [float(x) for x in np.atleast_1d(element.data)]
