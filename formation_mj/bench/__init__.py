"""`formation-mj bench`: formation-mj's cost against raw MuJoCo stepping of the same model.

For each (robot type, robot count) a grid formation behind a Kanayama leader on a straight line
(`l_psi_fl` followers in column chains) is run through `runner.run`; the loop's wall time is
compared with the same compiled model stepped with no controller, as the faster of a plain
`mj_step(nstep=k)` loop and `mujoco.rollout`, both from the state the loop started in and holding
the run's mean voltages, so the robots roll as they do in the full run. Every figure is the
median of several runs (the machine may be shared: medians, never single timings). Batch
throughput uses spawned worker processes that rebuild their scenario themselves. See
docs/performance.md for the numbers and the profile.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import mujoco

from formation_mj.bench.measure import (
    CONTROL_PERIOD,
    FULL,
    QUICK,
    TIMESTEP,
    Plan,
    cpu_model,
    load_average,
    measure_batch,
    measure_case,
)
from formation_mj.scenario.errors import ScenarioError


def run_bench(quick: bool, *, log: Any = None) -> dict[str, Any]:
    """Measure every case, variant and the batch throughput.

    Args:
        quick: few robots, short runs (a smoke test, not a measurement).
        log: a text stream for progress lines, or None.

    Returns:
        the JSON document (see docs/performance.md).
    """
    plan = QUICK if quick else FULL
    load_start = load_average()

    def note(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    cases, variants, skipped = _measure_cases(plan, note)
    from formation_mj.bench.worlds import measure_all_worlds

    worlds = measure_all_worlds(quick, note)
    from formation_mj.bench.vector_env import measure_vector_env

    vector_env = measure_vector_env(quick, note)
    from formation_mj.bench.safety_filter import measure_safety_filter

    safety_filter = measure_safety_filter(quick, note)
    note("bench: batch throughput")
    batch = measure_batch(plan.batch_runs, plan.batch_duration, plan.batch_repeats)
    import formation_mj

    result = {
        "quick": quick,
        "mujoco": mujoco.__version__,
        "formation_mj": formation_mj.__version__,
        "python": sys.version.split()[0],
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average_start": load_start,
        "load_average": load_average(),
        "timestep_s": TIMESTEP,
        "control_period_s": CONTROL_PERIOD,
        "statistic": "median",
        "cases": cases,
        "variants": variants,
        "worlds": worlds,
        "vector_env": vector_env,
        "safety_filter": safety_filter,
        "batch": batch,
        "skipped": skipped,
    }
    result["targets"] = targets(result)
    return result


Rows = list[dict[str, Any]]


def _measure_cases(plan: Plan, note: Callable[[str], None]) -> tuple[Rows, Rows, Rows]:
    """(cases, variants, skipped): every robot type and count of `plan`, then the variants; a
    case whose scene does not compile or whose run fails is skipped with its reason."""
    cases: Rows = []
    variants: Rows = []
    skipped: Rows = []

    def measure(rows: Rows, variant: str | None, robot_type: str, n: int, **kw: Any) -> None:
        note(f"bench: {robot_type} x {n}" + (f" ({variant})" if variant else ""))
        try:
            row = measure_case(robot_type, n, repeats=plan.repeats, **kw)
        except (ScenarioError, RuntimeError) as exc:  # a scene that does not compile or a run that fails
            skipped.append({"variant": variant, "robot_type": robot_type, "robots": n, "reason": str(exc)})
            note(f"bench: skipped: {exc}")
            return
        rows.append(row if variant is None else {"variant": variant, **row})

    for robot_type in ("diffdrive", "omni"):
        for n in plan.counts:
            measure(cases, None, robot_type, n, duration=plan.duration if n < 50 else plan.duration / 2)
    for n in plan.variant_counts:
        for robot_type in ("diffdrive", "omni"):
            measure(variants, "control_1khz", robot_type, n, duration=plan.variant_duration, control_period=TIMESTEP)
        measure(variants, "omni_rollers", "omni", n, duration=plan.variant_duration, fidelity="rollers")
    return cases, variants, skipped


def _cases(rows: list[dict[str, Any]], case: str) -> list[dict[str, Any]]:
    """The rows of one benchmark case (a robot type's name labels it)."""
    return [r for r in rows if r["robot_type"] == case]


def _row(rows: list[dict[str, Any]], robot_type: str, robots: int, variant: str | None = None) -> dict | None:
    return next((r for r in _cases(rows, robot_type) if r["robots"] == robots and r.get("variant") == variant), None)


def targets(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The issue's targets against this run's figures (only those whose rows were measured)."""
    cases, variants, out = result["cases"], result["variants"], []

    def add(name: str, limit: float, value: float | None, *, at_least: bool = False) -> None:
        if value is not None:
            met = value >= limit if at_least else value <= limit
            out.append({"target": name, "limit": limit, "at_least": at_least, "measured": value, "met": met})

    dd5, dd100 = _row(cases, "diffdrive", 5), _row(cases, "diffdrive", 100)
    dd5k = _row(variants, "diffdrive", 5, "control_1khz")
    add("overhead, 5 diff-drive robots, 100 Hz", 1.25, dd5["overhead"] if dd5 else None)
    add("overhead, 5 diff-drive robots, 1 kHz", 1.6, dd5k["overhead"] if dd5k else None)
    add("overhead, 100 diff-drive robots, 100 Hz", 1.25, dd100["overhead"] if dd100 else None)
    if dd5 and dd100:
        add("full cost per robot-step, 100 / 5 diff-drive robots", 1.2,
            dd100["full_us_per_robot_step"] / dd5["full_us_per_robot_step"])
    omni = _cases(cases, "omni")
    if omni:
        worst = max(omni, key=lambda r: r["full_us_per_robot_step"])
        add(f"full us per robot-step, default omni (worst: {worst['robots']} robots)", 25.0,
            worst["full_us_per_robot_step"])
    add("batch parallel efficiency, 2 workers", 0.9, result["batch"]["efficiency"], at_least=True)
    from formation_mj.bench.worlds import worlds_targets

    for name, limit, value, at_least in worlds_targets(result.get("worlds", []), result["batch"]["machine_efficiency"]):
        add(name, limit, value, at_least=at_least)
    env = result.get("vector_env")
    if env is not None:
        add(f"vector env step / Simulation.step, {env['worlds']} worlds x {env['robots']} robots", 1.15, env["ratio"])
    cbf = result.get("safety_filter")
    if cbf is not None:
        add(f"centralised safety filter on / off, {cbf['worlds']} worlds x {cbf['robots']} diff-drive robots, "
            f"{cbf['control_hz']} Hz", cbf["target"], cbf["ratio"])
    return out


def format_table(result: dict[str, Any]) -> str:
    """The human-readable summary printed by `formation-mj bench`."""
    head = (f"{'case':24s} {'robots':>6s} {'raw':>7s} {'replay':>7s} {'floor':>7s} {'full':>7s} {'physics':>7s} "
            f"{'python':>7s} "
            f"{'overhead':>8s} {'x real':>7s} {'raw us':>7s} {'full us':>7s}")
    load = f"load {result['load_average_start']} at the start, {result['load_average']} at the end"
    lines = [f"MuJoCo {result['mujoco']} on {result['cpu']} ({result['cpu_count']} cpus, {load}), "
             f"timestep {result['timestep_s'] * 1e3:g} ms, control {result['control_period_s'] * 1e3:g} ms unless "
             f"noted; medians. Times in s per simulated s (floor: replay + one state read and control write per "
             f"control step; physics, python: the full run's parts); us: per robot-step",
             head]
    for row in [*result["cases"], *result["variants"]]:
        label = row["robot_type"] + (f" {row['variant']}" if "variant" in row else "")
        lines.append(
            f"{label:24s} {row['robots']:6d} {row['raw_s_per_sim_s']:7.3f} {row['replay_s_per_sim_s']:7.3f} "
            f"{row['python_floor_s_per_sim_s']:7.3f} "
            f"{row['full_s_per_sim_s']:7.3f} {row['loop_physics_s_per_sim_s']:7.3f} "
            f"{row['loop_python_s_per_sim_s']:7.3f} "
            f"{row['overhead']:8.2f} {row['real_time_factor']:7.2f} {row['raw_us_per_robot_step']:7.1f} "
            f"{row['full_us_per_robot_step']:7.1f}")
    from formation_mj.bench.worlds import format_worlds

    lines.extend(format_worlds(result.get("worlds", [])))
    env = result.get("vector_env")
    if env is not None:
        from formation_mj.bench.worlds import find_row

        same = find_row(result.get("worlds", []), "diffdrive", env["worlds"], env["control_hz"])
        raw = "" if same is None or same["robots"] != env["robots"] else \
            f", raw stepping {same['raw_s_per_sim_s'] / env['control_hz'] * 1e3:.2f} ms (the worlds row's)"
        lines.append(f"vector env: {env['worlds']} worlds x {env['robots']} diff-drive robots at {env['control_hz']} Hz, "
                     f"f1 driven: env {env['env'] * 1e3:.2f} ms, Simulation.step {env['simulation'] * 1e3:.2f} ms, "
                     f"laws alone {env['laws'] * 1e3:.2f} ms{raw} per control step (env / Simulation "
                     f"{env['ratio']:.3f})")
    if result.get("safety_filter") is not None:
        from formation_mj.bench.safety_filter import format_row

        lines.append(format_row(result["safety_filter"]))
    for row in result["skipped"]:
        lines.append(f"skipped: {row['robot_type']} x {row['robots']} {row['variant'] or ''}: {row['reason']}")
    b = result["batch"]
    lines.append(f"batch: {b['runs']} runs of {b['sim_s']:g} sim-s: 1 worker {b['workers_1_runs_per_s']:.2f} runs/s, "
                 f"2 workers {b['workers_2_runs_per_s']:.2f} runs/s, parallel efficiency {b['efficiency']:.2f} "
                 f"(this machine gives two pure-arithmetic processes {b['machine_efficiency']:.2f})")
    for t in result["targets"]:
        bound = ">=" if t["at_least"] else "<="
        lines.append(f"target {'met ' if t['met'] else 'MISS'}: {t['target']} {bound} {t['limit']:g}: "
                     f"{t['measured']:.3g}")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--quick", action="store_true", help="few robots, short runs: a smoke test")


def main(argv_or_args: Sequence[str] | argparse.Namespace | None = None) -> int:
    """`formation-mj bench [--json FILE] [--quick]`; returns the exit status."""
    if isinstance(argv_or_args, argparse.Namespace):
        args = argv_or_args
    else:
        parser = argparse.ArgumentParser(prog="formation-mj bench", description=__doc__.splitlines()[0])
        add_arguments(parser)
        args = parser.parse_args(argv_or_args)
    result = run_bench(bool(args.quick), log=sys.stderr)
    print(format_table(result))
    if args.json:
        from formation_mj.record.files import write_json

        write_json(Path(args.json), result)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
