"""`debug()`'s end-of-script report in the original's wording, with formation-mj's contact lines, and
the files a script leaves in its output folder (robotarium.json, robotarium.npz)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.robotarium.checks import COUNTS
from formation_mj.robotarium.constants import Constants as C


def debug_text(errors: Mapping[str, int], iterations: int) -> str:
    """What `debug()` prints: the original's verdict lines; physical contacts are hard errors too."""
    get = errors.get
    too_close, outside, actuator = get("robots_too_close", 0), get("robots_outside_boundaries", 0), \
        get("exceeded_actuator_limits", 0)
    touched, walls = get("robot_contacts", 0), get("obstacle_contacts", 0)
    hard = too_close + outside + touched + walls
    lines = [f"Your simulation took approximately {iterations * C.TIME_STEP:.2f} real seconds to execute.\n"]
    if hard == 0 and actuator == 0:
        lines.append("No errors or warnings in your simulation!  Your script will run on the Robotarium!\n")
    elif hard == 0:
        lines += ["No hard errors detected, your script will run on the Robotarium!\n",
                  f"WARNING: {actuator} out of {iterations} (~{100 * actuator / max(iterations, 1):.0f}%) timesteps had "
                  "velocity command(s) exceed actuator limits.\n"
                  "         A large percentage of exceeded actuator commands will cause noticeable\n"
                  "         differences between this simulation and the physical Robotarium."]
    else:
        lines += ["Errors detected, your script will NOT run on the Robotarium!\n", "Errors:"]
        for n, what in ((too_close, "where robots were too close (potential collision)"),
                        (outside, "where robots were outside boundaries"),
                        (touched, "where robots touched each other (physical contact)"),
                        (walls, "where robots touched a wall or obstacle (physical contact)")):
            if n:
                lines.append(f"\t Simulation had {n} time steps {what}.")
        if actuator:
            lines.append(f"\t Simulation had {actuator} time steps where velocity command(s) exceeded actuator limits.")
        lines.append("\nPlease fix the noted errors in your simulation; otherwise, your experiment will be rejected.")
    return "\n".join(lines)


def summary_of(errors: Mapping[str, int], iterations: int, plant: str) -> dict[str, Any]:
    """The counts (every key of `COUNTS`), the steps, their time and the report text."""
    return {"plant": plant, "iterations": iterations, "time_s": iterations * C.TIME_STEP,
            "counts": {k: int(errors.get(k, 0)) for k in COUNTS}, "debug": debug_text(errors, iterations)}


def write(folder: Path, errors: Mapping[str, int], iterations: int, plant: str, history: Mapping[str, list]) -> None:
    """robotarium.json (the counts, steps and report) and robotarium.npz (per script step: the poses
    `get_poses` returned, the commands set before and after the threshold)."""
    folder.mkdir(parents=True, exist_ok=True)
    summary = summary_of(errors, iterations, plant)
    (folder / "robotarium.json").write_text(json.dumps(summary, indent=2) + "\n")
    arrays: dict[str, Any] = {k: np.array(v, float) for k, v in history.items()}
    np.savez(folder / "robotarium.npz", **arrays)
