"""`run(scenario, ...)`: the one entry point that the CLI, the batch tools and the tests call, and
`run_worlds(scenarios)`, which steps many runs side by side as worlds of one loop (a run alone is
a batch of one world)."""

from __future__ import annotations

import functools
import math
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import formation_mj
from formation_mj import trajectory as layout
from formation_mj.budget import check_run
from formation_mj.control.base import FormationSlot, Obstacle
from formation_mj.control.reference import Reference
from formation_mj.control.registry import get_controller
from formation_mj.metrics import compute_metrics, extra_metrics, formation_metrics
from formation_mj.params import RobotParams
from formation_mj.record.files import atomic_write_text, write_json, write_npz
from formation_mj.record.video import VideoSpec
from formation_mj.robots.drive import DriveGains
from formation_mj.robots.params import read_all_params
from formation_mj.robots.types import get_robot_type
from formation_mj.safety import Bodies, annotate, bodies_of, contact_metrics
from formation_mj.scenario.effective import FILE_NAME as EFFECTIVE_FILE
from formation_mj.scenario.effective import effective_toml
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import Scenario, load_scenario
from formation_mj.scene.builder import ArenaSpec, compile_scene, compose
from formation_mj.sim.groups import Robot
from formation_mj.sim.loop import Loop, LoopResult
from formation_mj.sim.mujoco_plant import MujocoPlant, quiet_warnings
from formation_mj.sim.nominal import NominalPlant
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


@dataclass
class RunResult:
    scenario: Scenario
    status: str
    reason: str
    trajectory: dict[str, np.ndarray]
    metrics: dict[str, Any]
    model: mujoco.MjModel
    params: list[RobotParams]
    out: Path | None = None
    effective: str = ""  # the effective scenario as TOML (what ran: written as scenario.toml)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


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
        drive = get_robot_type(spec.robot_type).drive(p, DriveGains(**spec.drive), control_period=scenario.control_period)
        slot = FormationSlot(spec.follows, spec.l_d, spec.psi_d) if spec.follows is not None else None
        robots.append(Robot(spec.name, p, law, drive, spec.limits, spec.follows, slot))
    return robots


def obstacles_for_laws(scenario: Scenario) -> list[Obstacle]:
    return [
        Obstacle(o.name, "disc" if o.shape == "cylinder" else "box", np.array(o.pos), o.radius, o.half_size[:2], o.yaw)
        for o in scenario.obstacles
    ]


def run(
    scenario: Scenario | str | Path,
    *,
    plant: str | None = None,
    seed: int | None = None,
    duration: float | None = None,
    out: str | Path | None = None,
    rerun: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
    on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None,
    video: str | Path | None = None,
    video_spec: VideoSpec | None = None,
) -> RunResult:
    """Run a scenario headless and return its trajectory and metrics.

    Args:
        scenario: a `Scenario` or the path of a scenario file.
        plant: `mujoco` (physics) or `nominal` (the papers' own model); default: the scenario's.
        seed: overrides the scenario's seed; duration: overrides its duration [s].
        out: folder for `metrics.json`, `trajectory.npz` and the effective `scenario.toml` (written
            atomically).
        rerun: path of a rerun `.rrd` recording to write.
        progress: called with the simulated time after each control step.
        on_start: called with the plant before the first step (the live viewer attaches here).
        video: path of an mp4 to render the run into (`record.video`; MuJoCo must have been
            imported with an offscreen GL backend, see `video.select_backend`).
        video_spec: camera, frame size and rate of the video (default: top camera, 640 x 480, 30 fps).

    Raises:
        ScenarioError: the scenario is malformed (the run does not start).
    """
    sc = with_overrides(as_scenario(scenario), plant, seed, duration)
    _check_budget(sc, rerun is not None)
    res = _run_batch([sc], progress=progress, on_start=on_start)[0]
    if out is not None:
        res.out = write_outputs(res, out)
    if rerun is not None:
        write_rerun(res, rerun)
    if video is not None:
        from formation_mj.record.video import render_video

        render_video(video, res.trajectory, res.model, video_spec or VideoSpec())
    return res


def run_worlds(scenarios: Sequence[Scenario | str | Path], *, plant: str | None = None, duration: float | None = None,
               threads: int = 1, progress: Callable[[float], None] | None = None,
               on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None) -> list[RunResult]:
    """Run scenarios side by side as the worlds of one loop: one `RunResult` per scenario, each
    identical (bit for bit, timing aside) to the scenario run alone with `run`.

    Scenarios of one plant, control period and number of steps share a batch; any other
    difference (seed, start jitter, gains, laws, perturbations, noise, faults, obstacles) is
    the worlds' own. A world that fails stops alone and is reported with its reason.
    `threads`: physics threads per batch (MuJoCo releases the GIL; results do not depend on it).
    `on_start`: called with each world's plant before the first step.

    Raises:
        ScenarioError: a scenario is malformed (nothing runs).
    """
    scs = [with_overrides(as_scenario(s), plant, None, duration) for s in scenarios]
    for sc in scs:
        _check_budget(sc, False)
    batches: dict[tuple, list[int]] = {}
    for i, sc in enumerate(scs):
        batches.setdefault((sc.plant, sc.control_period, round(sc.duration / sc.control_period)), []).append(i)
    results: list[RunResult | None] = [None] * len(scs)
    for members in batches.values():
        batch = _run_batch([scs[i] for i in members], threads=threads, progress=progress, on_start=on_start)
        for i, res in zip(members, batch, strict=True):
            results[i] = res
    return results  # type: ignore[return-value]


def _run_batch(scs: Sequence[Scenario], *, threads: int = 1, progress: Callable[[float], None] | None = None,
               on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None) -> list[RunResult]:
    """One loop over the scenarios' worlds; worlds the loop interrupts (another world's law
    error stopped it) run again without the failed one, each alone when the law did not say
    which robot failed."""
    results: list[RunResult | None] = [None] * len(scs)
    pending, alone = list(range(len(scs))), False
    while pending:
        if alone and len(pending) > 1:
            for i in pending:
                results[i] = _run_batch([scs[i]], on_start=on_start)[0]
            break
        worlds, preps, offset = [], [], 0
        for i in pending:
            prep = prepare(scs[i])
            bodies = bodies_of(prep.model, prep.params, [o.name for o in scs[i].obstacles])
            world = World(scs[i], build_robots(scs[i], prep.params), _make_plant(scs[i], prep, bodies), prep.reference,
                          obstacles_for_laws(scs[i]), offset=offset)
            worlds.append(world)
            preps.append((prep, bodies))
            offset += len(world.robots)
        loop = Loop(worlds, progress=progress, threads=threads)
        for world in worlds if on_start is not None else ():
            on_start(world.plant)
        start = time.perf_counter()
        with quiet_warnings():
            outs = loop.run()
        wall = (time.perf_counter() - start) / len(worlds)  # each world's share of the loop's time
        again = []
        for i, world, out, (prep, bodies) in zip(pending, worlds, outs, preps, strict=True):
            if out.status == "interrupted":
                again.append(i)
            else:
                results[i] = _result(scs[i], out, world.robots, prep, bodies, wall)
        pending, alone = again, loop.rerun_alone
    return results  # type: ignore[return-value]


def _result(sc: Scenario, out: LoopResult, robots: list[Robot], prep: Prepared, bodies: Bodies,
            wall: float) -> RunResult:
    traj = dict(out.arrays)
    traj.update(robot_columns(sc, robots))
    annotate(traj, bodies, footprint_contacts=sc.plant == "nominal")
    return RunResult(sc, out.status, out.reason, traj, _run_metrics(sc, out.status, out.reason, traj, wall),
                     prep.model, prep.params, effective=effective_toml(sc))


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


def _check_budget(sc: Scenario, rerun: bool) -> None:
    try:
        check_run(sc.duration, sc.timestep, sc.control_period, len(sc.robots), rerun=rerun,
                  diag_signals=sum(len(get_controller(r.controller).signals) for r in sc.robots))
    except ScenarioError as exc:
        raise exc.with_file(sc.source) from None


def _make_plant(sc: Scenario, prep: Prepared, bodies: Bodies) -> MujocoPlant | NominalPlant:
    """The scenario's plant at its start poses and velocities."""
    if sc.plant == "mujoco":
        plant = MujocoPlant(prep.model, prep.params, bodies)
        plant.set_velocities([r.velocity for r in sc.robots])
        return plant
    return NominalPlant(prep.params, np.array([r.pose for r in prep.scenario.robots]), timestep=sc.timestep,
                        velocities=np.array([r.velocity for r in sc.robots]),
                        chassis=chassis_inertials(prep.model, prep.params))


def _run_metrics(sc: Scenario, status: str, reason: str, traj: dict[str, np.ndarray], wall: float) -> dict[str, Any]:
    """metrics.json of a finished run: per robot, the formation's, safety, timing and provenance."""
    sim_time = float(traj["t"][-1]) if len(traj["t"]) else 0.0
    names, roles = [r.name for r in sc.robots], [r.role for r in sc.robots]
    robot_metrics = compute_metrics(traj, roles, names, [r.controller for r in sc.robots], sc.metrics_from)
    extras = extra_metrics(traj, names, sc.metrics_from, limits=[r.limits for r in sc.robots])
    for name, extra in extras.items():
        robot_metrics[name].update(extra)
    safety = contact_metrics(traj, sc.expected_contact)
    return {
        "scenario": sc.name,
        "status": status,
        "collision": safety.pop("collision"),
        "reason": reason,
        "plant": sc.plant,
        "seed": sc.seed,
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else None,
        "robots": robot_metrics,
        "formation": formation_metrics(traj, sc.obstacles),
        **safety,
        "provenance": provenance(sc),
        "allow_unstable_gains": sc.allow_unstable_gains,  # the study's reason for gains outside their ranges
    }


def robot_columns(sc: Scenario, robots: list[Robot]) -> dict[str, np.ndarray]:
    """Per-robot descriptive columns stored with the trajectory (declared in formation_mj.trajectory)."""
    return layout.robot_columns({
        "robot_names": np.array([r.name for r in sc.robots]),
        "robot_types": np.array([r.robot_type for r in sc.robots]),
        "roles": np.array([r.role for r in sc.robots]),
        "leaders": np.array([r.follows or "" for r in sc.robots]),
        "controllers": np.array([r.controller for r in sc.robots]),
        "command_kind": np.array([rb.command_kind for rb in robots]),
        "voltage_limit": np.array([rb.params.motor.v_max for rb in robots]),
        "torque_limit": np.array([rb.params.motor.torque_limit for rb in robots]),
        "lookahead": np.array([rb.params.lookahead for rb in robots]),
        "body_radius": np.array([rb.params.body_radius for rb in robots]),
    })


def write_outputs(res: RunResult, out: str | Path) -> Path:
    folder = Path(out)
    write_npz(folder / "trajectory.npz", res.trajectory)
    write_json(folder / "metrics.json", res.metrics)
    atomic_write_text(folder / EFFECTIVE_FILE, res.effective)
    return folder


def write_rerun(res: RunResult, path: str | Path) -> Path:
    from formation_mj.record.rerun_log import write_recording

    model = res.model
    bodies = {p.name: model.body(f"{p.name}/chassis").id for p in res.params}
    laws = sorted({r.controller for r in res.scenario.robots})
    return write_recording(path, res.trajectory, model=model, robot_bodies=bodies, obstacles=res.scenario.obstacles,
                           scenario_text=res.effective, metrics=res.metrics,
                           recording_name=f"{res.scenario.name}:{'+'.join(laws)}:seed{res.scenario.seed}")


@functools.cache
def git_revision() -> str:
    """The short commit of the checkout formation_mj runs from ("unknown" outside git); asked once per process."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out or "unknown"


def provenance(sc: Scenario) -> dict[str, str]:
    """Versions and the scenario hash, so a result says what produced it."""
    return {"formation_mj": formation_mj.__version__, "git": git_revision(), "mujoco": mujoco.__version__,
            "scenario_sha256": sc.digest}
