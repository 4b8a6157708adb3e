"""Scenario files: TOML -> validated, frozen dataclasses. Scenario files are data, never code.

Two steps: `parse_structure` (TOML data -> a typed `Scenario`, structural errors) and `validate`
(against the registries: laws, gains, the reference type; it builds the reference once).

Every problem raises `ScenarioError` with the file, the key path and what was expected; the CLI
turns it into exit status 2. See README "Writing a scenario" for the format.
"""

from __future__ import annotations

import copy
import hashlib
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from formation_mj.budget import check_robot_count, check_run
from formation_mj.control.laws.external import EXTERNAL
from formation_mj.control.reference import Reference
from formation_mj.paths import check_name, sanitise_name
from formation_mj.resources import scenario_path
from formation_mj.robots.file_robot import FileRobot
from formation_mj.robots.types import ROBOT_TYPES
from formation_mj.scenario.checks import check_changes_distinct, check_reference_in_arena, check_slot
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import (
    angle_keys,
    check_depth,
    check_keys,
    get_angle,
    get_bool,
    get_float,
    get_int,
    get_pose,
    get_str,
    get_table,
    get_vector,
    join,
    require_table,
    table_array,
)
from formation_mj.scenario.file_robots import DEFINITION, DEFINITIONS, FILE_KEYS, parse_definitions, robot_file_of
from formation_mj.scenario.filter_spec import FilterSpec, parse_filter, set_filter
from formation_mj.scenario.options import Options, parse_options

if TYPE_CHECKING:
    from formation_mj.registry import Registry
    from formation_mj.robots.robot_type import RobotType

PLANTS = ("mujoco", "nominal")
VIRTUAL_LEADER = "virtual"
CONTROL_PERIOD_S = 1e-2  # the control period of a scenario that does not give one [s]


@dataclass(frozen=True)
class Limits:
    """Command limits applied before the drive layer (counted as input saturation)."""

    a_max: float = math.inf
    beta_max: float = math.inf
    v_max: float = math.inf
    omega_max: float = math.inf


@dataclass(frozen=True)
class RobotSpec:
    name: str
    robot_type: str
    preset: str
    pose: tuple[float, float, float]
    controller: str
    follows: str | None = None
    l_d: float = 0.0
    psi_d: float = 0.0
    fidelity: str = "fast"
    gains: Mapping[str, Any] = field(default_factory=dict)
    limits: Limits = Limits()
    drive: Mapping[str, Any] = field(default_factory=dict)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # initial (u, w, omega), body frame
    reference: Mapping[str, Any] | None = None  # a leader's own reference table (else the scenario's)
    robot_file: FileRobot | None = None  # a robot from its own MJCF/URDF file (robots/file_robot.py)

    @property
    def role(self) -> str:
        return "leader" if self.follows is None else "follower"


@dataclass(frozen=True)
class FormationChange:
    """From `t` on, robot `robot` holds (l_d, psi_d)."""

    t: float
    robot: str
    l_d: float
    psi_d: float


@dataclass(frozen=True)
class ObstacleSpec:
    name: str
    shape: str
    pos: tuple[float, float]
    radius: float = 0.0
    half_size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    height: float = 0.3

    @property
    def footprint_radius(self) -> float:
        """The radius of the circle around the footprint (a box's corners)."""
        return self.radius if self.shape == "cylinder" else math.hypot(self.half_size[0], self.half_size[1])

    def gap(self, xy: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Signed distance (m) of points `xy` (..., 2) from the footprint: the circle, or the
        rotated rectangle of a box (negative inside). The box's own shape, not the circle around it,
        so that a robot beside a long wall is not taken to be inside it."""
        d = np.asarray(xy, float) - np.asarray(self.pos, float)
        if self.shape == "cylinder":
            return np.linalg.norm(d, axis=-1) - self.radius
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)
        q = np.abs(local) - np.asarray(self.half_size[:2], float)
        return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(np.max(q, axis=-1), 0.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    robots: tuple[RobotSpec, ...]
    reference: Mapping[str, Any] | None
    duration: float = 20.0
    timestep: float = 1e-3
    control_period: float = CONTROL_PERIOD_S
    metrics_from: float = 0.0
    seed: int = 0
    plant: str = "mujoco"
    description: str = ""
    arena_half_size: tuple[float, float] = (10.0, 10.0)
    walls: bool = False
    controllers: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    formation_changes: tuple[FormationChange, ...] = ()
    obstacles: tuple[ObstacleSpec, ...] = ()
    options: Options = field(default_factory=Options)  # uncertainty, disturbances, sensors, communication, faults
    fail_on_collision: bool = False  # [safety]: a run whose robots touch exits 4 (unless expected)
    expected_contact: str | None = None  # [safety]: why contact is the point of this scenario
    safety_filter: FilterSpec | None = None  # [safety] filter: the commands pass a safety filter
    allow_unstable_gains: str | None = None  # why this study runs gains outside the ranges their laws' proofs need
    source: str = "<scenario>"
    text: str = ""
    # the `[reference]` table built, once, by `validate` (what the loop and the laws get)
    leader_reference: Reference | None = field(default=None, compare=False, repr=False)
    # each leader's own `reference` table built by `validate`, by robot name
    robot_references: Mapping[str, Reference] = field(default_factory=dict, compare=False, repr=False)
    # the validated TOML data (after `--controller` and sweep overrides): what `effective_data`
    # starts from, so the effective scenario.toml keeps the author's own keys (degrees, offsets)
    data: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def leader(self) -> RobotSpec | None:
        """The robot that leads: the one on the scenario's `[reference]` (no `follows`, a law that is
        not `external`, no reference of its own), else the first with a law and no `follows`, else
        the first without `follows`. Its reference is the run's `reference`."""
        heads = [r for r in self.robots if r.follows is None]
        laws = [r for r in heads if r.controller != EXTERNAL]
        return next((r for r in laws if r.reference is None), next(iter(laws + heads), None))

    def robot(self, name: str) -> RobotSpec:
        return next(r for r in self.robots if r.name == name)

    @property
    def digest(self) -> str:
        """SHA-256 of the scenario text (provenance)."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    def gains_for(self, robot: RobotSpec) -> dict[str, Any]:
        """The scenario's gains for a robot's law: `[controllers.<law>]` then the robot's own `gains`."""
        return {**self.controllers.get(robot.controller, {}), **robot.gains}


OPTION_KEYS = ["uncertainty", "disturbances", "sensors", "communication", "faults", "leader_failure", "start_jitter"]
TOP_KEYS = [
    "name", "description", "seed", "duration_s", "timestep_s", "control_period_s", "metrics_from_s", "plant",
    "arena", "reference", "robots", DEFINITIONS, "controllers", "formation_changes", "obstacles", "safety",
    "allow_unstable_gains", *OPTION_KEYS,
]
ROBOT_KEYS = [
    "name", "type", "preset", "fidelity", "pose", "pose_deg", "controller", "follows", "l_d", *angle_keys("psi_d"),
    "offset", "gains", "limits", "drive", "velocity", "reference", DEFINITION,
]


def load_scenario(path: str | Path, *, controllers: Mapping[str, str] | None = None,
                  safety_filter: str | None = None) -> Scenario:
    """Read and validate a scenario file.

    Args:
        controllers: role (`leader` / `follower`) -> law name, replacing the file's choice for
            every robot of that role (the CLI's `--controller follower=apf`).
        safety_filter: `[safety] filter.type` to run with (`--safety-filter cbf`, or `none`: off).
    """
    p = scenario_path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError("file not found", file=str(p)) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory, not a scenario file", file=str(p)) from None
    except OSError as exc:
        raise ScenarioError(f"cannot read file: {exc.strerror}", file=str(p)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("not a UTF-8 text file (binary?)", file=str(p)) from None
    if "\x00" in text:
        raise ScenarioError("not a text file (contains NUL bytes)", file=str(p))
    if not text.strip():
        raise ScenarioError("file is empty", file=str(p))
    data = parse_toml(text, str(p))
    if controllers:
        set_controllers(data, controllers)
    if safety_filter is not None:
        set_filter(data, safety_filter)
    try:
        return parse_scenario(data, name=p.stem, source=str(p), text=text)
    except ScenarioError as exc:
        raise exc.with_file(str(p)) from None


def parse_toml(text: str, file: str) -> dict[str, Any]:
    """TOML text -> data, every parser failure a ScenarioError (syntax, nesting, huge integers)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"TOML syntax error: {exc}", file=file) from None
    except RecursionError:
        raise ScenarioError("arrays or tables nested too deeply for the TOML parser: expected a flat scenario",
                            file=file) from None
    except ValueError:  # Python's limit on the digits of an integer (4300)
        raise ScenarioError("an integer of thousands of digits: expected an ordinary number", file=file) from None
    try:
        check_depth(data)
    except ScenarioError as exc:
        raise exc.with_file(file) from None
    return data


def set_controllers(data: dict[str, Any], controllers: Mapping[str, str]) -> None:
    """Replace the law of every robot of a role in a raw scenario mapping (robots driven by the
    caller, `external`, keep theirs)."""
    for role in controllers:
        if role not in ("leader", "follower"):
            raise ScenarioError(f"unknown role {role!r}; expected leader or follower", "--controller")
    for robot in data.get("robots", []) if isinstance(data.get("robots"), list) else []:
        if isinstance(robot, dict) and robot.get("controller") != EXTERNAL:
            role = "follower" if "follows" in robot else "leader"
            if role in controllers:
                robot["controller"] = controllers[role]


def parse_scenario(data: Mapping[str, Any], *, name: str = "scenario", source: str = "<scenario>", text: str = "") -> Scenario:
    """Parse a scenario given as a mapping (the TOML document, or built in Python), then validate it
    against the registries (`validate`)."""
    return validate(parse_structure(data, name=name, source=source, text=text))


def parse_structure(data: Mapping[str, Any], *, name: str = "scenario", source: str = "<scenario>",
                    text: str = "") -> Scenario:
    """TOML data -> a typed `Scenario`: keys, types, ranges and the robots' relations, every error
    with its key path. Laws, gains and the reference type are `validate`'s (its reference is None)."""
    data = require_table(data, "")
    check_depth(data)
    check_keys(data, TOP_KEYS, "")
    timestep, period, duration, metrics_from = _parse_times(data)
    arena = get_table(data, "arena", "", {})
    check_keys(arena, ["half_size_m", "walls"], "arena")
    half = get_vector(arena, "half_size_m", "arena", 2, (10.0, 10.0))
    if min(half) <= 0:
        raise ScenarioError("expected two positive numbers", "arena.half_size_m")
    controllers = get_table(data, "controllers", "", {})
    for law, table in controllers.items():
        require_table(table, join("controllers", law))
    allow_unstable = get_str(data, "allow_unstable_gains", "", None)
    if allow_unstable is not None and not allow_unstable.strip():
        raise ScenarioError("expected the reason this study runs gains outside their stable range", "allow_unstable_gains")
    robots_raw = data.get("robots")
    if not isinstance(robots_raw, list) or not robots_raw:
        raise ScenarioError("expected an array of robot tables ([[robots]]) with at least one robot", "robots")
    check_robot_count(len(robots_raw))
    check_run(duration, timestep, period, len(robots_raw))
    base = Path(source).parent if source != "<scenario>" else Path.cwd()  # file robots' files are relative to it
    definitions = parse_definitions(data, base)  # each loaded once, shared by its robots
    robots = [_parse_robot(r, f"robots[{i}]", ROBOT_TYPES, base, definitions) for i, r in enumerate(robots_raw)]
    reference = _check_relations(robots, data.get("reference"))
    names = [r.name for r in robots]
    changes = _parse_changes(data.get("formation_changes", []), names, robots)
    obstacles = _parse_obstacles(data.get("obstacles", []))
    _check_distances(robots, changes, obstacles, (half[0], half[1]))
    options = parse_options({k: data[k] for k in OPTION_KEYS if k in data}, names)
    safety = get_table(data, "safety", "", {})
    check_keys(safety, ["fail_on_collision", "expected_contact", "filter"], "safety")
    spec = parse_filter(safety["filter"], names, [o.name for o in obstacles]) if "filter" in safety else None
    expected = get_str(safety, "expected_contact", "safety", None)
    if expected is not None and not expected.strip():
        raise ScenarioError("expected a non-empty reason (why contact is the point of this scenario)",
                            "safety.expected_contact")
    return Scenario(
        name=check_name(get_str(data, "name", ""), "name") if "name" in data else sanitise_name(name),
        description=get_str(data, "description", "", ""), robots=tuple(robots), reference=reference,
        duration=duration, timestep=timestep, control_period=period, metrics_from=metrics_from,
        seed=get_int(data, "seed", "", 0, minimum=0), plant=get_str(data, "plant", "", "mujoco", choices=PLANTS),
        arena_half_size=(half[0], half[1]), walls=get_bool(arena, "walls", "arena", False),
        controllers={k: dict(v) for k, v in controllers.items()}, formation_changes=changes, obstacles=obstacles,
        options=options, fail_on_collision=get_bool(safety, "fail_on_collision", "safety", False),
        expected_contact=expected, safety_filter=spec, allow_unstable_gains=allow_unstable, source=source, text=text,
        data=copy.deepcopy(dict(data)),
    )


def validate(sc: Scenario) -> Scenario:
    """Check a parsed scenario against the registries and build its reference (once: the runner
    uses `Scenario.leader_reference`).

    The reference type and its keys, then each robot's law (known, its role, its robot types, the
    control period), the gains (known names, the law's declared ranges), and the laws of `[controllers]` tables.
    """
    from formation_mj.scenario.profiles import build_reference

    built = None
    if sc.reference is not None:
        start = sc.leader.pose if sc.leader is not None else (0.0, 0.0, 0.0)
        built = build_reference(sc.reference, path="reference", start_pose=start, duration=sc.duration)
        check_reference_in_arena(built, sc.reference, sc.duration, sc.control_period, sc.arena_half_size)
    own = {}
    for i, r in enumerate(sc.robots):
        if r.reference is not None:
            own[r.name] = build_reference(r.reference, path=f"robots[{i}].reference", start_pose=r.pose,
                                          duration=sc.duration)
            check_reference_in_arena(own[r.name], r.reference, sc.duration, sc.control_period, sc.arena_half_size)
    for i, r in enumerate(sc.robots):
        _check_law(sc, i, r)
    for law in sc.controllers:
        _law(law, join("controllers", law))
    return replace(sc, leader_reference=built, robot_references=own)


def _law(name: str, key: str) -> Any:
    """The registered law `name`; unknown is an error at `key`."""
    from formation_mj.control.controllers import get_controller

    try:
        return get_controller(name)
    except KeyError as exc:
        raise ScenarioError(str(exc.args[0]), key) from None


def _check_law(sc: Scenario, i: int, r: RobotSpec) -> None:
    """Robot i's law fits the robot (role, robot type), the scenario's control period, and every gain
    it is given is known and in range."""
    law = _law(r.controller, f"robots[{i}].controller")
    if law.role not in (r.role, "any"):
        raise ScenarioError(f"{r.controller!r} is a {law.role} law but this robot is a {r.role}", f"robots[{i}].controller")
    kind = ROBOT_TYPES[r.robot_type].kind
    reason = law.unsupported(r.name, r.robot_type, kind) or law.period_unsupported(r.name, sc.control_period)
    if reason is not None:
        raise ScenarioError(reason, f"robots[{i}].controller")
    merged = sc.gains_for(r)
    for key in merged:
        if key not in law.defaults:
            raise ScenarioError(f"unknown gain for {r.controller}; expected one of {', '.join(sorted(law.defaults))}",
                                _gain_key(i, r, key))
    _check_gains(law, merged, i, r, sc.allow_unstable_gains, sc.control_period)


def _parse_times(data: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """(timestep_s, control_period_s, duration_s, metrics_from_s), the period a whole number of steps."""
    timestep = get_float(data, "timestep_s", "", 1e-3, positive=True)
    period = get_float(data, "control_period_s", "", CONTROL_PERIOD_S, positive=True)
    ratio = period / timestep
    if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ScenarioError(f"must be a whole multiple of timestep_s = {timestep}, got {period}", "control_period_s")
    duration = get_float(data, "duration_s", "", 20.0, positive=True)
    metrics_from = get_float(data, "metrics_from_s", "", 0.0, non_negative=True)
    if metrics_from >= duration:
        raise ScenarioError(f"must be less than duration_s = {duration}", "metrics_from_s")
    return timestep, period, duration, metrics_from


def _check_relations(robots: list[RobotSpec], reference: Any) -> Mapping[str, Any] | None:
    """Unique names, at most one leader on the reference, `follows` naming robots without cycles, and a `[reference]`
    table where a leader (or the virtual leader) needs one. Returns that table."""
    index = _unique([r.name for r in robots], "duplicate robot name", "robots[{}].name")
    # robots without `follows` lead: each on its own `reference`, at most one on the scenario's,
    # and any number on the caller's commands (`external`)
    leaders = [i for i, r in enumerate(robots) if r.follows is None and r.controller != EXTERNAL and r.reference is None]
    if len(leaders) > 1:
        raise ScenarioError("only one robot may lead on the scenario's [reference]; expected `follows`, a `reference` "
                            "table of its own, or controller = \"external\"", f"robots[{leaders[1]}].follows")
    for i, r in enumerate(robots):
        if r.reference is not None and r.follows is not None:
            raise ScenarioError("only a leader (a robot without `follows`) tracks a reference of its own",
                                f"robots[{i}].reference")
    if reference is not None:
        require_table(reference, "reference")
    needs_reference = bool(leaders) or any(r.follows == VIRTUAL_LEADER for r in robots)
    if needs_reference and reference is None:
        raise ScenarioError("missing required table: the leader needs a reference", "reference")
    for i, r in enumerate(robots):
        if r.follows is not None and r.follows != VIRTUAL_LEADER and r.follows not in index:
            raise ScenarioError(f"no robot named {r.follows!r}", f"robots[{i}].follows")
        if r.follows == r.name:
            raise ScenarioError("a robot cannot follow itself", f"robots[{i}].follows")
    _check_acyclic(robots)
    return reference


def _parse_robot(raw: Any, path: str, robot_types: Registry[RobotType], base: Path,
                 definitions: Mapping[str, FileRobot]) -> RobotSpec:
    r = require_table(raw, path)
    check_keys(r, [*ROBOT_KEYS, *FILE_KEYS], path)
    name = check_name(get_str(r, "name", path), join(path, "name"))
    if name == VIRTUAL_LEADER:
        raise ScenarioError(f"{VIRTUAL_LEADER!r} is reserved for the virtual leader; expected another name",
                            join(path, "name"))
    robot_file = robot_file_of(r, path, base, definitions)
    rtype = robot_file.type_name if robot_file else get_str(r, "type", path, choices=tuple(robot_types))
    preset = get_str(r, "preset", path, "default", choices=tuple(robot_types[rtype].presets))
    fidelity = get_str(r, "fidelity", path, "fast", choices=robot_types[rtype].fidelities) if robot_file is None else ""
    pose = get_pose(r, "pose", path)
    follows = get_str(r, "follows", path, None)
    l_d = psi_d = 0.0
    if follows is not None:
        if "offset" in r:
            if "l_d" in r or "psi_d" in r or "psi_d_deg" in r:
                raise ScenarioError("give either offset or l_d/psi_d, not both", join(path, "offset"))
            ox, oy = get_vector(r, "offset", path, 2)
            l_d, psi_d = math.hypot(ox, oy), math.atan2(oy, ox)
        else:
            l_d = get_float(r, "l_d", path, non_negative=True)
            psi_d = get_angle(r, "psi_d", path)
        check_slot(l_d, follows != VIRTUAL_LEADER, join(path, "offset" if "offset" in r else "l_d"))
    else:
        for key in ("l_d", "psi_d", "psi_d_deg", "offset"):
            if key in r:
                raise ScenarioError("only followers (robots with `follows`) have a formation slot", join(path, key))
    limits_raw = get_table(r, "limits", path, {})
    check_keys(limits_raw, ["a_max", "beta_max", "v_max", "omega_max"], join(path, "limits"))
    limits = Limits(**{k: get_float(limits_raw, k, join(path, "limits"), positive=True) for k in limits_raw})
    drive = get_table(r, "drive", path, {})
    dpath = join(path, "drive")
    check_keys(drive, ["k_v", "k_omega", "k_lateral", "k_i", "k_slip", "slip_deadband", "acceleration"], dpath)
    drive_gains: dict[str, Any] = {k: get_float(drive, k, dpath, positive=True) for k in ("k_v", "k_omega", "k_lateral")
                                   if k in drive}
    drive_gains.update({k: get_float(drive, k, dpath, non_negative=True) for k in ("k_i", "k_slip", "slip_deadband")
                        if k in drive})
    if "acceleration" in drive:
        from formation_mj.robots.drive import ACCELERATION_POLICIES

        drive_gains["acceleration"] = get_str(drive, "acceleration", dpath, choices=ACCELERATION_POLICIES)
    velocity = get_vector(r, "velocity", path, None, (0.0, 0.0))
    if len(velocity) not in (2, 3) or (len(velocity) == 3 and not robot_types[rtype].holonomic):
        raise ScenarioError("expected [v, omega] (or [u, w, omega] for a holonomic robot)", join(path, "velocity"))
    velocity = (velocity[0], 0.0, velocity[1]) if len(velocity) == 2 else (velocity[0], velocity[1], velocity[2])
    reference = dict(get_table(r, "reference", path)) if "reference" in r else None
    return RobotSpec(
        name=name, robot_type=rtype, preset=preset, pose=pose, controller=get_str(r, "controller", path),
        follows=follows, l_d=l_d, psi_d=psi_d, fidelity=fidelity, gains=dict(get_table(r, "gains", path, {})),
        limits=limits, drive=drive_gains, velocity=velocity, reference=reference, robot_file=robot_file,
    )


def _check_distances(robots: list[RobotSpec], changes: tuple[FormationChange, ...], obstacles: tuple[ObstacleSpec, ...],
                     half: tuple[float, float]) -> None:
    """Distances larger than the arena are unit mistakes: a formation slot farther than the arena's
    diagonal, a robot or obstacle centred outside it (checked before anything is composed)."""
    hx, hy = half
    diagonal = 2.0 * math.hypot(hx, hy)
    for i, r in enumerate(robots):
        if abs(r.pose[0]) > hx or abs(r.pose[1]) > hy:
            raise ScenarioError(f"({r.pose[0]:g}, {r.pose[1]:g}) m is outside the arena: expected |x| <= {hx:g} and "
                                f"|y| <= {hy:g} (arena.half_size_m)", f"robots[{i}].pose")
        if r.l_d > diagonal:
            raise ScenarioError(f"{r.l_d:g} m is longer than the arena's diagonal: expected at most {diagonal:g} m",
                                f"robots[{i}].l_d")
    for i, c in enumerate(changes):
        if c.l_d > diagonal:
            raise ScenarioError(f"{c.l_d:g} m is longer than the arena's diagonal: expected at most {diagonal:g} m",
                                f"formation_changes[{i}].l_d")
    for i, o in enumerate(obstacles):
        if abs(o.pos[0]) > hx or abs(o.pos[1]) > hy or o.footprint_radius > diagonal:
            raise ScenarioError(f"an obstacle at ({o.pos[0]:g}, {o.pos[1]:g}) m of size {o.footprint_radius:g} m does "
                                f"not fit the arena: expected its centre within +-{hx:g} x +-{hy:g} m", f"obstacles[{i}]")


def _gain_key(i: int, r: RobotSpec, key: str) -> str:
    return f"robots[{i}].gains.{key}" if key in r.gains else f"controllers.{r.controller}.{key}"


def _check_gains(law: Any, gains: Mapping[str, Any], i: int, r: RobotSpec, allow_unstable: str | None,
                 period: float) -> None:
    """The law's declared gain ranges (control/gains.py); out of range passes only with the opt-out."""
    from formation_mj.control.gains import GainError, check_gains

    def fail(err: GainError) -> None:
        if err.unstable and allow_unstable is not None:
            return
        hint = '; a study of instability sets allow_unstable_gains = "why"' if err.unstable else ""
        raise ScenarioError(err.message + hint, _gain_key(i, r, err.key))

    check_gains(law.name, law.gain_ranges, gains, law.defaults, fail, period)


def _unique(names: list[str], what: str, key: str) -> dict[str, int]:
    """name -> index; the first repeat is an error at `key` (formatted with its index)."""
    index: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in index:
            raise ScenarioError(f"{what} {n!r}", key.format(i))
        index[n] = i
    return index


def _check_acyclic(robots: list[RobotSpec]) -> None:
    """No follower chain closes on itself; each robot is walked once (linear in the robot count)."""
    by_name = {r.name: i for i, r in enumerate(robots)}
    done: set[int] = set()  # robots whose chain is known to end at a leader
    for i in range(len(robots)):
        chain, cur = [], i
        on_chain: set[int] = set()
        while cur not in done:
            if cur in on_chain:
                raise ScenarioError("robots follow each other in a cycle", f"robots[{i}].follows")
            on_chain.add(cur)
            chain.append(cur)
            follows = robots[cur].follows
            if follows is None or follows not in by_name:
                break
            cur = by_name[follows]
        done.update(chain)


def _parse_changes(raw: Any, names: list[str], robots: list[RobotSpec]) -> tuple[FormationChange, ...]:
    out = []
    for _, path, c in table_array(raw, "formation_changes"):
        check_keys(c, ["t_s", "robot", "l_d", *angle_keys("psi_d")], path)
        robot = get_str(c, "robot", path)
        if robot not in names or robots[names.index(robot)].follows is None:
            raise ScenarioError(f"no follower named {robot!r}", join(path, "robot"))
        out.append(FormationChange(get_float(c, "t_s", path, non_negative=True), robot,
                                   get_float(c, "l_d", path, positive=True), get_angle(c, "psi_d", path)))
    check_changes_distinct([(c.robot, c.t) for c in out], "formation_changes")
    return tuple(sorted(out, key=lambda c: c.t))


def _parse_obstacles(raw: Any) -> tuple[ObstacleSpec, ...]:
    out = []
    for i, path, o in table_array(raw, "obstacles"):
        check_keys(o, ["name", "shape", "pos", "radius", "half_size", *angle_keys("yaw"), "height"], path)
        shape = get_str(o, "shape", path, "cylinder", choices=("cylinder", "box"))
        name = check_name(get_str(o, "name", path, f"obstacle_{i}"), join(path, "name"))
        pos = get_vector(o, "pos", path, 2)
        height = get_float(o, "height", path, 0.3, positive=True)
        if shape == "cylinder":
            out.append(ObstacleSpec(name, shape, (pos[0], pos[1]), radius=get_float(o, "radius", path, positive=True),
                                    height=height))
        else:
            hs = get_vector(o, "half_size", path, 2)
            if min(hs) <= 0:
                raise ScenarioError("expected two positive numbers", join(path, "half_size"))
            out.append(ObstacleSpec(name, shape, (pos[0], pos[1]), half_size=(hs[0], hs[1], height / 2),
                                    yaw=get_angle(o, "yaw", path, 0.0), height=height))
    _unique([o.name for o in out], "duplicate obstacle name", "obstacles[{}].name")
    return tuple(out)
