"""`formation-mj sweep`: Monte Carlo (seeds) and parameter sweeps of one scenario. Each
`key.path=v1,v2` sets a value in the scenario's TOML data, which is validated again."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from formation_mj.batch import WORLDS
from formation_mj.batch.compare import run_plan
from formation_mj.batch.execute import BatchResult
from formation_mj.batch.plan import Plan, plan_runs


def sweep(file: str, out: str | Path, *, params: Sequence[tuple[str, Sequence[Any]]] = (), seeds: int = 1,
          controllers: Mapping[str, Sequence[str]] | None = None, jobs: int = 1, duration: float | None = None,
          plant: str | None = None, plugins: Sequence[str] = (), rerun_dir: str | None = None,
          video_dir: str | None = None, video_spec: tuple[str, int, int, int] = ("top", 640, 480, 30),
          engine: str = "local", scheduler: str | None = None, force: bool = False, progress: bool | None = None,
          echo: Callable[[str], None] = print, figure_formats: Sequence[str] = ("png",), worlds: int = WORLDS,
          threads: int = 1, figure_width: float | None = None) -> tuple[Plan, BatchResult]:
    """Run the Cartesian product of the parameter values, `seeds` runs each.

    Args:
        file: the scenario file.
        out: results folder (resumed).
        params: (key path, values), e.g. ("controllers.l_psi_fl.alpha1", [1.0, 2.0]).
        seeds: Monte Carlo runs per parameter combination (seed + i).
        Other arguments as for `compare`.

    Raises:
        ScenarioError: a key path or value is invalid for the scenario (nothing has run).
        EngineUnavailable: the engine cannot run here (dask not installed).
    """
    plan = plan_runs([file], controllers=controllers, params=params, seeds=seeds, plant=plant, duration=duration,
                     plugins=plugins, rerun_dir=rerun_dir, video_dir=video_dir, video_spec=video_spec)
    result = run_plan(plan, out, title="formation-mj sweep", engine=engine, jobs=jobs, scheduler=scheduler, force=force,
                      progress=progress, echo=echo, figure_formats=figure_formats, worlds=worlds, threads=threads,
                      figure_width=figure_width)
    return plan, result
