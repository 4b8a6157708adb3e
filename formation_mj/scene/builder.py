"""Compose the world with MuJoCo's `MjSpec`: arena, robots attached under their names, obstacles.

Each robot file is parsed by MuJoCo itself (under a millisecond; PyMJCF took tens of
milliseconds per robot, most of the time of validating a large scene), its preset is applied to
the parsed spec and the spec is attached under the prefix `<name>/`.
Global options (timestep, integrator, cone, impratio) live in the arena, never in robot files. A
robot file may state the impratio its contacts need (`<custom><numeric name="arena_impratio">`,
the fast omni robot: 1); the arena uses the largest need over its robots, ArenaSpec.impratio for
robots that state none (docs/performance.md, omni README "Wheel contact").
Each robot file keeps its `<freejoint>` so it opens alone in the viewer; the builder removes it
before attaching and puts the free joint `<name>/root` on a body `<name>/` at the start pose, the
chassis welded inside it. Floor contact pairs (the omni wheels' anisotropic friction) are added
here, referencing the attached wheel geoms.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import mujoco

from formation_mj.robots.file_robot import load_file_robot
from formation_mj.robots.types import get_robot_type
from formation_mj.scenario.options import FloorPatch
from formation_mj.scenario.schema import ObstacleSpec, RobotSpec
from formation_mj.scene import look

OBSTACLE_RGBA = (0.8, 0.3, 0.2, 1.0)


WALL_HALF_THICKNESS = 0.02  # [m] the arena's walls are boxes centred on +-half_size: their inner faces 0.02 m inside

@dataclass(frozen=True)
class ArenaSpec:
    half_size: tuple[float, float] = (10.0, 10.0)
    walls: bool = False
    timestep: float = 1e-3
    impratio: float = 10.0  # for robots whose file states no `arena_impratio` (see compose)
    floor_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)


def build_arena(spec: ArenaSpec, *, sparse: bool = False) -> mujoco.MjSpec:
    arena = mujoco.MjSpec()
    arena.modelname = "formation"
    arena.compiler.degree = False
    arena.compiler.autolimits = True
    arena.option.timestep = spec.timestep
    arena.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    arena.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    arena.option.impratio = spec.impratio
    if sparse:  # roller wheels: 'auto' would pick a dense Jacobian (docs/mjcf-modeling.md §3)
        arena.option.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE
    arena.visual.global_.offwidth = 1280
    arena.visual.global_.offheight = 720
    arena.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                      rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3], width=256, height=256)
    grid = arena.add_material(name="grid", texrepeat=[1, 1], texuniform=True)
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    hx, hy = spec.half_size
    arena.worldbody.add_light(name="sun", pos=[0, 0, 10], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    arena.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[hx, hy, 0.05], material="grid",
                             contype=1, conaffinity=1, friction=list(spec.floor_friction))
    if spec.walls:
        t = WALL_HALF_THICKNESS
        for i, (pos, size) in enumerate(
            [((0, hy, 0.1), (hx, t, 0.1)), ((0, -hy, 0.1), (hx, t, 0.1)),
             ((hx, 0, 0.1), (t, hy, 0.1)), ((-hx, 0, 0.1), (t, hy, 0.1))]
        ):
            arena.worldbody.add_geom(name=f"wall_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pos), size=list(size),
                                     contype=1, conaffinity=2, rgba=[0.5, 0.5, 0.5, 1])
    return arena


def load_robot(placement: RobotSpec, files: dict[str, mujoco.MjSpec] | None = None) -> mujoco.MjSpec:
    """The robot file with its preset applied and its free joint removed (names not yet prefixed);
    a file robot's own file under the robot-file contract (robots/file_robot.py), loaded once
    per file and mapping into `files` and copied for each robot."""
    if placement.robot_file is not None:
        return _file_robot_spec(placement, files)
    rtype = get_robot_type(placement.robot_type)
    if placement.fidelity not in rtype.files:
        raise KeyError(f"unknown fidelity {placement.fidelity!r} for {rtype.name}; known: {', '.join(rtype.files)}")
    if placement.preset not in rtype.presets:
        raise KeyError(f"unknown preset {placement.preset!r} for {rtype.name}; known: {', '.join(rtype.presets)}")
    robot = mujoco.MjSpec.from_file(str(rtype.files[placement.fidelity]))
    rtype.apply(robot, rtype.presets[placement.preset].overrides)
    for joint in robot.body("chassis").joints:
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            robot.delete(joint)
    return robot


def _file_robot_spec(placement: RobotSpec, files: dict[str, mujoco.MjSpec] | None) -> mujoco.MjSpec:
    """A copy of the file robot's loaded spec: the robots of one definition (or one mapping) load
    its file once per scene (attaching moves a spec's elements, so each robot gets its own copy)."""
    robot = placement.robot_file
    assert robot is not None
    if files is None:
        return load_file_robot(robot).spec
    key = repr(robot)  # the file and every key of its mapping
    if key not in files:
        files[key] = load_file_robot(robot).spec
    return files[key].copy()


PATCH_BIT = 4  # collision bit shared only by floor patches and driven wheels (not casters)
PATCH_RISE = 0.0005  # a patch's top sits this far above the floor [m]


def compose(
    robots: Sequence[RobotSpec], obstacles: Sequence[ObstacleSpec] = (), arena: ArenaSpec | None = None,
    floor_patches: Sequence[FloorPatch] = (),
) -> mujoco.MjSpec:
    """The whole scene as one `MjSpec` (not compiled).

    Floor patches (regions of other wheel friction) are thin boxes 0.5 mm proud of the floor that
    only the wheels touch, with priority over the wheels so the patch's coefficient is used; the
    frictionless casters stay on the floor. Anisotropic omni wheels (floor `<pair>`s) ignore them.
    """
    arena_spec = arena or ArenaSpec()
    root = build_arena(arena_spec, sparse=any(r.fidelity == "rollers" for r in robots))
    impratio_needs = []
    size = group_size(len(robots))
    files: dict[str, mujoco.MjSpec] = {}  # file robots' specs, loaded once per file and mapping
    for start in range(0, len(robots), size):
        group = _empty_spec()
        pairs: list[tuple[str, list[float]]] = []
        for index in range(start, min(start + size, len(robots))):
            impratio_needs.append(_add_robot(group, robots[index], index, arena_spec.impratio, bool(floor_patches), pairs,
                                             files))
        with _quiet_empty_prefix():  # names are already final: the group adds no prefix of its own
            root.attach(group, prefix="", frame=root.worldbody.add_frame())
        for geom, friction in pairs:
            root.add_pair(geomname1="floor", geomname2=geom, condim=3, friction=friction)
    if impratio_needs:
        root.option.impratio = max(impratio_needs)
    look.add_top_camera(root, _overview_height(robots))
    for i, p in enumerate(floor_patches):
        root.worldbody.add_geom(name=f"floor_patch_{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=[p.pos[0], p.pos[1], PATCH_RISE - 0.005], size=[p.half_size[0], p.half_size[1], 0.005],
                                friction=[p.friction, 0.005, 0.0001], priority=3, contype=PATCH_BIT, conaffinity=0,
                                rgba=[0.6, 0.5, 0.2, 1])
    for ob in obstacles:
        if ob.shape == "cylinder":
            root.worldbody.add_geom(name=ob.name, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                                    pos=[ob.pos[0], ob.pos[1], ob.height / 2], size=[ob.radius, ob.height / 2, 0.0],
                                    contype=1, conaffinity=2, rgba=list(OBSTACLE_RGBA))
        else:
            hx, hy, hz = ob.half_size
            geom = root.worldbody.add_geom(name=ob.name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=[ob.pos[0], ob.pos[1], hz],
                                           size=[hx, hy, hz], contype=1, conaffinity=2, rgba=list(OBSTACLE_RGBA))
            geom.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
            geom.alt.euler = [0.0, 0.0, ob.yaw]
    return root


def group_size(robots: int) -> int:
    """Robots per group: each MjSpec attach costs time in proportion to the spec attached into
    (MuJoCo 4.0.1), so attaching every robot to the scene itself grows as the square of the robot
    count (24 s at 1,000 robots); sqrt(N) groups of sqrt(N) robots grow as N^1.5."""
    return max(1, math.isqrt(robots))


def _empty_spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    return spec


def _add_robot(group: mujoco.MjSpec, placement: RobotSpec, index: int, impratio: float, patches: bool,
               pairs: list[tuple[str, list[float]]], files: dict[str, mujoco.MjSpec] | None = None) -> float:
    """Attach robot `index` under `<name>/` at its start pose; collect its floor pairs; return the
    impratio it needs."""
    robot = load_robot(placement, files)
    look.paint(robot, index)
    look.add_chase_camera(robot)
    if patches:
        _let_wheels_touch_patches(robot)
    prefix = f"{placement.name}/"
    rtype = get_robot_type(placement.robot_type)
    wheels = rtype.floor_pairs(robot)
    # the roller model has none: its rollers touch the floor themselves
    pairs += [(prefix + g.name, _numeric(robot, "omni_pair_friction")) for g in wheels]
    need = robot_impratio(robot, impratio)  # read before attaching: attach moves the robot's elements
    x, y, yaw = placement.pose
    base = group.worldbody.add_body(name=prefix, pos=[x, y, 0.0], quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    base.add_freejoint(name=f"{prefix}root")
    group.attach(robot, prefix=prefix, frame=base.add_frame())
    return need


EMPTY_PREFIX = "Attaching a spec with an empty prefix"


@contextlib.contextmanager
def _quiet_empty_prefix() -> Iterator[None]:
    """Silence MuJoCo's one warning about an attach without a prefix (MuJoCo would print it and
    append it to MUJOCO_LOG.TXT in the working directory); every other warning is passed on."""
    before = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if not message.startswith(EMPTY_PREFIX):
            warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)

    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(before)


def _overview_height(robots: Sequence[RobotSpec]) -> float:
    """Height of the top camera: the start formation's extent fills about half the view (fovy 45°)."""
    xs, ys = [r.pose[0] for r in robots], [r.pose[1] for r in robots]
    spread = max(max(xs) - min(xs), max(ys) - min(ys), 0.5) if robots else 1.0
    return 2.0 * spread / (2 * math.tan(math.radians(22.5)))


def robot_impratio(robot: mujoco.MjSpec, default: float) -> float:
    """The impratio a robot file states its contacts need, else `default`.

    impratio hardens friction against the normal direction to suppress creep of isotropic tyres
    (docs/mjcf-modeling.md §1). The fast omni wheel's anisotropic pair gains nothing from it: its
    rim-direction friction rows already get R = R_normal / impratio * (0.005 / 0.8)^2 from the
    elliptic cone's scaling (25 600 times harder than an isotropic tyre's), and its roller
    direction is meant to slide. impratio 10 there only makes the Newton solver take 3-6
    iterations per step instead of 1 (docs/performance.md).
    """
    element = robot.numeric("arena_impratio")
    return default if element is None else float(element.data[0])


def _let_wheels_touch_patches(robot: mujoco.MjSpec) -> None:
    """Driven and passive wheels (and rollers) get the patch bit; casters and chassis do not."""
    for geom in robot.geoms:
        if geom.name == "caster" or geom.contype != 0:
            continue
        if geom.conaffinity != 0:
            geom.conaffinity = geom.conaffinity | PATCH_BIT


def compile_scene(root: mujoco.MjSpec) -> mujoco.MjModel:
    with warnings.catch_warnings():  # the bindings repeat the empty-prefix warning at compile
        warnings.filterwarnings("ignore", message=EMPTY_PREFIX)
        return root.compile()


def scene_xml(root: mujoco.MjSpec) -> str:
    """The composed scene as MJCF text (MuJoCo's writer; `formation-mj export`)."""
    with _quiet_empty_prefix(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=EMPTY_PREFIX)
        return root.to_xml()


def _numeric(robot: mujoco.MjSpec, name: str) -> list[float]:
    element = robot.numeric(name)
    if element is None:
        raise ValueError(f"robot file {robot.modelname!r} lacks <custom><numeric name={name!r}>")
    return [float(x) for x in element.data]
