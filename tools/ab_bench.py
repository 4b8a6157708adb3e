"""The loop's wall time of `formation-mj bench`'s rows in two checkouts, interleaved: the check that
no row is more than 5 % slower than the parent.

Each row runs in a fresh process with the checkout's own code (PYTHONPATH), in the order A B B A
per round so that a drift of the machine's load hits both alike; the figure is the loop's wall
time per simulated second (`wall_time_s` of the run, composition and metrics excluded; the fastest
of `REPEATS` runs in the process), and each row reports the median of the rounds and the ratio
B / A of the medians. `wall_time_s` of a commit before 0d34f91 also counts the loop's start (the
records' allocation and the first sensing), a few ms per run. Rows are the bench's
cases (robot type : robots : control period), its worlds rows (: worlds) and its scenario rows
(shipped scenario : 0 : 0 : worlds, the scenario's own robots and control period).

    python tools/ab_bench.py ../parent .          # A = the parent checkout, B = this one
    python tools/ab_bench.py ../parent . --rounds 5 --rows diffdrive:5:0.01 diffdrive:5:0.01:16

Run it on a machine with nothing else running, and name the machine and its load with the numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROWS = ("diffdrive:3:0.01", "diffdrive:5:0.01", "diffdrive:20:0.01", "omni:3:0.01", "omni:5:0.01",
        "diffdrive:5:0.001", "omni:5:0.001", "diffdrive:5:0.01:16", "diffdrive:5:0.001:16",
        "seed002_task1_string_circle:0:0:16", "seed002_task4_five_v_sine:0:0:16")
DURATION = 2.0  # simulated seconds per row
REPEATS = 3  # runs per process, the fastest counted

CHILD = """
import sys
rt, n, period, worlds, duration = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
REPEATS = int(sys.argv[6])
try:  # this checkout's bench helpers (they moved from batch/ to bench/)
    from formation_mj.bench.measure import formation_scenario
    from formation_mj.bench.worlds import scenario_worlds, world_scenarios
except ImportError:
    from formation_mj.batch.bench import formation_scenario
    from formation_mj.batch.bench_worlds import scenario_worlds, world_scenarios
from formation_mj.resources import scenario_path
from formation_mj.runner import run, run_worlds
from formation_mj.scenario.schema import parse_scenario
best = float("inf")
for _ in range(REPEATS):  # the fastest of a few: a burst of other work on the machine only slows a run
    if rt.startswith("seed"):  # a shipped scenario's row: W seeds of it as one batch
        results = run_worlds(scenario_worlds(scenario_path(rt), worlds, duration=duration))
    elif worlds:
        results = run_worlds(world_scenarios(rt, n, worlds, duration=duration, control_period=period))
    else:
        data = formation_scenario(rt, n, duration=duration, control_period=period)
        results = [run(parse_scenario(data, name=data["name"]))]
    assert all(r.ok for r in results), [r.reason for r in results]
    best = min(best, sum(r.metrics["wall_time_s"] for r in results) / duration)
print(best)
"""


def measure(checkout: Path, row: str) -> float:
    """Loop wall seconds per simulated second of one row, in a fresh process of `checkout`."""
    rt, n, period, *worlds = row.split(":")
    env = {**os.environ, "PYTHONPATH": str(checkout.resolve()), "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", CHILD, rt, n, period, worlds[0] if worlds else "0", str(DURATION),
                          str(REPEATS)],
                         env=env, capture_output=True, text=True, check=True, cwd=checkout)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="the parent checkout")
    parser.add_argument("b", type=Path, help="the checkout measured against it")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--rows", nargs="+", default=list(ROWS))
    args = parser.parse_args(argv)
    print(f"load average at the start: {os.getloadavg()}")
    print("| row | A s/s | B s/s | B / A |\n|---|---:|---:|---:|")
    worst = 0.0
    for row in args.rows:
        times: dict[str, list[float]] = {"a": [], "b": []}
        for r in range(args.rounds):
            for side in ("a", "b") if r % 2 == 0 else ("b", "a"):
                times[side].append(measure(getattr(args, side), row))
        a, b = statistics.median(times["a"]), statistics.median(times["b"])
        worst = max(worst, b / a)
        print(f"| {row} | {a:.4f} | {b:.4f} | {b / a:.3f} |", flush=True)
    print(f"load average at the end: {os.getloadavg()}; the slowest row is {worst:.3f} x A")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
