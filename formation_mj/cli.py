"""`formation-mj`: parses arguments, calls the runner or the batch tools, prints. No logic of its own.

Exit status (formation_mj/exit_codes.py, listed by `--help`): 0 success; 1 an audit verdict
differs from its stored expectation; 2 bad input (one line naming the file and key or the
option, no traceback); 3 a run failed (diverged, a MuJoCo warning, or a law raised); 4 the runs
completed but robots touched, under --fail-on-collision; 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from formation_mj import cli_args
from formation_mj.cli_args import add_command, add_controller, add_plugin, add_scenarios
from formation_mj.exit_codes import EPILOG, EXIT_BAD_INPUT, EXIT_COLLISION, EXIT_INTERRUPTED, EXIT_RUN_FAILED
from formation_mj.paths import DEFAULT_ROOT, check_output_dir, check_output_file, safe_join
from formation_mj.progress import progress
from formation_mj.record.files import WriteError
from formation_mj.resources import claims_file, shipped_scenarios
from formation_mj.scenario.errors import ScenarioError


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (no usage block) and the exit codes in --help."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("epilog", EPILOG)
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # argparse's own exit status is 2 as well
        self.exit(EXIT_BAD_INPUT, f"error: {self.prog}: {message}; see {self.prog} --help\n")


def _load_plugins(paths: Sequence[str] | None) -> None:
    if paths:
        from formation_mj.plugins import load_plugins

        load_plugins(paths)


def cmd_run(args: argparse.Namespace) -> int:
    spec = None
    if args.video:
        from formation_mj.video_cli import video_spec

        spec = video_spec(args, "--video")  # before MuJoCo is imported: it picks its GL backend then
    from formation_mj.runner import run
    from formation_mj.scenario.schema import load_scenario
    from formation_mj.summary import print_summary

    out = check_output_dir(args.out, "--out") if args.out else None
    rerun = check_output_file(args.rerun, "--rerun") if args.rerun else None
    _load_plugins(args.plugin)
    sc = load_scenario(args.scenario, controllers=cli_args.one_law_per_role(args.controller),
                       safety_filter=args.safety_filter)
    if args.duration is not None:
        cli_args.check_duration(args.duration, sc)
    # a run with --safety-filter never writes over the folder of the file's own choice
    out = out or safe_join(DEFAULT_ROOT, sc.name + (f"_filter_{args.safety_filter}" if args.safety_filter else ""),
                           key="name")
    if args.viewer:
        from formation_mj.viewer import run_with_viewer

        return run_with_viewer(sc, duration=args.duration, seed=args.seed, plant=args.plant)
    bar = progress(args.duration or sc.duration, "sim-s", sc.name, enabled=False if args.quiet else None)
    try:
        from formation_mj.record.video import VideoSpec

        res = run(sc, plant=args.plant, seed=args.seed, duration=args.duration, out=out, rerun=rerun,
                  progress=bar.update_to if bar else None, video=args.video,
                  video_spec=VideoSpec(*spec) if spec else None)
    finally:
        if bar:
            bar.close()
    print_summary(res.metrics, file=sys.stdout)
    print(f"wrote {out / 'metrics.json'}, {out / 'trajectory.npz'} and {out / 'scenario.toml'}"
          + (f" and {rerun}" if rerun else "") + (f" and {args.video}" if args.video else ""))
    if not res.ok:
        print(f"run failed: {res.reason}", file=sys.stderr)
        return EXIT_RUN_FAILED
    from formation_mj.safety import collision_fails

    if collision_fails(res.metrics, args.fail_on_collision or sc.fail_on_collision):
        print("robots touched (--fail-on-collision)", file=sys.stderr)
        return EXIT_COLLISION
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from formation_mj.runner import build_robots, prepare
    from formation_mj.scenario.schema import load_scenario

    _load_plugins(args.plugin)
    controllers = cli_args.one_law_per_role(args.controller)
    for path in args.scenario:
        sc = load_scenario(path, controllers=controllers)
        params = prepare(sc).params
        build_robots(sc, params)
        print(f"{path}: ok ({len(sc.robots)} robots, {sc.duration:g} s, plant {sc.plant})")
        _print_file_robots(sc, params)
    return 0


def _print_file_robots(sc: Any, params: Sequence[Any]) -> None:
    """What was read from each file robot's file (docs/own-robots.md), once per file and mapping."""
    from formation_mj.robots.file_robot import load_file_robot
    from formation_mj.scene.inspect_robot import describe

    groups: list[tuple[Any, Any, list[str]]] = []  # (mapping, its first robot's params, robot names)
    for robot, p in zip(sc.robots, params, strict=True):
        if robot.robot_file is None:
            continue
        same = [g for g in groups if g[0] == robot.robot_file]
        if same:
            same[0][2].append(robot.name)
        else:
            groups.append((robot.robot_file, p, [robot.name]))
    for mapping, p, names in groups:
        print(f"  {', '.join(names)}: {mapping.file}")
        for line in describe(p, load_file_robot(mapping)):
            print(f"    {line}")


# motor constants `inspect` assumes when none are given (they change only the printed no-load speed)
INSPECT_MOTOR = "k=0.01,resistance=1.0,gear=20.0,v_max=12.0,i_max=2.0,rotor_inertia=1e-6"


def cmd_inspect(args: argparse.Namespace) -> int:
    from formation_mj.robots.file_robot import FileRobot, RobotFileError
    from formation_mj.scene.inspect_robot import describe, inspect_robot

    try:
        motor = {k: float(v) for k, v in (item.split("=", 1) for item in args.motor.split(","))}
    except ValueError:
        raise ScenarioError(f"expected key=value pairs of numbers, got {args.motor!r}", "--motor") from None
    try:
        directions = None if args.directions is None else tuple(math.radians(float(d)) for d in args.directions.split(","))
    except ValueError:
        raise ScenarioError(f"expected numbers [deg], comma-separated, got {args.directions!r}", "--directions") from None
    robot = FileRobot(file=Path(args.robot_file).resolve(), drive_class=args.drive, left=_names(args.left),
                      right=_names(args.right), joints=_names(args.wheels), directions=directions,
                      steering=_names(args.steering), motor={} if args.actuation == "model" else motor, chassis=args.chassis,
                      lookahead=args.lookahead, actuation=args.actuation, package_paths=_packages(args.package))
    try:
        params, loaded = inspect_robot(robot)
    except RobotFileError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"{robot.file}: {args.drive}, " + ", ".join(f"{key} {', '.join(names)}" for key, names in robot.wheel_groups)
          + (f", steering {', '.join(robot.steering)}" if robot.steering else ""))
    for line in describe(params, loaded):
        print(f"  {line}")
    return 0


def _packages(items: Sequence[str]) -> dict[str, Path]:
    """`inspect --package NAME=DIR` as the scenario's `package_paths` (folders from the working directory)."""
    from formation_mj.scenario.file_robots import PACKAGE_NAME
    out = {}
    for item in items:
        name, eq, folder = item.partition("=")
        if not (eq and name and folder):
            raise ScenarioError(f"expected NAME=DIR, got {item!r}", "--package")
        if not PACKAGE_NAME.fullmatch(name):
            raise ScenarioError(f"expected a ROS package name (a letter, then letters, digits or _), got {name!r}",
                                "--package")
        out[name] = Path(folder).resolve()
        if not out[name].is_dir():
            raise ScenarioError(f"no folder {out[name]}", "--package")
    return out


def _names(text: str | None) -> tuple[str, ...]:
    """A comma-separated list of joint names."""
    return tuple(n for n in (text or "").split(",") if n)


def cmd_export(args: argparse.Namespace) -> int:
    from formation_mj.record.files import atomic_write_text
    from formation_mj.runner import prepare
    from formation_mj.scenario.schema import load_scenario
    from formation_mj.scene.builder import scene_xml

    target = check_output_file(args.file, "FILE")
    prep = prepare(load_scenario(args.scenario))
    atomic_write_text(target, scene_xml(prep.spec))  # a failure: WriteError, one line naming the file
    print(f"wrote {target}: {prep.model.nbody} bodies, {prep.model.nu} actuators; "
          f"open with: python -m mujoco.viewer --mjcf {target}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from formation_mj.rebuild import load_run
    from formation_mj.runner import write_rerun

    _load_plugins(args.plugin)
    res = load_run(args.run_dir)
    out = check_output_file(args.out, "--out") if args.out else Path(args.run_dir) / "recording.rrd"
    write_rerun(res, out)
    print(f"wrote {out} from {Path(args.run_dir) / 'trajectory.npz'} and {Path(args.run_dir) / 'scenario.toml'}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    from formation_mj.control.controllers import all_controllers
    from formation_mj.robots.types import ROBOT_TYPES
    from formation_mj.scenario.profiles import REFERENCE_TYPES

    _load_plugins(args.plugin)
    print("Scenarios (shipped; run one by name, e.g. formation-mj run triangle_line):")
    for p in shipped_scenarios():
        print(f"  {p.stem}")
    print("\nRobot types and presets:")
    for _, rt in ROBOT_TYPES.items():
        fidelities = ", ".join(rt.fidelities) or "none (a scenario names its file)"
        print(f"  {rt.name} {rt.kind}: {rt.description}; fidelity: {fidelities}")
        for name, preset in rt.presets.items():
            print(f"    {name:10s} {preset.description}")
    print("\nControllers:")
    for role in ("leader", "follower", "any"):
        print(f"  {role}:")
        for name, law in all_controllers().items():
            if law.role == role:
                print(f"    {name:20s} {law.description}\n    {'':20s} source: {law.source}")
    print("\nReference profiles:")
    for name, ref_type in REFERENCE_TYPES.items():
        print(f"  {name:12s} {ref_type.description}")
    return 0


def cmd_audit(args: argparse.Namespace) -> int:
    from formation_mj.audit import run_audit

    check_output_dir(args.out, "--out")
    return run_audit(args)


def build_parser() -> argparse.ArgumentParser:
    from formation_mj import __version__, batch_cli

    p = _Parser(prog="formation-mj", description="MuJoCo testbed for leader-follower formation control.")
    p.add_argument("--version", action="version", version=f"formation-mj {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")
    for add in (_add_run, _add_validate, _add_inspect, _add_export, _add_record, _add_list, _add_audit):
        add(sub)
    batch_cli.add_commands(sub)
    return p


def _add_run(sub: argparse._SubParsersAction) -> None:
    from formation_mj import video_cli

    r = add_command(sub, "run", cmd_run, "run one scenario headless; writes metrics.json and trajectory.npz",
                    "Run one scenario headless; write metrics.json and trajectory.npz.")
    add_scenarios(r)
    r.add_argument("--out", type=cli_args.path, metavar="DIR", help="output folder (default runs/<scenario name>)")
    r.add_argument("--duration", type=cli_args.duration, metavar="S", help="simulated seconds (default: the scenario's)")
    r.add_argument("--seed", type=cli_args.seed, metavar="N", help="random seed, >= 0 (default: the scenario's)")
    r.add_argument("--plant", choices=("mujoco", "nominal"), help="physics or the papers' nominal model")
    add_controller(r, single=True)
    cli_args.add_safety_filter(r, single=True)
    r.add_argument("--rerun", type=cli_args.path, metavar="FILE.rrd", help="also write a rerun recording")
    r.add_argument("--video", type=cli_args.path, metavar="FILE.mp4", help="also render the run offscreen into an H.264 video")
    r.add_argument("--viewer", action="store_true", help="watch the live simulation in MuJoCo's viewer (needs a display)")
    add_plugin(r)
    r.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    r.add_argument("--fail-on-collision", action="store_true",
                   help="exit 4 when robots touched (not for a contact the scenario declares expected)")
    video_cli.add_options(r)


def _add_validate(sub: argparse._SubParsersAction) -> None:
    v = add_command(sub, "validate", cmd_validate, "check scenario files without running them",
                    "Parse, compose and compile scenario files without running them.")
    add_scenarios(v, many=True)
    add_controller(v, single=True)
    add_plugin(v)


def _add_export(sub: argparse._SubParsersAction) -> None:
    e = add_command(sub, "export", cmd_export, "write the composed scene as one MJCF file",
                    "Write the composed scene of a scenario as one MJCF file (MuJoCo's own writer: numbers with 6 "
                    "significant digits, so stepping the file reproduces a run to about 1e-6, not bit for bit; runs "
                    "never go through the file).")
    add_scenarios(e)
    e.add_argument("file", type=cli_args.path, metavar="FILE", help="the MJCF (.xml) file to write")


def _add_record(sub: argparse._SubParsersAction) -> None:
    rc = add_command(sub, "record", cmd_record,
                     "rebuild a run's rerun recording from its folder (trajectory.npz, scenario.toml)",
                     "Rebuild a run's rerun recording from its folder (trajectory.npz, scenario.toml).")
    rc.add_argument("run_dir", type=cli_args.path, metavar="RUN_DIR", help="a run's output folder")
    rc.add_argument("--out", type=cli_args.path, metavar="FILE.rrd", help="recording to write (default RUN_DIR/recording.rrd)")
    add_plugin(rc)


def _add_list(sub: argparse._SubParsersAction) -> None:
    add_plugin(add_command(sub, "list", cmd_list, "scenarios, robot types and presets, controllers, reference profiles",
                           "List shipped scenarios, robot types and presets, controllers, reference profiles."))


def _add_inspect(sub: argparse._SubParsersAction) -> None:
    i = add_command(sub, "inspect", cmd_inspect, "print what formation-mj reads from a robot's own MJCF or URDF file",
                    "Print what formation-mj reads from a robot file: mass, inertia, wheel radius, track, footprint, "
                    "origin, look-ahead, and each change made to its collision settings (docs/own-robots.md).")
    i.add_argument("robot_file", metavar="ROBOT_FILE", help="the robot's MJCF (.xml) or URDF (.urdf) file")
    # the drive class is checked by the robot file's loader: building the parser imports no MuJoCo
    i.add_argument("--drive", default="differential", metavar="CLASS",
                   help="drive class: differential (the default), omni or carlike")
    i.add_argument("--left", metavar="A,B", help="the left wheels' joint names, comma-separated (differential, carlike)")
    i.add_argument("--right", metavar="C,D", help="the right wheels' joint names, comma-separated (differential, carlike)")
    i.add_argument("--wheels", metavar="A,B,C", help="the omni wheels' joint names, comma-separated (omni)")
    i.add_argument("--directions", metavar="DEG,...", help="the omni wheels' drive directions [deg] (default: read)")
    i.add_argument("--steering", metavar="J[,K]", help="the steering joint, or the left and right knuckles (carlike)")
    i.add_argument("--chassis", metavar="BODY", help="the chassis body (default: the file's one top-level body)")
    i.add_argument("--lookahead", type=float, metavar="M", help="look-ahead distance [m] (default: the footprint's front edge)")
    i.add_argument("--motor", default=INSPECT_MOTOR, metavar="K=V,...", help=f"DC-motor constants (default {INSPECT_MOTOR})")
    i.add_argument("--actuation", default="dc_motor", metavar="KIND",
                   help="dc_motor (formation-mj's motors, the default) or model (the file's own wheel actuators)")
    i.add_argument("--package", action="append", default=[], metavar="NAME=DIR",
                   help="a ROS package's folder, for a URDF's package:// meshes (repeatable)")


def _add_audit(sub: argparse._SubParsersAction) -> None:
    au = add_command(sub, "audit", cmd_audit, "check the seeds' claims on both plants; writes audit.md",
                     "Check the papers' claims on both plants; write audit.md.")
    au.add_argument("--claims", type=cli_args.path, default=str(claims_file()), metavar="FILE",
                    help="the claims file (default: the shipped claims.toml)")
    au.add_argument("--out", type=cli_args.path, default="audit", metavar="DIR", help="output folder (default audit/)")
    au.add_argument("--quick", action="store_true", help="shortened runs checked against the quick expectations (CI)")
    au.add_argument("--plant", choices=("nominal", "mujoco"), action="append", help="only this plant (repeatable)")
    au.add_argument("--only", action="append", metavar="ID", help="only these claim ids (repeatable)")
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    au.add_argument("--jobs", type=cli_args.positive_int, default=min(4, cpus), metavar="N",
                    help="worker processes for the runs (default: the usable CPUs, at most 4)")
    au.add_argument("--quiet", action="store_true", help="no progress lines")


def _write_failed(exc: WriteError, command: str) -> int:
    """One line naming the file; exit 3 where runs ran (their results are lost), else 2."""
    batch = command in ("compare", "sweep")
    print(f"error: {exc}" + ("; finished runs are kept: the same command resumes" if batch else ""), file=sys.stderr)
    return EXIT_RUN_FAILED if batch or command in ("run", "audit") else EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a bad option (already printed): its status, returned
        return exc.code if isinstance(exc.code, int) else 0
    try:
        from formation_mj.plugins import load_entry_points

        load_entry_points()  # installed packages' laws, before any command looks one up
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except WriteError as exc:  # disk full, file-size limit: after the output checks passed
        return _write_failed(exc, args.command)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into `head` and the like
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
