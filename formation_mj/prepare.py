"""A scenario made ready to run: the scene composed and compiled, the robots' parameters read
from the compiled model, the start checked, each robot's law and drive built, and its plant."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from formation_mj.budget import check_run
from formation_mj.control.base import FormationSlot, Obstacle, batch_law
from formation_mj.control.controllers import get_controller
from formation_mj.control.laws.external import External, command_width
from formation_mj.control.reference import Reference
from formation_mj.params import RobotParams
from formation_mj.robots.drive import DriveGains
from formation_mj.robots.model_actuation import drive_class, refusal
from formation_mj.robots.read_params import read_all_params
from formation_mj.robots.types import get_robot_type
from formation_mj.safety import Bodies, bodies_of
from formation_mj.scenario.checks import check_reference_speed
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import Scenario, load_scenario
from formation_mj.scene.builder import ArenaSpec, compile_scene, compose
from formation_mj.sim.groups import Robot
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.sim.nominal_skid import skid_factors
from formation_mj.sim.perturb import chassis_inertials
from formation_mj.sim.start import jittered_poses, start_problem
from formation_mj.sim.world import World


@dataclass
class Prepared:
    """A scenario turned into a compiled scene, nominal parameters and a reference."""

    scenario: Scenario
    spec: mujoco.MjSpec  # the composed scene (formation-mj export writes it)
    model: mujoco.MjModel
    params: list[RobotParams]
    reference: Reference | None  # the scenario's, built by validation


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _compile(scenario: Scenario) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    try:
        root = compose(
            scenario.robots,
            scenario.obstacles,
            ArenaSpec(half_size=scenario.arena_half_size, walls=scenario.walls, timestep=scenario.timestep),
            scenario.options.floor_patches,
        )
        return root, compile_scene(root)
    except (ValueError, KeyError) as exc:
        raise ScenarioError(f"the scene does not compile: {exc}", "robots", scenario.source) from None


def prepare(scenario: Scenario) -> Prepared:
    """Compose and compile the scene, read nominal parameters, check the start is feasible.

    With `[start_jitter]` the returned `Prepared.scenario` carries the jittered start poses (the
    scene is composed again at them); the leader's reference (built by `validate` from the printed
    pose) is the same object."""
    root, model = _compile(scenario)
    params = read_all_params(model, [(r.name, r.robot_type) for r in scenario.robots])
    _check_start(scenario, params)
    _check_against_robots(scenario, params)
    if scenario.options.start_jitter is not None:
        poses = jittered_poses(scenario, [p.body_radius for p in params])
        scenario = replace(scenario, robots=tuple(replace(r, pose=p) for r, p in zip(scenario.robots, poses, strict=True)))
        root, model = _compile(scenario)
    return Prepared(scenario, root, model, params, scenario.leader_reference)


def _check_start(scenario: Scenario, params: list[RobotParams]) -> None:
    problem = start_problem(scenario, [r.pose for r in scenario.robots], [p.body_radius for p in params])
    if problem is not None:
        raise ScenarioError(problem[1], f"robots[{problem[0]}].pose", scenario.source)


def _check_against_robots(scenario: Scenario, params: list[RobotParams]) -> None:
    """Values bounded by each robot's own limits: a start speed the motors cannot reach (their
    no-load speed at the wheel rim, and the yaw rate that speed gives at the nearest driven wheel),
    and motor faults on wheels the robot does not have."""
    for i, (r, p) in enumerate(zip(scenario.robots, params, strict=True)):
        v_max = p.motor.no_load_speed * p.wheel_radius
        u, w, omega = r.velocity
        if math.hypot(u, w) > v_max:
            raise ScenarioError(f"start speed {math.hypot(u, w):g} m/s is above the no-load speed of robot {r.name!r}: "
                                f"expected at most {v_max:.3g} m/s", f"robots[{i}].velocity", scenario.source)
        lever = float(np.min(np.hypot(p.wheel_positions[:, 0], p.wheel_positions[:, 1])))
        if lever > 0 and abs(omega) > v_max / lever:
            raise ScenarioError(f"start yaw rate {omega:g} rad/s is above the no-load limit of robot {r.name!r}: expected at "
                                f"most {v_max / lever:.3g} rad/s", f"robots[{i}].velocity", scenario.source)
    rims = [(p.motor.no_load_speed * p.wheel_radius, r.name) for r, p in zip(scenario.robots, params, strict=True)]
    own = [(scenario.robot_references[r.name], r.reference) for r in scenario.robots if r.name in scenario.robot_references]
    for ref, table in [(scenario.leader_reference, scenario.reference), *own]:
        if ref is not None:
            try:
                check_reference_speed(ref, table, scenario.duration, *min(rims))
            except ScenarioError as exc:
                raise exc.with_file(scenario.source) from None
    index = {r.name: i for i, r in enumerate(scenario.robots)}
    for k, f in enumerate(scenario.options.faults):
        n = params[index[f.robot]].n_wheels
        if f.wheel >= n:
            raise ScenarioError(f"robot {f.robot!r} has driven wheels 0..{n - 1}, not {f.wheel}",
                                f"faults.motor[{k}].wheel", scenario.source)


def build_robots(scenario: Scenario, params: list[RobotParams]) -> list[Robot]:
    robots = []
    obstacles = tuple(obstacles_for_laws(scenario))
    for i, (spec, p) in enumerate(zip(scenario.robots, params, strict=True)):
        law_cls = get_controller(spec.controller)
        try:
            law = law_cls(p, scenario.gains_for(spec), control_period=scenario.control_period)
            law.check(obstacles)
        except (KeyError, ValueError, TypeError) as exc:
            msg = exc.args[0] if exc.args else type(exc).__name__
            raise ScenarioError(f"{spec.controller}: {msg}", f"robots[{i}].controller", scenario.source) from None
        robot_type = get_robot_type(spec.robot_type)
        if isinstance(law, External) and not robot_type.accepts(law.gains["command"], command_width(law), p.n_wheels):
            raise ScenarioError(f"the drive of robot type {spec.robot_type} does not take {law.gains['command']} commands",
                                f"robots[{i}].gains.command", scenario.source)
        # a law's kind is its block's (set up from its members); only robots on their own actuators ask
        why = refusal(p, batch_law([law]).command_kind) if p.actuators is not None else None
        if why is not None:
            raise ScenarioError(f"law {spec.controller!r} cannot drive robot {spec.name!r}: {why}",
                                f"robots[{i}].controller", scenario.source)
        drive = drive_class(robot_type.drive, p)(p, DriveGains(**spec.drive), control_period=scenario.control_period)
        slot = FormationSlot(spec.follows, spec.l_d, spec.psi_d) if spec.follows is not None else None
        robots.append(Robot(spec.name, p, law, drive, spec.limits, spec.follows, slot))
    return robots


def obstacles_for_laws(scenario: Scenario) -> list[Obstacle]:
    return [
        Obstacle(o.name, "disc" if o.shape == "cylinder" else "box", np.array(o.pos), o.radius, o.half_size[:2], o.yaw)
        for o in scenario.obstacles
    ]


def with_overrides(sc: Scenario, plant: str | None, seed: int | None, duration: float | None) -> Scenario:
    """The scenario with `run`'s plant, seed and duration overrides applied (None: the scenario's own)."""
    changes: dict[str, Any] = {}
    if plant is not None:
        if plant not in ("mujoco", "nominal"):
            raise ScenarioError(f"unknown plant {plant!r}; expected mujoco or nominal", "plant", sc.source)
        changes["plant"] = plant
    if seed is not None:
        changes["seed"] = int(seed)
    if duration is not None:
        if not duration > 0:
            raise ScenarioError("expected a positive duration", "duration_s", sc.source)
        changes["duration"] = float(duration)
        changes["metrics_from"] = min(sc.metrics_from, 0.5 * float(duration))
    return replace(sc, **changes)


def check_budget(sc: Scenario, rerun: bool) -> None:
    try:
        check_run(sc.duration, sc.timestep, sc.control_period, len(sc.robots), rerun=rerun,
                  diag_signals=sum(len(get_controller(r.controller).signals) for r in sc.robots))
    except ScenarioError as exc:
        raise exc.with_file(sc.source) from None


def make_plant(sc: Scenario, prep: Prepared, bodies: Bodies) -> MujocoPlant | NominalPlant:
    """The scenario's plant at its start poses and velocities."""
    if sc.plant == "mujoco":
        plant = MujocoPlant(prep.model, prep.params, bodies)
        plant.set_velocities([r.velocity for r in sc.robots])
        return plant
    return NominalPlant(prep.params, np.array([r.pose for r in prep.scenario.robots]), timestep=sc.timestep,
                        velocities=np.array([r.velocity for r in sc.robots]),
                        chassis=chassis_inertials(prep.model, prep.params), skid=skid_factors(sc.robots, prep.params))


def make_world(sc: Scenario, offset: int = 0) -> tuple[World, Prepared, Bodies]:
    """The scenario's world (robots, plant, reference, obstacles) with its first robot at batch row
    `offset`, and what was prepared for it."""
    prep = prepare(sc)
    bodies = bodies_of(prep.model, prep.params, [o.name for o in sc.obstacles])
    world = World(sc, build_robots(sc, prep.params), make_plant(sc, prep, bodies), prep.reference,
                  obstacles_for_laws(sc), offset=offset)
    return world, prep, bodies
