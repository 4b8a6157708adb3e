"""`formation-mj`: parses arguments, calls the runner or the batch tools, prints. No logic of its own.

Exit status: 0 success; 2 bad input (a message naming the file and key, no traceback);
3 a run failed (diverged, or a law raised); 4 the run completed but robots touched, under
`--fail-on-collision` or `[safety] fail_on_collision` (not for a contact the scenario declares in
`[safety] expected_contact`); 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from formation_mj import __version__
from formation_mj.resources import claims_file, scenario_dir, shipped_scenarios
from formation_mj.scenario.errors import ScenarioError

EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_COLLISION = 2, 3, 4
EXIT_CODES = ("exit status: 0 ok; 1 an audit verdict differs from its expectation; 2 bad input; 3 a run failed; "
              "4 runs completed but robots touched (--fail-on-collision); 130 interrupted")
SCENARIO_DIR = scenario_dir()  # kept for code that imports it; formation_mj.resources is the source


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own exit status is 2 as well
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _controllers(values: Sequence[str] | None) -> dict[str, str]:
    out = {}
    for v in values or ():
        role, sep, law = v.partition("=")
        if not sep or not law:
            raise ScenarioError(f"expected ROLE=NAME (e.g. follower=apf), got {v!r}", "--controller")
        out[role] = law
    return out


def _load_plugins(paths: Sequence[str] | None) -> None:
    if paths:
        from formation_mj.plugins import load_plugins

        load_plugins(paths)


def cmd_run(args: argparse.Namespace) -> int:
    spec = None
    if args.video:
        from formation_mj.video_cli import video_spec

        spec = video_spec(args, "--video")  # before MuJoCo is imported: it picks its GL backend then
    from formation_mj.report import print_summary
    from formation_mj.runner import run
    from formation_mj.scenario.schema import load_scenario

    _load_plugins(args.plugin)
    sc = load_scenario(args.scenario, controllers=_controllers(args.controller))
    out = Path(args.out) if args.out else Path("runs") / sc.name
    if args.viewer:
        from formation_mj.viewer import run_with_viewer

        return run_with_viewer(sc, duration=args.duration, seed=args.seed, plant=args.plant)
    progress = _progress_bar(args.duration or sc.duration, args.quiet)
    try:
        from formation_mj.record.video import VideoSpec

        res = run(sc, plant=args.plant, seed=args.seed, duration=args.duration, out=out, rerun=args.rerun,
                  progress=progress.update_to if progress else None, video=args.video,
                  video_spec=VideoSpec(*spec) if spec else None)
    finally:
        if progress:
            progress.close()
    print_summary(res.metrics, file=sys.stdout)
    print(f"wrote {out / 'metrics.json'}, {out / 'trajectory.npz'} and {out / 'scenario.toml'}"
          + (f" and {args.rerun}" if args.rerun else "") + (f" and {args.video}" if args.video else ""))
    if not res.ok:
        print(f"run failed: {res.reason}", file=sys.stderr)
        return EXIT_RUN_FAILED
    from formation_mj.safety import collision_fails

    if collision_fails(res.metrics, args.fail_on_collision or sc.fail_on_collision):
        print("robots touched (--fail-on-collision)", file=sys.stderr)
        return EXIT_COLLISION
    return 0


def _progress_bar(total: float, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    class Bar(tqdm):
        def update_to(self, t: float) -> None:
            self.update(t - self.n)

    return Bar(total=total, unit="sim-s", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim-s [{elapsed}<{remaining}]",
               file=sys.stderr, leave=False)


def cmd_validate(args: argparse.Namespace) -> int:
    from formation_mj.runner import build_robots, prepare
    from formation_mj.scenario.schema import load_scenario

    _load_plugins(args.plugin)
    for path in args.scenario:
        sc = load_scenario(path, controllers=_controllers(args.controller))
        build_robots(sc, prepare(sc).params)
        print(f"{path}: ok ({len(sc.robots)} robots, {sc.duration:g} s, plant {sc.plant})")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from formation_mj.record.files import atomic_write_text
    from formation_mj.runner import prepare
    from formation_mj.scenario.schema import load_scenario

    prep = prepare(load_scenario(args.scenario))
    atomic_write_text(args.file, prep.mjcf_root.to_xml_string())
    print(f"wrote {args.file}: {prep.model.nbody} bodies, {prep.model.nu} actuators; "
          f"open with: python -m mujoco.viewer --mjcf {args.file}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from formation_mj.record.rebuild import load_run
    from formation_mj.runner import write_rerun

    _load_plugins(args.plugin)
    res = load_run(args.run_dir)
    out = Path(args.out) if args.out else Path(args.run_dir) / "recording.rrd"
    write_rerun(res, out)
    print(f"wrote {out} from {Path(args.run_dir) / 'trajectory.npz'} and {Path(args.run_dir) / 'scenario.toml'}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from formation_mj.control.registry import all_controllers
    from formation_mj.robots.types import ROBOT_TYPES
    from formation_mj.scenario.profiles import REFERENCE_TYPES

    _load_plugins(args.plugin)
    print("Scenarios (shipped; run one by name, e.g. formation-mj run triangle_line):")
    for p in shipped_scenarios():
        print(f"  {p.stem}")
    print("\nRobot types and presets:")
    for rt in ROBOT_TYPES.values():
        print(f"  {rt.name} {rt.kind}: {rt.description}; fidelity: {', '.join(rt.fidelities)}")
        for name, preset in rt.presets.items():
            print(f"    {name:10s} {preset.description}")
    print("\nControllers:")
    for role in ("leader", "follower"):
        print(f"  {role}:")
        for name, law in all_controllers().items():
            if law.role == role:
                print(f"    {name:20s} {law.description}\n    {'':20s} source: {law.source}")
    print("\nReference profiles:")
    for name, desc in REFERENCE_TYPES.items():
        print(f"  {name:12s} {desc}")
    return 0


def cmd_audit(args: argparse.Namespace) -> int:
    from formation_mj.audit import run_audit

    return run_audit(args)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="formation-mj", description="MuJoCo testbed for leader-follower formation control.",
                epilog=EXIT_CODES)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run one scenario headless; writes metrics.json and trajectory.npz",
                       epilog=EXIT_CODES)
    r.add_argument("scenario")
    r.add_argument("--out", help="output folder (default runs/<scenario name>)")
    r.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    r.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    r.add_argument("--plant", choices=("mujoco", "nominal"), help="physics or the papers' nominal model")
    r.add_argument("--controller", action="append", metavar="ROLE=NAME", help="use law NAME for every leader/follower")
    r.add_argument("--rerun", metavar="FILE.rrd", help="also write a rerun recording")
    r.add_argument("--video", metavar="FILE.mp4", help="also render the run offscreen into an H.264 video")
    r.add_argument("--viewer", action="store_true", help="watch the live simulation in MuJoCo's viewer (needs a display)")
    r.add_argument("--plugin", action="append", metavar="FILE.py", help="load user laws from a Python file")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--fail-on-collision", action="store_true", help="exit 4 when robots touched (unless expected)")
    from formation_mj import video_cli

    video_cli.add_options(r)
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("validate", help="check scenario files without running them")
    v.add_argument("scenario", nargs="+")
    v.add_argument("--controller", action="append", metavar="ROLE=NAME", help="check with law NAME for every leader/follower")
    v.add_argument("--plugin", action="append", metavar="FILE.py")
    v.set_defaults(func=cmd_validate)

    e = sub.add_parser("export", help="write the composed scene as one MJCF file")
    e.add_argument("scenario")
    e.add_argument("file")
    e.set_defaults(func=cmd_export)

    rc = sub.add_parser("record", help="rebuild a run's rerun recording from its folder (trajectory.npz, scenario.toml)")
    rc.add_argument("run_dir", metavar="RUN_DIR")
    rc.add_argument("--out", metavar="FILE.rrd", help="recording to write (default RUN_DIR/recording.rrd)")
    rc.add_argument("--plugin", action="append", metavar="FILE.py", help="plugin files whose laws the scenario names")
    rc.set_defaults(func=cmd_record)

    ls = sub.add_parser("list", help="scenarios, robot types and presets, controllers, reference profiles")
    ls.add_argument("--plugin", action="append", metavar="FILE.py")
    ls.set_defaults(func=cmd_list)

    au = sub.add_parser("audit", help="check the seeds' claims on both plants; writes audit.md")
    au.add_argument("--claims", default=str(claims_file()), help="the claims file (default: the shipped claims.toml)")
    au.add_argument("--out", default="audit", help="output folder (default audit/)")
    au.add_argument("--quick", action="store_true", help="shortened runs checked against the quick expectations (CI)")
    au.add_argument("--plant", choices=("nominal", "mujoco"), action="append", help="only this plant")
    au.add_argument("--only", action="append", metavar="ID", help="only these claim ids")
    au.add_argument("--jobs", type=int, default=min(4, len(os.sched_getaffinity(0))) if hasattr(os, "sched_getaffinity")
                    else 1, metavar="N", help="worker processes for the runs (default: the usable CPUs, at most 4)")
    au.set_defaults(func=cmd_audit)

    from formation_mj import batch_cli

    batch_cli.add_commands(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
