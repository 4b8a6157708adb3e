"""`formation-mj bench`'s safety-filter row: what the centralised filter costs a batch of worlds.
W worlds of the bench's diff-drive formation (a 2 mm / 0.5 deg start jitter of the followers,
each world its own seed) stepped by one `Simulation`, with `[safety] filter` on and off, the two
interleaved in one process so that a change in the machine's load hits both; the ratio is the
issue's target (at most 1.3)."""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from formation_mj.bench.measure import formation_scenario
from formation_mj.scenario.schema import parse_scenario
from formation_mj.simulation import Simulation

TARGET = 1.3


def _simulation(worlds: int, robots: int, control_hz: int, steps: int, filtered: bool) -> Simulation:
    data = formation_scenario("diffdrive", robots, duration=steps / control_hz, control_period=1.0 / control_hz)
    data["start_jitter"] = {"position_m": 0.002, "heading_deg": 0.5, "robots": "followers"}
    if filtered:
        data["safety"] = {"filter": {"form": "centralised"}}
    return Simulation(parse_scenario(data, name=data["name"]), seeds=range(worlds))


def filter_timing(worlds: int = 16, robots: int = 5, control_hz: int = 100, steps: int = 200,
                  repeats: int = 5) -> dict[str, Any]:
    """Median wall seconds per control step over `repeats` interleaved runs of `steps` steps each,
    `on` (filtered) and `off`; `ratio` = on / off, the filter's solves and changed commands, and
    whether the two runs' poses agree (they must where the filter changed nothing)."""
    sims = {"off": _simulation(worlds, robots, control_hz, steps, False),
            "on": _simulation(worlds, robots, control_hz, steps, True)}
    times: dict[str, list[float]] = {"off": [], "on": []}
    for _ in range(repeats):
        for key, sim in sims.items():
            sim.reset(seed=0)
            start = time.perf_counter()
            for _ in range(steps):
                sim.step()
            times[key].append((time.perf_counter() - start) / steps)
    results = {key: sim.result() for key, sim in sims.items()}
    changed = sum(int(r.trajectory["filter_changed"].sum()) for r in results["on"])
    same = all(np.array_equal(a.trajectory["pose"], b.trajectory["pose"], equal_nan=True)
               for a, b in zip(results["off"], results["on"], strict=True))
    out: dict[str, Any] = {key: statistics.median(v) for key, v in times.items()}
    out.update(worlds=worlds, robots=robots, control_hz=control_hz, steps=steps, repeats=repeats,
               ratio=out["on"] / out["off"], target=TARGET, changed_commands=changed, identical_poses=same)
    return out


def measure_safety_filter(quick: bool, note: Any) -> dict[str, Any]:
    """The bench row (16 worlds x 5 robots at 100 Hz, 200 steps, median of 5; quick: 2 worlds x 3
    robots, 5 steps, 2 repeats)."""
    note("bench: safety filter")
    if quick:
        return filter_timing(worlds=2, robots=3, steps=5, repeats=2)
    return filter_timing()


def format_row(row: dict[str, Any]) -> str:
    """The printed line of the row."""
    return (f"safety filter: {row['worlds']} worlds x {row['robots']} diff-drive robots at {row['control_hz']} Hz, "
            f"centralised: on {row['on'] * 1e3:.2f} ms, off {row['off'] * 1e3:.2f} ms per control step "
            f"(on / off {row['ratio']:.3f}, target {row['target']:g}; {row['changed_commands']} commands changed, "
            f"poses {'identical' if row['identical_poses'] else 'differ'})")
