"""`run(scenario, ...)`: the one entry point that the CLI, the batch tools and the tests call, and
`run_worlds(scenarios)`, which steps many runs side by side as worlds of one loop (a run alone is
a batch of one world). Both are a `Simulation` (formation_mj/simulation.py) reset and stepped to its
end with the scenarios' laws; the failures of a batch are retried here, and only here."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from formation_mj.outcome import RunResult, provenance, robot_columns, write_files, write_outputs, write_rerun
from formation_mj.prepare import Prepared, as_scenario, build_robots, check_budget, obstacles_for_laws, prepare, with_overrides
from formation_mj.record.video import VideoSpec
from formation_mj.scenario.schema import Scenario
from formation_mj.sim.loop import loop_key
from formation_mj.sim.mujoco_plant import MujocoPlant
from formation_mj.sim.nominal import NominalPlant
from formation_mj.simulation import Simulation

__all__ = ["Prepared", "RunResult", "as_scenario", "build_robots", "obstacles_for_laws", "prepare", "provenance",
           "robot_columns", "run", "run_worlds", "with_overrides", "write_outputs", "write_rerun"]


def run(
    scenario: Scenario | str | Path,
    *,
    plant: str | None = None,
    seed: int | None = None,
    duration: float | None = None,
    out: str | Path | None = None,
    rerun: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
    on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None,
    video: str | Path | None = None,
    video_spec: VideoSpec | None = None,
) -> RunResult:
    """Run a scenario headless and return its trajectory and metrics.

    Args:
        scenario: a `Scenario` or the path of a scenario file.
        plant: `mujoco` (physics) or `nominal` (the papers' own model); default: the scenario's.
        seed: overrides the scenario's seed; duration: overrides its duration [s].
        out: folder for `metrics.json`, `trajectory.npz` and the effective `scenario.toml` (written
            atomically).
        rerun: path of a rerun `.rrd` recording to write.
        progress: called with the simulated time after each control step.
        on_start: called with the plant before the first step (the live viewer attaches here).
        video: path of an mp4 to render the run into (`record.video`; MuJoCo must have been
            imported with an offscreen GL backend, see `video.select_backend`).
        video_spec: camera, frame size and rate of the video (default: top camera, 640 x 480, 30 fps).

    Raises:
        ScenarioError: the scenario is malformed (the run does not start).
    """
    sc = with_overrides(as_scenario(scenario), plant, seed, duration)
    check_budget(sc, rerun is not None)
    res = _run_batch([sc], progress=progress, on_start=on_start)[0]
    if out is not None:
        res.out = write_outputs(res, out)
    write_files(res, rerun=rerun, video=video, video_spec=video_spec)
    return res


def run_worlds(scenarios: Sequence[Scenario | str | Path], *, plant: str | None = None, duration: float | None = None,
               threads: int = 1, progress: Callable[[float], None] | None = None,
               on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None,
               keep_errors: bool = False) -> list[Any]:
    """Run scenarios side by side as the worlds of one loop: one `RunResult` per scenario, each
    identical (bit for bit, timing aside) to the scenario run alone with `run`.

    Scenarios of one plant, control period and number of steps share a batch; any other
    difference (seed, start jitter, gains, laws, perturbations, noise, faults, obstacles) is
    the worlds' own. A world that fails stops alone and is reported with its reason.
    `threads`: physics threads per batch (MuJoCo releases the GIL; results do not depend on it).
    `on_start`: called with each world's plant before the first step.
    `keep_errors`: a run that raises (bad input found while composing it, or a bug) takes the
    exception's place in the list, and the others run on (the batch tools); else it is raised.
    A batch that raises runs again world by world, so only the run at fault is lost.

    Raises:
        ScenarioError: a scenario is malformed (nothing runs).
    """
    scs = [with_overrides(as_scenario(s), plant, None, duration) for s in scenarios]
    for sc in scs:
        check_budget(sc, False)
    batches: dict[tuple, list[int]] = {}
    for i, sc in enumerate(scs):
        batches.setdefault(loop_key(sc), []).append(i)
    results: list[RunResult | Exception | None] = [None] * len(scs)
    for members in batches.values():
        batch = _run_batch([scs[i] for i in members], threads=threads, progress=progress, on_start=on_start,
                           keep_errors=keep_errors)
        for i, res in zip(members, batch, strict=True):
            results[i] = res
    return results


def _run_batch(scs: Sequence[Scenario], *, threads: int = 1, progress: Callable[[float], None] | None = None,
               on_start: Callable[[MujocoPlant | NominalPlant], None] | None = None,
               keep_errors: bool = False) -> list[Any]:
    """One Simulation over the scenarios' worlds, and the one place where runs are retried: worlds
    it interrupts (another world's law error stopped the loop) run again without the failed one,
    each alone when the law did not say which robot failed; a batch that raises runs world by
    world, so that only the run at fault raises (or, with `keep_errors`, is its exception)."""
    results: list[Any] = [None] * len(scs)
    pending, alone = list(range(len(scs))), False
    while pending:
        if alone and len(pending) > 1:
            for i in pending:
                results[i] = _run_batch([scs[i]], on_start=on_start, keep_errors=keep_errors)[0]
            break
        try:
            sim = Simulation([scs[i] for i in pending], threads=threads, progress=progress, on_start=on_start).run()
        except Exception as exc:
            if len(pending) > 1:  # whose run is it: each alone
                alone = True
                continue
            if not keep_errors:
                raise
            results[pending[0]] = exc
            break
        finished = [j for j, status in enumerate(sim.statuses) if status != "interrupted"]
        for j, res in zip(finished, sim.result(worlds=finished), strict=True):
            results[pending[j]] = res
        again = [i for j, i in enumerate(pending) if j not in finished]
        pending, alone = again, sim.loop.rerun_alone
    return results
