"""What a worker does with a chunk of run specs: load the plugins, rebuild each scenario from its
text, run them as the worlds of one loop (`runner.run_worlds`). Runs in a worker process (local
engine) or on a Dask worker."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from formation_mj.batch.specs import RunSpec, scenario_of
from formation_mj.scenario.errors import ScenarioError

if TYPE_CHECKING:
    from formation_mj.runner import RunResult
    from formation_mj.scenario.schema import Scenario


@dataclass
class Outcome:
    """A finished (or lost) run as it comes back from a worker.

    Attributes:
        index: the spec's index; status: `ok` / `failed`; reason: why it failed.
        metrics: the metrics.json content (empty when the worker died).
        trajectory: the trajectory arrays (empty when the worker died).
        scenario_toml: the effective scenario as TOML (`scenario.toml` of the run folder).
        total_wall_s: worker time for the whole run, scenario rebuild and compile included (its
            share of its chunk's time when runs went as worlds of one loop).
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
    """Run one spec (a chunk of one). Never raises for a problem of the run itself: that is a failed outcome."""
    return execute_batch([spec])[0]


def execute_batch(specs: Sequence[RunSpec], threads: int = 1) -> list[Outcome]:
    """Run a chunk of specs as the worlds of one loop (`runner.run_worlds`), one outcome per spec
    in the order given; each is the outcome the spec gets alone, timing aside.

    A spec whose scenario is bad input fails alone; every other spec goes into one `run_worlds`
    call (which retries the runs of a batch that fails, world by world: the one place runs are
    retried), and a spec that asks for files (a rerun recording, a video) has them written from
    its result. `threads`: physics threads of the loop. Each outcome's `total_wall_s` is its share
    of the chunk's wall time. Never raises for a problem of a run: that is a failed outcome.
    """
    from formation_mj.runner import run_worlds

    start = time.perf_counter()
    outcomes: dict[int, Outcome] = {}
    try:
        _load_plugins(specs)
    except Exception as exc:  # every spec of the chunk needs these laws
        outcomes = {k: _failure(s, exc) for k, s in enumerate(specs)}
    else:
        scenarios: dict[int, Scenario] = {}
        for k, spec in enumerate(specs):
            try:
                scenarios[k] = _scenario(spec)
            except Exception as exc:  # this spec's input (or a bug building it): its own failure
                outcomes[k] = _failure(spec, exc)
        results = run_worlds(list(scenarios.values()), threads=threads, keep_errors=True) if scenarios else []
        for k, res in zip(scenarios, results, strict=True):
            outcomes[k] = _failure(specs[k], res) if isinstance(res, Exception) else _with_files(specs[k], res)
    share = (time.perf_counter() - start) / max(1, len(specs))  # each run's share of the chunk's time
    out = [outcomes[k] for k in range(len(specs))]
    for o in out:
        o.total_wall_s = share
    return out


def _load_plugins(specs: Sequence[RunSpec]) -> None:
    """Installed laws and the union of the specs' plugin files, loaded once per chunk."""
    from formation_mj.plugins import load_entry_points, load_plugins

    load_entry_points()  # once per worker process, as the CLI does
    plugins = list(dict.fromkeys(p for s in specs for p in s.plugins))
    if plugins:
        load_plugins(plugins)


def _scenario(spec: RunSpec) -> Scenario:
    """The spec's scenario with its plant, seed and duration applied."""
    from formation_mj.runner import with_overrides

    return with_overrides(scenario_of(spec), spec.plant, spec.seed, spec.duration)


def _with_files(spec: RunSpec, res: RunResult) -> Outcome:
    """The run's outcome, after writing the rerun recording and video its spec asks for."""
    from formation_mj.outcome import write_files
    from formation_mj.record.video import VideoSpec

    try:
        write_files(res, rerun=spec.rerun, video=spec.video, video_spec=VideoSpec(*spec.video_spec))
    except Exception as exc:  # a file the run could not write fails that run, not the batch
        return _failure(spec, exc)
    return _outcome(spec, res)


def _outcome(spec: RunSpec, res: RunResult) -> Outcome:
    return Outcome(spec.index, res.status, res.reason, res.metrics, res.trajectory, scenario_toml=res.effective)


def _failure(spec: RunSpec, exc: Exception) -> Outcome:
    """A run that did not start: bad input, or a bug named by its exception."""
    if isinstance(exc, ScenarioError):
        return Outcome(spec.index, "failed", f"bad input: {exc}")
    return Outcome(spec.index, "failed", f"{type(exc).__name__}: {exc}")
