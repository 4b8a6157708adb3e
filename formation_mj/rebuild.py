"""A finished run read back from its folder (`scenario.toml`, `trajectory.npz`, `metrics.json`):
what `formation-mj record` rebuilds a recording from, with nothing but the folder."""

from __future__ import annotations

import json
from pathlib import Path

from formation_mj.record.files import read_npz
from formation_mj.runner import RunResult, prepare
from formation_mj.scenario.effective import FILE_NAME
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import load_scenario

NEEDED = (FILE_NAME, "trajectory.npz", "metrics.json")


def load_run(folder: str | Path) -> RunResult:
    """The run of a folder written by `formation-mj run --out` or a batch (`runs/<run_id>/`).

    The scene is composed and compiled again from the effective scenario, so the model is the one
    the run simulated (the scenario names its plugin laws: load those plugins first).

    Raises:
        ScenarioError: the folder lacks one of its files, or they cannot be read.
    """
    folder = Path(folder)
    for name in NEEDED:
        if not (folder / name).is_file():
            raise ScenarioError(f"not a run folder: no {name} (expected {', '.join(NEEDED)})", file=str(folder))
    sc = load_scenario(folder / FILE_NAME)
    try:
        traj = read_npz(folder / "trajectory.npz")
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"cannot read the run's files: {exc}", file=str(folder)) from None
    prep = prepare(sc)
    return RunResult(sc, str(metrics.get("status", "")), str(metrics.get("reason", "")), traj, metrics, prep.model,
                     prep.params, out=folder, effective=(folder / FILE_NAME).read_text(encoding="utf-8"))
