"""Instructions per control step of `formation-mj bench` cases, counted by valgrind's callgrind.

Wall-clock timings of small scenes move by 15-50 % on a shared VM; instruction counts do not.
Each case runs twice under `valgrind --tool=callgrind` (a short and a long run, in fresh
processes with PYTHONHASHSEED=0 and one OpenBLAS thread: the idle BLAS threads spin for a while,
which made the counts of one command differ by millions from run to run; with one thread two runs
differ by about a hundred instructions), and the difference of the two counts over the difference of
their control steps is the cost of one control step, physics included, without the imports and
the scene building that both runs share. To compare two commits, run this in a checkout of each
(docs/performance.md "A run alone, against the parent"), with this file and the checkout's code:

    python tools/count_instructions.py                       # the default cases
    cd ../parent && PYTHONPATH=$PWD python ../main/tools/count_instructions.py
    python tools/count_instructions.py diffdrive:5:0.001      # robot type : robots : control period
    python tools/count_instructions.py diffdrive:5:0.01:16    # ... : worlds (bench's worlds rows)
    python tools/count_instructions.py scenarios/seed000_sine.toml:follower=apf   # a scenario [: role=law,...]

Needs valgrind on PATH; each case takes about a minute (valgrind runs Python about 50x slower).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys

CASES = ("diffdrive:3:0.01", "diffdrive:5:0.01", "diffdrive:20:0.01", "omni:3:0.01", "omni:5:0.01",
         "diffdrive:5:0.001", "omni:5:0.001")
SHORT, LONG = 5, 45  # control steps of the two runs

RUN_ONE = """
import sys
from pathlib import Path
from formation_mj.bench import measure as bench
from formation_mj.batch.specs import build_scenario
from formation_mj.runner import run
from formation_mj.scenario.schema import parse_scenario
steps = int(sys.argv[-1])
if sys.argv[1].endswith(".toml"):  # a scenario file, with role=law overrides
    file, laws = sys.argv[1], dict(a.split("=") for a in sys.argv[2].split(",") if a)
    sc = build_scenario(file, Path(file).read_text(), laws)
    res = run(sc, duration=steps * sc.control_period)
elif len(sys.argv) > 5:  # W worlds of one formation stepped by one loop
    from formation_mj.bench.worlds import world_scenarios
    from formation_mj.runner import run_worlds
    rt, n, period, worlds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    res = min(run_worlds(world_scenarios(rt, n, worlds, duration=steps * period, control_period=period)),
              key=lambda r: r.ok)
else:
    rt, n, period = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    data = bench.formation_scenario(rt, n, duration=steps * period, control_period=period)
    res = run(parse_scenario(data, name=data["name"]))
assert res.ok, res.reason
"""


def count(case: str, steps: int) -> int:
    """Instructions callgrind counted for one run of `case` over `steps` control steps."""
    file, _, laws = case.partition(":")
    fields = [file, laws] if file.endswith(".toml") else case.split(":")
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
                          "-c", RUN_ONE, *fields, str(steps)], capture_output=True, text=True, env=env)
    found = re.search(r"Collected : (\d+)", out.stderr)
    if out.returncode != 0 or found is None:
        raise SystemExit(f"count_instructions: {case} failed under valgrind:\n{out.stderr[-2000:]}")
    return int(found.group(1))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=list(CASES),
                        help="robot type:robots:control period, or a scenario file[:role=law,...]")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        print("count_instructions: valgrind is not on PATH", file=sys.stderr)
        return 2
    print("| case | million instructions per control step |\n|---|---:|")
    for case in args.cases:
        per_step = (count(case, LONG) - count(case, SHORT)) / (LONG - SHORT)
        print(f"| {case} | {per_step / 1e6:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
