"""`formation-mj bench`'s worlds rows: W worlds of one small formation stepped side by side by one
loop (`runner.run_worlds`), against raw MuJoCo stepping of the same W models.

The raw floor is the faster of `mj_step(nstep=k)` world after world and one `mujoco.rollout` over
all W worlds (single thread), both from the states the loop started in and holding each run's
mean voltages. The worlds' Python floor replays the runs' own voltages with one state read of all
worlds and one control write per world and control step (`bench.python_floor`). The
worlds differ in seed and a 2 mm / 0.5 deg start jitter of the followers.
"""

from __future__ import annotations

import copy
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.bench.measure import (
    formation_scenario,
    mean_controls,
    python_floor,
    raw_step,
    recorded_controls,
    rollout_worlds,
    timing_hook,
)

ROBOTS = 5
WORLDS_FULL, WORLDS_QUICK = (1, 4, 16, 64), (1, 4)
RATES_HZ = (100, 1000)
# shipped scenarios run with 16 seeds as one batch (the papers' 1 kHz sliding-mode laws), cut to
# their first seconds: the per-step costs are those of the whole run
SCENARIOS = ("seed002_task1_string_circle", "seed002_task4_five_v_sine")
SCENARIO_WORLDS, SCENARIO_S = 16, 2.0


def world_scenarios(robot_type: str, robots: int, worlds: int, *, duration: float, control_period: float) -> list:
    """W parsed bench scenarios that differ in seed (and so in their followers' start jitter)."""
    from formation_mj.scenario.schema import parse_scenario

    base = formation_scenario(robot_type, robots, duration=duration, control_period=control_period)
    out = []
    for j in range(worlds):
        data = copy.deepcopy(base)
        data["seed"] = j
        data["start_jitter"] = {"position_m": 0.002, "heading_deg": 0.5, "robots": "followers"}
        out.append(parse_scenario(data, name=base["name"]))
    return out


def _timed_batch(scenarios: list, threads: int) -> tuple[float, float, list, list[np.ndarray]]:
    """(loop wall [s], physics inside it summed over the worlds [s], results, start states)."""
    from formation_mj.runner import run_worlds

    starts: list[np.ndarray] = []
    physics = [0.0]
    results = run_worlds(scenarios, threads=threads, on_start=timing_hook(starts, physics))
    failed = [r.reason for r in results if not r.ok]
    if failed:
        raise RuntimeError(f"bench worlds failed: {failed[0]}")
    return sum(r.metrics["wall_time_s"] for r in results), physics[0], results, starts


def measure_worlds(robot_type: str, worlds: int, *, control_hz: int, threads: int, duration: float,
                   repeats: int, robots: int = ROBOTS) -> dict[str, Any]:
    """One worlds row of the bench formation: medians over `repeats` interleaved batched and raw runs."""
    scenarios = world_scenarios(robot_type, robots, worlds, duration=duration, control_period=1.0 / control_hz)
    return {"robot_type": robot_type, **_measure(scenarios, threads=threads, duration=duration, repeats=repeats)}


def scenario_worlds(path: Path, worlds: int, *, duration: float) -> list:
    """W copies of a scenario file with seeds 0 .. W - 1 (its uncertainty, noise and disturbances
    draw anew per seed), cut to `duration` [s]."""
    from formation_mj.runner import with_overrides
    from formation_mj.scenario.schema import load_scenario

    sc = load_scenario(path)
    return [with_overrides(sc, None, seed, duration) for seed in range(worlds)]


def measure_scenario(path: Path, worlds: int, *, duration: float, repeats: int) -> dict[str, Any]:
    """One worlds row of a shipped scenario run with W seeds as one batch, on one thread."""
    scenarios = scenario_worlds(path, worlds, duration=duration)
    types = sorted({r.robot_type for r in scenarios[0].robots})
    return {"scenario": scenarios[0].name, "robot_type": "+".join(types),
            **_measure(scenarios, threads=1, duration=duration, repeats=repeats)}


def _measure(scenarios: list, *, threads: int, duration: float, repeats: int) -> dict[str, Any]:
    """Medians over `repeats` of the batch of `scenarios` and of the raw floors of its worlds."""
    period, timestep = scenarios[0].control_period, scenarios[0].timestep
    full, physics, step, roll, floor = [], [], [], [], []
    steps, chunk = round(duration / timestep), round(period / timestep)
    for _ in range(repeats):
        wall, phys, results, starts = _timed_batch(scenarios, threads)
        full.append(wall)
        physics.append(phys)
        ctrls = [mean_controls(r) for r in results]
        step.append(sum(raw_step(r.model, c, steps, chunk, s)[0] for r, c, s in zip(results, ctrls, starts, strict=True)))
        roll.append(rollout_worlds([r.model for r in results], ctrls, starts, steps)[0])
        floor.append(python_floor(results, [recorded_controls(r) for r in results], chunk, starts))
    per_sim = lambda xs: statistics.median(xs) / duration  # noqa: E731
    full_s, step_s, roll_s, floor_s = per_sim(full), per_sim(step), per_sim(roll), per_sim(floor)
    raw_s = min(step_s, roll_s)
    robots, worlds = len(scenarios[0].robots), len(scenarios)
    robot_steps = robots * worlds / timestep  # robot-steps per simulated second
    return {
        "robots": robots, "worlds": worlds, "control_hz": round(1.0 / period), "threads": threads,
        "raw_s_per_sim_s": raw_s, "full_s_per_sim_s": full_s, "overhead": full_s / raw_s,
        "real_time_factor": worlds / full_s,
        "raw_us_per_robot_step": raw_s / robot_steps * 1e6, "full_us_per_robot_step": full_s / robot_steps * 1e6,
        "raw_step_s_per_sim_s": step_s, "raw_rollout_s_per_sim_s": roll_s,
        "python_floor_s_per_sim_s": floor_s, "python_floor_overhead": floor_s / raw_s,
        "full_over_python_floor": full_s / floor_s,
        "loop_physics_s_per_sim_s": per_sim(physics),
        "loop_python_s_per_sim_s": per_sim([f - p for f, p in zip(full, physics, strict=True)]),
        "control_period_s": period, "fidelity": "fast", "repeats": repeats, "sim_s": duration,
    }


def measure_all_worlds(quick: bool, note: Any) -> list[dict[str, Any]]:
    """Every worlds row of the plan: 5 diff-drive and 5 omni robots x W worlds at 100 Hz and
    1 kHz control on one thread, and the thread scaling of one batch (1 and 2 threads)."""
    counts = WORLDS_QUICK if quick else WORLDS_FULL
    duration, repeats = (0.2, 1) if quick else (1.0, 3)
    rows = []
    for robot_type in ("diffdrive",) if quick else ("diffdrive", "omni"):
        for hz in (100,) if quick else RATES_HZ:
            for w in counts:
                note(f"bench: {robot_type} x {ROBOTS}, {w} worlds, {hz} Hz")
                rows.append(measure_worlds(robot_type, w, control_hz=hz, threads=1, duration=duration, repeats=repeats))
    scaling = counts[-1] if quick else 16
    note(f"bench: diffdrive x {ROBOTS}, {scaling} worlds, 100 Hz, 2 threads")
    rows.append(measure_worlds("diffdrive", scaling, control_hz=100, threads=2, duration=duration, repeats=repeats))
    from formation_mj.resources import scenario_dir

    for name in SCENARIOS[:1] if quick else SCENARIOS:
        worlds = 2 if quick else SCENARIO_WORLDS
        note(f"bench: {name} x {worlds} seeds")
        rows.append(measure_scenario(scenario_dir() / f"{name}.toml", worlds, duration=0.05 if quick else SCENARIO_S,
                                     repeats=repeats))
    return rows


def find_row(rows: list[dict[str, Any]], robot_type: str, worlds: int, hz: int, threads: int = 1) -> dict | None:
    return next((r for r in rows if "scenario" not in r and (r["robot_type"], r["worlds"], r["control_hz"],
                                                             r["threads"]) == (robot_type, worlds, hz, threads)), None)


def worlds_targets(rows: list[dict[str, Any]], machine_efficiency: float) -> list[tuple[str, float, float | None, bool]]:
    """(target, limit, measured, at_least) of the batched-worlds targets measured in `rows`."""
    dd, dd_k, omni = find_row(rows, "diffdrive", 16, 100), find_row(rows, "diffdrive", 16, 1000), find_row(rows, "omni", 16, 100)
    out: list[tuple[str, float, Any, bool]] = [
           ("overhead, 5 diff-drive robots x 16 worlds, 100 Hz", 1.10, dd and dd["overhead"], False),
           ("overhead, 5 diff-drive robots x 16 worlds, 1 kHz", 1.5, dd_k and dd_k["overhead"], False),
           ("full / Python floor, 5 diff-drive robots x 16 worlds, 1 kHz", 1.2,
            dd_k and dd_k["full_over_python_floor"], False),
           ("overhead, 5 omni robots x 16 worlds, 100 Hz", 1.10, omni and omni["overhead"], False)]
    for name in SCENARIOS:
        row = next((r for r in rows if r.get("scenario") == name and r["worlds"] == SCENARIO_WORLDS), None)
        out.append((f"overhead, {name} x {SCENARIO_WORLDS} seeds", 1.5, row and row["overhead"], False))
    two = next((r for r in rows if r["threads"] == 2), None)
    one = two and find_row(rows, "diffdrive", two["worlds"], 100)
    if one and two:
        p = one["loop_python_s_per_sim_s"] / one["full_s_per_sim_s"]  # the serial (Python) share
        bound = min(2.0 * machine_efficiency, 1.0 / (p + (1.0 - p) / 2.0))
        speedup = one["full_s_per_sim_s"] / two["full_s_per_sim_s"]
        two.update(serial_share=p, attainable_speedup=bound, speedup=speedup)
        out.append((f"2-thread speed-up / attainable {bound:.2f} (p = {p:.2f}), {two['worlds']} worlds", 0.9,
                    speedup / bound, True))
    return out


def format_worlds(rows: list[dict[str, Any]]) -> list[str]:
    """The worlds rows of the printed table."""
    lines = [f"{'worlds':24s} {'W':>4s} {'Hz':>5s} {'thr':>3s} {'raw':>7s} {'floor':>7s} {'full':>7s} {'python':>7s} "
             f"{'overhead':>8s} {'/floor':>7s} {'x real':>7s} {'full us':>7s}"]
    for r in rows:
        label = r.get("scenario", f"{r['robot_type']} x {r['robots']}")
        lines.append(f"{label[:24]:24s} {r['worlds']:4d} {r['control_hz']:5d} "
                     f"{r['threads']:3d} {r['raw_s_per_sim_s']:7.3f} {r['python_floor_s_per_sim_s']:7.3f} "
                     f"{r['full_s_per_sim_s']:7.3f} {r['loop_python_s_per_sim_s']:7.3f} {r['overhead']:8.2f} "
                     f"{r['full_over_python_floor']:7.2f} {r['real_time_factor']:7.2f} {r['full_us_per_robot_step']:7.1f}")
    return lines
