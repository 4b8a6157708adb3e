"""`formation-mj`: parses arguments, calls the runner or the batch tools, prints. No logic of its own.

Exit status: 0 success; 2 bad input (a message naming the file and key, no traceback);
3 a run failed (diverged, or a law raised); 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from formation_mj.scenario.errors import ScenarioError

EXIT_BAD_INPUT, EXIT_RUN_FAILED = 2, 3
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"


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
    from formation_mj.report import print_summary
    from formation_mj.runner import run
    from formation_mj.scenario.schema import load_scenario

    _load_plugins(args.plugin)
    sc = load_scenario(args.scenario, controllers=_controllers(args.controller))
    out = check_output_dir(args.out, "--out") if args.out else safe_join(DEFAULT_ROOT, sc.name, key="name")
    if args.viewer:
        from formation_mj.viewer import run_with_viewer

        return run_with_viewer(sc, duration=args.duration, seed=args.seed, plant=args.plant)
    progress = _progress_bar(args.duration or sc.duration, args.quiet)
    try:
        res = run(sc, plant=args.plant, seed=args.seed, duration=args.duration, out=out, rerun=args.rerun,
                  progress=progress.update_to if progress else None)
    finally:
        if progress:
            progress.close()
    print_summary(res.metrics, file=sys.stdout)
    print(f"wrote {out / 'metrics.json'} and {out / 'trajectory.npz'}" + (f" and {args.rerun}" if args.rerun else ""))
    if not res.ok:
        print(f"run failed: {res.reason}", file=sys.stderr)
        return EXIT_RUN_FAILED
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


def cmd_list(args: argparse.Namespace) -> int:
    from formation_mj.control.registry import all_controllers
    from formation_mj.robots.types import ROBOT_TYPES
    from formation_mj.scenario.profiles import REFERENCE_TYPES

    _load_plugins(args.plugin)
    print("Scenarios (scenarios/):")
    for p in sorted(SCENARIO_DIR.glob("*.toml")):
        if p.name != "claims.toml":  # the audit's claims, not a scenario
            print(f"  {p.name}")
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
    p = _Parser(prog="formation-mj", description="MuJoCo testbed for leader-follower formation control.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run one scenario headless; writes metrics.json and trajectory.npz")
    r.add_argument("scenario")
    r.add_argument("--out", help="output folder (default runs/<scenario name>)")
    r.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    r.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    r.add_argument("--plant", choices=("mujoco", "nominal"), help="physics or the papers' nominal model")
    r.add_argument("--controller", action="append", metavar="ROLE=NAME", help="use law NAME for every leader/follower")
    r.add_argument("--rerun", metavar="FILE.rrd", help="also write a rerun recording")
    r.add_argument("--viewer", action="store_true", help="watch the live simulation in MuJoCo's viewer (needs a display)")
    r.add_argument("--plugin", action="append", metavar="FILE.py", help="load user laws from a Python file")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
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

    ls = sub.add_parser("list", help="scenarios, robot types and presets, controllers, reference profiles")
    ls.add_argument("--plugin", action="append", metavar="FILE.py")
    ls.set_defaults(func=cmd_list)

    au = sub.add_parser("audit", help="check the seeds' claims on both plants; writes audit.md")
    au.add_argument("--claims", default=str(SCENARIO_DIR / "claims.toml"))
    au.add_argument("--out", default="audit", help="output folder (default audit/)")
    au.add_argument("--quick", action="store_true", help="shortened runs checked against the quick expectations (CI)")
    au.add_argument("--plant", choices=("nominal", "mujoco"), action="append", help="only this plant")
    au.add_argument("--only", action="append", metavar="ID", help="only these claim ids")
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
