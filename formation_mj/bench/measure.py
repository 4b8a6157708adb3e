"""The measurements of `formation-mj bench` (docs/performance.md): the scenarios it times, a run's
wall time split into loop and physics, the raw-MuJoCo and Python floors, batch throughput and the
machine's speed."""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cache
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

# Per robot type: grid spacing [m] (several body radii: 0.05 m diff-drive, 0.25 m omni, so
# neighbours never touch) and the leader's speed [m/s] (the shipped scenarios' speeds).
SPACING = {"diffdrive": 0.3, "omni": 0.8}
SPEED = {"diffdrive": 0.1, "omni": 0.3}
ROBOT_COUNTS = (3, 5, 20, 100)
TIMESTEP, CONTROL_PERIOD = 0.001, 0.01  # the shipped scenarios' (README "Writing a scenario")


@dataclass(frozen=True)
class Plan:
    """How much to measure: durations are simulated seconds."""

    counts: tuple[int, ...]
    duration: float  # per run; scenes of 50 robots or more run half as long (they start in steady state)
    repeats: int
    variant_counts: tuple[int, ...]
    variant_duration: float
    batch_runs: int
    batch_duration: float
    batch_repeats: int


FULL = Plan(ROBOT_COUNTS, 3.0, 5, (5,), 2.0, 16, 2.0, 1)
QUICK = Plan((3, 5), 0.3, 2, (3,), 0.2, 4, 0.2, 1)


# -- scenarios ---------------------------------------------------------------------------------
@cache
def lookahead(robot_type: str, fidelity: str = "fast") -> float:
    """The look-ahead distance d of a robot type, read from its compiled model."""
    from formation_mj.runner import prepare
    from formation_mj.scenario.schema import parse_scenario

    prep = prepare(parse_scenario(formation_scenario(robot_type, 1, duration=1.0, fidelity=fidelity, d=0.0)))
    return float(prep.params[0].lookahead)


def grid_slots(robots: int, spacing: float) -> list[tuple[int, float, float]]:
    """Grid positions behind a leader at the origin heading +x.

    Returns:
        one (leader index, x, y) per follower, in robot order (robot 0 is the leader): the first
        row follows the leader, every later robot the one ahead of it in its column.
    """
    followers = robots - 1
    cols = max(1, math.ceil(math.sqrt(followers))) if followers else 1
    out = []
    for j in range(followers):
        row, col = divmod(j, cols)
        leader = 0 if row == 0 else 1 + j - cols
        out.append((leader, -(row + 1) * spacing, (col - (cols - 1) / 2) * spacing))
    return out


def formation_scenario(robot_type: str, robots: int, *, duration: float, control_period: float = CONTROL_PERIOD,
                       fidelity: str = "fast", d: float | None = None) -> dict[str, Any]:
    """A scenario mapping: `robots` robots in a grid formation, the leader on the x axis.

    Followers start exactly in their slots (offset = their look-ahead point in their leader's
    frame, all headings 0) and every robot starts at the reference speed: the run measures steady
    formation keeping, not a start-up transient.

    Args:
        d: the look-ahead distance used for the offsets (default: read from the model).
    """
    d = lookahead(robot_type, fidelity) if d is None else d
    spacing, speed = SPACING[robot_type], SPEED[robot_type]
    moving = {"velocity": [speed, 0.0]}
    slots = grid_slots(robots, spacing)
    reach = max([spacing, *(math.hypot(x, y) for _, x, y in slots)])
    half = reach + speed * duration + 2.0 * spacing
    names = ["leader"] + [f"f{j + 1}" for j in range(robots - 1)]
    poses = [(0.0, 0.0)] + [(x, y) for _, x, y in slots]
    robot_tables: list[dict[str, Any]] = [
        {"name": "leader", "type": robot_type, "fidelity": fidelity, "pose": [0.0, 0.0, 0.0], "controller": "kanayama",
         **moving}
    ]
    for j, (lead, x, y) in enumerate(slots):
        lx, ly = poses[lead]
        robot_tables.append({
            "name": names[j + 1], "type": robot_type, "fidelity": fidelity, "pose": [x, y, 0.0],
            "follows": names[lead], "offset": [x + d - lx, y - ly], "controller": "l_psi_fl", **moving,
        })
    return {
        "name": f"bench_{robot_type}_{robots}",
        "duration_s": duration,
        "timestep_s": TIMESTEP,
        "control_period_s": control_period,
        "arena": {"half_size_m": [half, half]},
        "reference": {"type": "line", "start": [0.0, 0.0], "heading": 0.0, "speed": speed},
        "robots": robot_tables,
    }


# -- measurements ------------------------------------------------------------------------------
@dataclass
class FullRun:
    """One timed run through `runner.run`."""

    wall: float  # the loop's wall time [s] (composition and metrics excluded)
    physics: float  # the part of it spent in the plant's `advance` (mj_step) [s]
    result: Any  # the RunResult
    initial: np.ndarray  # the full physics state the loop started from


def full_run(scenario: dict[str, Any]) -> FullRun:
    """Run a scenario mapping through `runner.run`, timing the loop and its physics.

    The plant's `advance` is wrapped on this one plant object (the `on_start` hook) to time
    the physics inside the loop: two clock reads per control step, ~0.2 us.
    """
    from formation_mj.runner import run
    from formation_mj.scenario.schema import parse_scenario

    start: list[np.ndarray] = []
    physics = [0.0]
    res = run(parse_scenario(scenario, name=scenario["name"]), on_start=timing_hook(start, physics))
    if not res.ok:
        raise RuntimeError(f"bench scenario {scenario['name']} failed: {res.reason}")
    return FullRun(float(res.metrics["wall_time_s"]), physics[0], res, start[0])


def timing_hook(starts: list[np.ndarray], physics: list[float]) -> Callable[[Any], None]:
    """An `on_start` hook: keeps each plant's start state in `starts` and adds the wall time of
    its `advance` calls (mj_step) to physics[0]: two clock reads per control step, ~0.2 us."""

    def on_start(plant: Any) -> None:
        starts.append(physics_state(plant.model, plant.data))
        advance = plant.advance

        def timed(duration: float) -> None:
            t0 = time.perf_counter()
            advance(duration)
            physics[0] += time.perf_counter() - t0

        plant.advance = timed

    return on_start


def _actuators(res: Any) -> list[np.ndarray]:
    from formation_mj.sim.mujoco_plant import index_robot

    return [index_robot(res.model, p.name).actuators for p in res.params]


def mean_controls(res: Any) -> np.ndarray:
    """The run's time-mean voltage on every actuator, as a `data.ctrl` vector (nu,)."""
    ctrl = np.zeros(res.model.nu)
    volts = res.trajectory["voltage"]
    for i, acts in enumerate(_actuators(res)):
        ctrl[acts] = np.nanmean(volts[:-1, i, : len(acts)], axis=0)
    return ctrl


def recorded_controls(res: Any) -> np.ndarray:
    """The voltages the run applied, control step by control step, as (n_steps, nu) `data.ctrl` rows."""
    volts = res.trajectory["voltage"][:-1]
    ctrl = np.zeros((len(volts), res.model.nu))
    for i, acts in enumerate(_actuators(res)):
        ctrl[:, acts] = volts[:, i, : len(acts)]
    return ctrl


def physics_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The full physics state (time, qpos, qvel, act, ...) of `data`."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def _start(model: mujoco.MjModel, initial: np.ndarray | None) -> mujoco.MjData:
    data = mujoco.MjData(model)
    if initial is not None:
        mujoco.mj_setState(model, data, initial, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    return data


def raw_step(model: mujoco.MjModel, ctrl: np.ndarray, steps: int, chunk: int,
             initial: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """`mj_step(nstep=chunk)` calls covering `steps` physics steps.

    Args:
        initial: the full physics state to start from (default: the model's initial state).

    Returns:
        (wall seconds, the final full physics state (time first)).
    """
    data = _start(model, initial)
    data.ctrl[:] = ctrl
    start = time.perf_counter()
    for _ in range(steps // chunk):
        mujoco.mj_step(model, data, nstep=chunk)
    wall = time.perf_counter() - start
    return wall, physics_state(model, data)


def replay(model: mujoco.MjModel, ctrl: np.ndarray, chunk: int, initial: np.ndarray | None = None) -> float:
    """Wall seconds of `mj_step(nstep=chunk)` replaying a run's voltages (n_steps, nu): the
    physics of the very trajectory the full run produced, with no controller in the loop."""
    data = _start(model, initial)
    start = time.perf_counter()
    for row in ctrl:
        data.ctrl[:] = row
        mujoco.mj_step(model, data, nstep=chunk)
    return time.perf_counter() - start


def python_floor(results: Sequence[Any], ctrls: Sequence[np.ndarray], chunk: int,
                 initial: Sequence[np.ndarray | None]) -> float:
    """Wall seconds of replaying W runs' voltages, world after world each control step, plus
    what any controller in Python needs at least: one read of every robot's state of all worlds
    (`MujocoWorlds.read` and `state_arrays`, as the loop reads them) and one control write per
    world. The loop's cost above this floor is what formation-mj's laws and drive layer add."""
    from formation_mj.sim.mujoco_plant import MujocoPlant
    from formation_mj.sim.mujoco_worlds import MujocoWorlds

    plants = [MujocoPlant(r.model, r.params) for r in results]
    for p, state0 in zip(plants, initial, strict=True):
        if state0 is not None:
            mujoco.mj_setState(p.model, p.data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(p.model, p.data)
    worlds = MujocoWorlds(plants)
    steppers = [(p.model, p.data, p.data.ctrl, c) for p, c in zip(plants, ctrls, strict=True)]
    start = time.perf_counter()
    for k in range(len(ctrls[0])):
        worlds.read()
        worlds.state_arrays()
        for model, data, ctrl, rows in steppers:
            ctrl[:] = rows[k]
            mujoco.mj_step(model, data, nstep=chunk)
    return time.perf_counter() - start


def raw_rollout(model: mujoco.MjModel, ctrl: np.ndarray, steps: int, chunk: int = 500,
                initial: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """`mujoco.rollout` on the calling thread with fixed controls over `steps` physics steps
    (`rollout_worlds` of one world).

    Args:
        initial: the full physics state to start from (default: the model's initial state).

    Returns:
        (wall seconds, the final full physics state (time first)).
    """
    wall, final = rollout_worlds([model], [ctrl], [physics_state(model, _start(model, initial))], steps, chunk)
    return wall, final[0]


def rollout_worlds(models: Sequence[mujoco.MjModel], ctrls: Sequence[np.ndarray], initial: Sequence[np.ndarray],
                   steps: int, chunk: int = 500) -> tuple[float, np.ndarray]:
    """One single-thread `mujoco.rollout` of W worlds (their own models, fixed controls) over
    `steps` physics steps.

    Rolled out in chunks into preallocated outputs: one rollout of a long run would hold every
    state in memory (100 robots x 20 000 steps is several hundred MB). Each chunk starts from
    the last state of the one before.

    Returns:
        (wall seconds, the (W, nstate) final full physics states (time first)).
    """
    from mujoco import rollout

    init = np.array(initial, float)
    data = mujoco.MjData(models[0])
    chunk = min(chunk, steps)
    state = np.empty((len(models), chunk, init.shape[1]))
    sensordata = np.empty((len(models), chunk, models[0].nsensordata))
    control = np.array(ctrls, float).reshape(len(models), 1, -1)
    with rollout.Rollout(nthread=0) as pool:
        start = time.perf_counter()
        done = 0
        while done < steps:
            n = min(chunk, steps - done)
            if n < state.shape[1]:  # the outputs must be contiguous: rollout fills a copy of a strided view
                state, sensordata = state[:, :n].copy(), sensordata[:, :n].copy()
            pool.rollout(list(models), data, init, control, nstep=n, state=state, sensordata=sensordata)
            init[:] = state[:, n - 1]
            done += n
        wall = time.perf_counter() - start
    return wall, init


def measure_case(robot_type: str, robots: int, *, duration: float, repeats: int, control_period: float = CONTROL_PERIOD,
                 fidelity: str = "fast") -> dict[str, Any]:
    """One row: medians over `repeats` interleaved full and raw runs (interleaved so that a
    change in the machine's load hits both alike).

    Besides the required figures the row keeps the parts: the two raw floors, the replay floor
    (the run's own voltages), the physics time inside the loop and the rest (Python).
    """
    scenario = formation_scenario(robot_type, robots, duration=duration, control_period=control_period,
                                  fidelity=fidelity)
    full, physics, step, roll, rep, floor = [], [], [], [], [], []
    for _ in range(repeats):
        fr = full_run(scenario)
        full.append(fr.wall)
        physics.append(fr.physics)
        model = fr.result.model
        steps = round(duration / model.opt.timestep)
        chunk = round(control_period / model.opt.timestep)
        ctrl = mean_controls(fr.result)
        step.append(raw_step(model, ctrl, steps, chunk, fr.initial)[0])
        roll.append(raw_rollout(model, ctrl, steps, initial=fr.initial)[0])
        recorded = recorded_controls(fr.result)
        rep.append(replay(model, recorded, chunk, fr.initial))
        floor.append(python_floor([fr.result], [recorded], chunk, [fr.initial]))
    sim = duration
    per_sim = lambda xs: statistics.median(xs) / sim  # noqa: E731
    full_s, step_s, roll_s = per_sim(full), per_sim(step), per_sim(roll)
    raw_s = min(step_s, roll_s)
    steps_per_s = 1.0 / float(model.opt.timestep)
    return {
        "robot_type": robot_type,
        "robots": robots,
        "raw_s_per_sim_s": raw_s,
        "full_s_per_sim_s": full_s,
        "overhead": full_s / raw_s,
        "real_time_factor": 1.0 / full_s,
        "raw_us_per_robot_step": raw_s / steps_per_s / robots * 1e6,
        "full_us_per_robot_step": full_s / steps_per_s / robots * 1e6,
        "raw_step_s_per_sim_s": step_s,
        "raw_rollout_s_per_sim_s": roll_s,
        "replay_s_per_sim_s": per_sim(rep),
        "python_floor_s_per_sim_s": per_sim(floor),
        "python_floor_overhead": per_sim(floor) / raw_s,
        "loop_physics_s_per_sim_s": per_sim(physics),
        "loop_python_s_per_sim_s": per_sim([f - p for f, p in zip(full, physics, strict=True)]),
        "control_period_s": control_period,
        "fidelity": fidelity,
        "repeats": repeats,
        "sim_s": sim,
    }


# -- batch throughput --------------------------------------------------------------------------
def batch_job(robot_type: str, robots: int, duration: float) -> float:
    """One batch run in a worker: rebuilds its scenario from plain arguments, returns wall [s]."""
    start = time.perf_counter()
    full_run(formation_scenario(robot_type, robots, duration=duration))
    return time.perf_counter() - start


def _warm_worker() -> None:
    # imports and the first composition cost ~1 s per process: paid before the clock starts
    batch_job("diffdrive", 2, 0.05)


def batch_throughput(workers: int, runs: int, duration: float) -> float:
    """Runs per wall second of `runs` 3-robot runs over `workers` spawned processes."""
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_warm_worker) as pool:
        list(pool.map(_noop, range(workers)))  # start every worker (and its warm-up) first
        start = time.perf_counter()
        list(pool.map(batch_job, ["diffdrive"] * runs, [3] * runs, [duration] * runs))
        return runs / (time.perf_counter() - start)


def _noop(_: int) -> None:
    time.sleep(0.2)  # long enough that each worker takes one, so all of them are spawned


def _spin(n: int) -> float:
    """Pure arithmetic in one process, touching no memory to speak of; returns its wall time."""
    start = time.perf_counter()
    acc = 0
    for i in range(n):
        acc += i * i
    return time.perf_counter() - start


def machine_efficiency(n: int = 3_000_000) -> float:
    """The parallel efficiency this machine itself gives two processes (1 = two real cores): the
    wall time of `_spin` alone over that of two `_spin`s side by side. A shared or oversubscribed
    VM gives less than 1, and batch efficiency cannot exceed it."""
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        list(pool.map(_noop, range(2)))
        alone = min(pool.submit(_spin, n).result() for _ in range(3))
        start = time.perf_counter()
        list(pool.map(_spin, [n, n]))
        return alone / (time.perf_counter() - start)


def measure_batch(runs: int, duration: float, repeats: int) -> dict[str, Any]:
    one = statistics.median(batch_throughput(1, runs, duration) for _ in range(repeats))
    two = statistics.median(batch_throughput(2, runs, duration) for _ in range(repeats))
    return {"runs": runs, "sim_s": duration, "workers_1_runs_per_s": one, "workers_2_runs_per_s": two,
            "efficiency": two / (2.0 * one), "machine_efficiency": machine_efficiency()}


# -- the benchmark -----------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def load_average() -> list[float] | None:
    """1, 5 and 15 min load averages: how busy the machine was (the figures are medians for that)."""
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None


