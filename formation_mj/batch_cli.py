"""Sub-commands of the batch tools (compare, sweep, view): argument parsing and printing only.

Exit status (formation_mj/exit_codes.py): 0 all runs ok; 2 bad input (nothing ran); 3 some runs
failed (their rows say why); 4 every run completed but in some the robots touched, under
`--fail-on-collision` or the scenario's `[safety] fail_on_collision` (a contact the scenario
declares expected does not count); 130 interrupted (finished runs are kept; the same command resumes).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from formation_mj.batch.execute import BatchResult
    from formation_mj.batch.plan import Plan

from formation_mj import cli_args
from formation_mj.batch import WORLDS
from formation_mj.cli_args import add_command, add_controller, add_plugin, add_scenarios
from formation_mj.exit_codes import EXIT_BAD_INPUT, EXIT_COLLISION, EXIT_RUN_FAILED
from formation_mj.paths import DEFAULT_ROOT, check_output_dir, safe_join, sanitise_name
from formation_mj.scenario.errors import ScenarioError


def cmd_view(args: argparse.Namespace) -> int:
    from formation_mj.record.rerun_log import view

    if not Path(args.file).is_file():
        raise ScenarioError(f"no recording at {args.file}: expected an .rrd file", "FILE")
    return view(args.file)


def _dask_missing(engine: str) -> bool:
    if engine != "dask":
        return False
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        from formation_mj.batch.engine import DASK_HINT

        print(f"error: {DASK_HINT}", file=sys.stderr)
        return True
    return False


def _rerun_dir(path: str | None) -> str | None:
    if path is None:
        return None
    check_output_dir(path, "--rerun-dir")
    import importlib.util

    if importlib.util.find_spec("formation_mj.record.rerun_log") is None:
        print("rerun recordings skipped: formation_mj.record.rerun_log is not available", file=sys.stderr)
        return None
    return path


def _figure_width(text: str | None) -> float | None:
    from formation_mj.batch.style import parse_width

    try:
        return None if text is None else parse_width(text)
    except ValueError as exc:
        raise ScenarioError(str(exc), "--figure-width") from None


def _figure_formats(text: str) -> tuple[str, ...]:
    from formation_mj.batch.style import parse_formats

    try:
        return parse_formats(text)
    except ValueError as exc:
        raise ScenarioError(str(exc), "--figure-format") from None


def _jobs(args: argparse.Namespace) -> int:
    """--jobs, or as many workers as the cores hold at --threads each; jobs x threads must fit the
    cores of this machine (not checked for a remote --scheduler: its workers run elsewhere).

    Raises:
        ScenarioError: jobs x threads is more than the cores.
    """
    cores = max(1, os.cpu_count() or 1)
    jobs = args.jobs if args.jobs is not None else max(1, cores // args.threads)
    if jobs * args.threads > cores and not args.scheduler:
        raise ScenarioError(f"{jobs} jobs x {args.threads} threads needs {jobs * args.threads} cores and this machine "
                            f"has {cores}: expected jobs x threads <= {cores}", "--jobs" if args.jobs else "--threads")
    return jobs


def _finish(plan: Plan, result: BatchResult, out: Path, fail_on_collision: bool) -> int:
    from formation_mj.safety import collision_fails

    n = len(result.specs)
    ok = sum(r["row"]["status"] == "ok" for r in result.records)
    print(f"{n} runs: {ok} ok, {n - ok} failed ({result.ran} run now, {result.skipped} skipped as already done)")
    print(f"wrote {out / 'results.csv'}, {out / 'timings.csv'}, {out / 'results.md'}, {out / 'report.md'}")
    for row in result.failed:
        print(f"failed: {row['run_id']}: {row['reason']}", file=sys.stderr)
    asked = {spec.run_id: fail_on_collision or plan.scenarios[spec.index].fail_on_collision for spec in plan.specs}
    touched = [r["row"] for r in result.records if collision_fails(r["row"], asked[r["row"]["run_id"]])]
    for row in touched:
        print(f"robots touched: {row['run_id']}", file=sys.stderr)
    return EXIT_RUN_FAILED if ok < n else EXIT_COLLISION if touched else 0


def _run(kind: str, args: argparse.Namespace) -> int:
    from formation_mj.batch.engine import EngineUnavailable
    from formation_mj.batch.plan import parse_controllers

    if args.scheduler:  # before importing dask or planning: an unreachable address fails at once
        from formation_mj.batch.engine import check_scheduler

        try:
            check_scheduler(args.scheduler)
        except EngineUnavailable as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if _dask_missing(args.engine):
        return EXIT_BAD_INPUT
    jobs = _jobs(args)
    video = {}
    if args.video_dir:
        from formation_mj.video_cli import video_spec

        check_output_dir(args.video_dir, "--video-dir")
        video = dict(video_dir=args.video_dir, video_spec=video_spec(args, "--video-dir"))
    controllers = parse_controllers(args.controller)
    filters = cli_args.safety_filter_values(args.safety_filter)
    variants = [("safety.filter.type", filters)] if filters else []  # a sweep parameter: run ids and resume keys
    if args.out:
        check_output_dir(args.out, "--out")
    common = dict(seeds=args.seeds, controllers=controllers, jobs=jobs, worlds=args.worlds, threads=args.threads,
                  duration=args.duration,
                  figure_formats=_figure_formats(args.figure_format), figure_width=_figure_width(args.figure_width),
                  plant=args.plant, plugins=args.plugin or (), rerun_dir=_rerun_dir(args.rerun_dir),
                  engine=args.engine, scheduler=args.scheduler, force=args.force,
                  progress=False if args.quiet else None, **video)
    try:
        if kind == "compare":
            from formation_mj.batch.compare import compare

            out = Path(args.out) if args.out else safe_join(DEFAULT_ROOT, "compare")
            plan, result = compare(args.scenario, out, params=variants, **common)
        else:
            from formation_mj.batch.keypath import parse_param
            from formation_mj.batch.sweep import sweep

            params = [parse_param(p) for p in args.param or ()] + variants
            out = Path(args.out) if args.out else safe_join(DEFAULT_ROOT, f"sweep_{sanitise_name(Path(args.scenario).stem)}")
            plan, result = sweep(args.scenario, out, params=params, **common)
    except EngineUnavailable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return _finish(plan, result, out, args.fail_on_collision)


def cmd_compare(args: argparse.Namespace) -> int:
    return _run("compare", args)


def cmd_sweep(args: argparse.Namespace) -> int:
    return _run("sweep", args)


def _common(p: argparse.ArgumentParser) -> None:
    add_controller(p, "--controllers", single=False)
    cli_args.add_safety_filter(p, single=False)
    p.add_argument("--seeds", type=cli_args.positive_int, default=1, metavar="N",
                   help="runs per combination; run i uses the scenario seed + i")
    p.add_argument("--jobs", type=cli_args.positive_int, metavar="N",
                   help="parallel workers, >= 1; jobs x threads must not exceed the CPU cores "
                        "(default: cores // threads, at least 1)")
    p.add_argument("--worlds", type=cli_args.positive_int, default=WORLDS, metavar="N",
                   help=f"runs a worker steps side by side as the worlds of one loop (default {WORLDS}; "
                        "1: one run at a time); every run's results are the same for any N")
    p.add_argument("--threads", type=cli_args.positive_int, default=1, metavar="T",
                   help="physics threads per worker (default 1); jobs x threads must not exceed the CPU cores")
    p.add_argument("--duration", type=cli_args.duration, metavar="S",
                   help="simulated seconds of every run (default: each scenario's)")
    p.add_argument("--plant", choices=("mujoco", "nominal"), help="physics or the papers' nominal model")
    add_plugin(p, "; workers load it too")
    p.add_argument("--rerun-dir", type=cli_args.path, metavar="DIR", help="write one rerun recording per run into DIR")
    p.add_argument("--engine", choices=("local", "dask"), default="local",
                   help="local worker processes, or dask.distributed")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://host:8786 (default: a LocalCluster); "
                        "an address where nothing answers within 10 s is bad input")
    p.add_argument("--force", action="store_true", help="recompute runs whose results exist")
    p.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    p.add_argument("--fail-on-collision", action="store_true",
                   help="exit 4 when robots touched in some run and none failed "
                        "(not for a contact the scenario declares expected)")
    p.add_argument("--video-dir", type=cli_args.path, metavar="DIR",
                   help="render one mp4 per run into DIR (offscreen, EGL or OSMesa)")
    from formation_mj import video_cli

    video_cli.add_options(p)
    p.add_argument("--figure-format", default="png", metavar="png,pdf,svg",
                   help="figure files to write, comma-separated (default png, at 200 dpi)")
    p.add_argument("--figure-width", metavar="single|double|INCHES",
                   help="width of every figure: single (3.5 in, a journal column), double (7.16 in) or inches; "
                        "text at 8-9 pt (default: each panel at its natural size)")


def cmd_bench(args: argparse.Namespace) -> int:
    from formation_mj.bench import main
    from formation_mj.paths import check_output_file

    if args.json:
        check_output_file(args.json, "--json")
    return main(args)


def add_commands(sub: argparse._SubParsersAction) -> None:
    c = add_command(sub, "compare", cmd_compare,
                    "run scenarios x controllers x seeds in parallel; tables, figures, report",
                    "Run scenarios x controllers x seeds in parallel; write tables, figures, a report.")
    add_scenarios(c, many=True)
    c.add_argument("--out", type=cli_args.path, metavar="DIR", help="results folder (default runs/compare); rerunning resumes")
    _common(c)

    s = add_command(sub, "sweep", cmd_sweep, "Monte Carlo and parameter sweeps of one scenario",
                    "Monte Carlo and parameter sweeps of one scenario.")
    add_scenarios(s)
    s.add_argument("--param", action="append", metavar="KEY.PATH=V1,V2,...",
                   help="values for a key of the scenario's TOML (repeatable: Cartesian product)")
    s.add_argument("--out", type=cli_args.path, metavar="DIR",
                   help="results folder (default runs/sweep_<scenario>); rerunning resumes")
    _common(s)

    b = add_command(sub, "bench", cmd_bench,
                    "formation-mj's overhead against raw MuJoCo stepping; many-robot scenes; batch",
                    "formation-mj's overhead against raw MuJoCo stepping; many-robot scenes; batch.")
    b.add_argument("--json", type=cli_args.path, metavar="FILE",
                   help="also write the results as JSON")
    b.add_argument("--quick", action="store_true", help="few robots, short runs: a smoke test, not a measurement")

    v = add_command(sub, "view", cmd_view, "open a rerun recording (or say how to open it)",
                    "Open a rerun recording in the rerun viewer, or say how to open it.")
    v.add_argument("file", type=cli_args.path, metavar="FILE", help="the .rrd recording")
