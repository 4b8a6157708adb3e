"""`formation-mj compare`: scenarios x controllers x seeds, headless and in parallel, into one
results folder (results.csv, timings.csv, results.md, figures, report.md)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from formation_mj.batch import WORLDS
from formation_mj.batch.engine import make_engine
from formation_mj.batch.execute import BatchResult, run_batch
from formation_mj.batch.plan import Plan, plan_runs
from formation_mj.batch.report import write_reports
from formation_mj.progress import progress as make_progress


def run_plan(plan: Plan, out: str | Path, *, title: str, engine: str = "local", jobs: int = 1,
             scheduler: str | None = None, force: bool = False, progress: bool | None = None,
             echo: Callable[[str], None] = print, figure_formats: Sequence[str] = ("png",), worlds: int = WORLDS,
             threads: int = 1, figure_width: float | None = None) -> BatchResult:
    """Run a planned batch (resuming what `out` already holds) and write its reports, the figures
    in each of `figure_formats` (png, pdf, svg); `worlds` runs per chunk of a worker (the worlds of
    one loop: results do not depend on it), `threads` physics threads per chunk; figures
    `figure_width` inches wide (None: each panel at its natural size)."""
    for file in plan.seedless:
        print(f"warning: {file}: its seeds cannot change anything (no start jitter, sensor noise, parameter "
              "uncertainty or radio jitter/loss): every seed repeats the same run", file=sys.stderr)
    for note in plan.not_applicable:
        print(f"note: {note}: not run", file=sys.stderr)
    with make_engine(engine, jobs, scheduler) as eng:
        result = run_batch(plan.specs, out, eng, provenance=plan.provenance, force=force, progress=progress, echo=echo,
                           worlds=worlds, threads=threads)
    # the figures of a large batch take tens of seconds: progress lines go on meanwhile
    bar = make_progress(1, "reports", "figures and reports", enabled=progress)
    try:
        write_reports(plan, result, out, title, formats=figure_formats, figure_width=figure_width)
    finally:
        if bar is not None:
            bar.update(1)
            bar.close()
    return result


def compare(files: Sequence[str], out: str | Path, *, controllers: Mapping[str, Sequence[str]] | None = None,
            params: Sequence[tuple[str, Sequence[Any]]] = (),
            seeds: int = 1, jobs: int = 1, duration: float | None = None, plant: str | None = None,
            plugins: Sequence[str] = (), rerun_dir: str | None = None, engine: str = "local",
            video_dir: str | None = None, video_spec: tuple[str, int, int, int] = ("top", 640, 480, 30),
            scheduler: str | None = None, force: bool = False, progress: bool | None = None,
            echo: Callable[[str], None] = print, figure_formats: Sequence[str] = ("png",), worlds: int = WORLDS,
            threads: int = 1, figure_width: float | None = None) -> tuple[Plan, BatchResult]:
    """Compare laws on scenarios: every (scenario, leader law, follower law, seed) is one run.

    Args:
        files: scenario files.
        out: results folder; what it already holds for the same runs is reused.
        controllers: role -> laws to compare (absent role: each file's own choice).
        params: (key path, values) varied for every file as well (`--safety-filter cbf,none`).
        seeds: runs per combination; run i uses the scenario's seed + i.
        jobs: worker processes (or Dask workers of a LocalCluster).
        duration, plant: overrides for every run.
        plugins: plugin files with user laws.
        rerun_dir: folder for one rerun recording per run.
        video_dir: folder for one mp4 per run; video_spec: (camera, width, height, fps).
        engine, scheduler: `local` or `dask` (and a scheduler address).
        force: recompute runs even where results exist.
        figure_formats: figure files written, any of png (200 dpi), pdf, svg.
        figure_width: width of every figure [in] (3.5 a journal column, 7.16 a page); None:
            each panel at its natural size.
        worlds: runs a worker steps side by side as the worlds of one loop (1: one run at a
            time); every run's results are the same whatever the value.
        threads: physics threads per worker (`jobs x threads` should not exceed the cores).

    Raises:
        ScenarioError: bad input (nothing has run).
        EngineUnavailable: the engine cannot run here.
    """
    plan = plan_runs(files, controllers=controllers, params=params, seeds=seeds, plant=plant, duration=duration, plugins=plugins,
                     rerun_dir=rerun_dir, video_dir=video_dir, video_spec=video_spec)
    result = run_plan(plan, out, title="formation-mj compare", engine=engine, jobs=jobs, scheduler=scheduler,
                      force=force, progress=progress, echo=echo, figure_formats=figure_formats, worlds=worlds,
                      threads=threads, figure_width=figure_width)
    return plan, result
