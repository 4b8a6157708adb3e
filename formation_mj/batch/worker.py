"""What a worker does with one run spec: load the plugins, rebuild the scenario from its text,
call `runner.run`. Runs in a worker process (local engine) or on a Dask worker."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from formation_mj.batch.specs import RunSpec, scenario_of
from formation_mj.scenario.errors import ScenarioError


@dataclass
class Outcome:
    """A finished (or lost) run as it comes back from a worker.

    Attributes:
        index: the spec's index; status: `ok` / `failed`; reason: why it failed.
        metrics: the metrics.json content (empty when the worker died).
        trajectory: the trajectory arrays (empty when the worker died).
        scenario_toml: the effective scenario as TOML (`scenario.toml` of the run folder).
        total_wall_s: worker time for the whole run, scenario rebuild and compile included.
        lost: True when the worker died or the engine lost the run: the row is kept, but a rerun
            of the batch computes it again (a crash is not a property of the run).
    """

    index: int
    status: str
    reason: str
    metrics: dict[str, Any] = field(default_factory=dict)
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    total_wall_s: float = float("nan")
    lost: bool = False
    scenario_toml: str = ""  # the effective scenario (empty when the run did not start)


def lost(spec: RunSpec, reason: str) -> Outcome:
    return Outcome(spec.index, "failed", reason, lost=True)


def execute(spec: RunSpec) -> Outcome:
    """Run one spec. Never raises for a problem of the run itself: that is a failed outcome."""
    from formation_mj.plugins import load_entry_points, load_plugins
    from formation_mj.runner import run

    start = time.perf_counter()
    try:
        load_entry_points()  # once per worker process, as the CLI does
        if spec.plugins:
            load_plugins(spec.plugins)
        sc = scenario_of(spec)
        from formation_mj.record.video import VideoSpec

        res = run(sc, plant=spec.plant, seed=spec.seed, duration=spec.duration, rerun=spec.rerun, video=spec.video,
                  video_spec=VideoSpec(*spec.video_spec))
    except ScenarioError as exc:
        return Outcome(spec.index, "failed", f"bad input: {exc}", total_wall_s=time.perf_counter() - start)
    except Exception as exc:  # a bug anywhere in one run must not stop the batch
        return Outcome(spec.index, "failed", f"{type(exc).__name__}: {exc}", total_wall_s=time.perf_counter() - start)
    return Outcome(spec.index, res.status, res.reason, res.metrics, res.trajectory, time.perf_counter() - start,
                   scenario_toml=res.effective)
