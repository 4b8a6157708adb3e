"""Live viewing: MuJoCo's passive viewer on the running simulation, paced to real time."""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from formation_mj.scenario.schema import Scenario


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in ("darwin", "win32")


def run_with_viewer(sc: Scenario, *, duration: float | None = None, seed: int | None = None, plant: str | None = None) -> int:
    """Run with the passive viewer open; returns 2 (with a message) when there is no display."""
    if not has_display():
        print("error: --viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not set); run headless without "
              "--viewer, or record with --rerun FILE.rrd and open it elsewhere", file=sys.stderr)
        return 2
    if (plant or sc.plant) != "mujoco":
        print("error: --viewer shows the MuJoCo plant only", file=sys.stderr)
        return 2
    import mujoco.viewer

    from formation_mj.runner import run

    state: dict = {}

    def attach(plant: Any) -> None:
        state["viewer"] = mujoco.viewer.launch_passive(plant.model, plant.data)
        state["t0"] = time.perf_counter()

    def pace(t: float) -> None:
        viewer = state["viewer"]
        if not viewer.is_running():
            raise KeyboardInterrupt
        viewer.sync()
        lag = t - (time.perf_counter() - state["t0"])
        if lag > 0:
            time.sleep(lag)

    try:
        res = run(sc, duration=duration, seed=seed, plant="mujoco", progress=pace, on_start=attach)
    finally:
        if "viewer" in state:
            state["viewer"].close()
    print(f"{sc.name}: {res.status} {res.reason}")
    return 0 if res.ok else 3
