"""Value types of command-line options: each rejects a bad value with one line naming the
option and what it expects (argparse turns the message into exit status 2); and the options
and sub-command declarations that `cli` and `batch_cli` share."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from formation_mj.exit_codes import PLUGIN_HELP
from formation_mj.scenario.errors import ScenarioError

if TYPE_CHECKING:
    from formation_mj.scenario.schema import Scenario

SEED_MAX = 2**63 - 1  # numpy's generators take any integer; a bound keeps seeds printable and portable


def duration(text: str) -> float:
    """Simulated seconds: a finite positive number (the budget check bounds it further)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"expected a finite positive number of seconds, got {text!r}")
    return x


def check_duration(seconds: float, scenario: Scenario) -> None:
    """`--duration` against the scenario's control period: a whole number of periods, at least one."""
    from formation_mj.budget import check_whole_periods

    try:
        check_whole_periods(seconds, scenario.control_period, "--duration")
    except ScenarioError as exc:
        raise ScenarioError(f"{exc.message} (the control period of {scenario.source})", "--duration") from None


def path(text: str) -> str:
    """A file or folder path: not empty (`--out=` would otherwise mean the default folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    return text


def _integer(text: str, lo: int, hi: int, what: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text[:40]!r}") from None
    if not lo <= n <= hi:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text[:40]!r}")
    return n


def seed(text: str) -> int:
    return _integer(text, 0, SEED_MAX, f"an integer from 0 to {SEED_MAX}")


def positive_int(text: str) -> int:
    return _integer(text, 1, 100_000, "an integer from 1 to 100000")


def one_law_per_role(values: Sequence[str] | None, option: str = "--controller") -> dict[str, str]:
    """`ROLE=NAME` options of a single run: a list of laws is refused (that is what compare is for)."""
    from formation_mj.batch.plan import parse_controllers

    out = {}
    for role, laws in parse_controllers(values, option).items():
        if len(laws) > 1:
            raise ScenarioError(f"one law per role in a single run, got {role}={','.join(laws)}: compare several "
                                f"with `formation-mj compare --controller {role}={','.join(laws)}`", option)
        out[role] = laws[0]
    return out


def add_command(sub: argparse._SubParsersAction, name: str, func: Callable[[argparse.Namespace], int], summary: str,
                description: str) -> argparse.ArgumentParser:
    """A sub-command running `func`: `summary` in the command list, `description` atop its --help."""
    p = sub.add_parser(name, help=summary, description=description)
    p.set_defaults(func=func)
    return p


def add_scenarios(p: argparse.ArgumentParser, *, many: bool = False) -> None:
    """The SCENARIO positional: one scenario file, or one or more (`many`)."""
    if many:
        p.add_argument("scenario", nargs="+", metavar="SCENARIO", help="scenario files (TOML)")
    else:
        p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")


def add_plugin(p: argparse.ArgumentParser, note: str = "") -> None:
    p.add_argument("--plugin", action="append", metavar="FILE.py", help=PLUGIN_HELP + note)


def add_safety_filter(p: argparse.ArgumentParser, *, single: bool) -> None:
    """`--safety-filter`: the safety filter of docs/safety-filter.md on (`cbf`) or off (`none`)."""
    if single:
        p.add_argument("--safety-filter", choices=("cbf", "none"),
                       help="run with the safety filter (cbf) or without it (none) whatever the file says; "
                            "the default output folder gets the suffix _filter_<type>")
    else:
        p.add_argument("--safety-filter", metavar="cbf[,none]",
                       help="run every variant with the safety filter (cbf), without it (none), or both as "
                            "variants (cbf,none): the sweep parameter safety.filter.type")


def safety_filter_values(value: str | None) -> list[str]:
    """The variants of `--safety-filter cbf,none` (empty: the files' own)."""
    if value is None:
        return []
    values = [v.strip() for v in value.split(",")]
    for v in values:
        if v not in ("cbf", "none"):
            raise ScenarioError(f"unknown value {v!r}; expected cbf, none or cbf,none", "--safety-filter")
    if len(set(values)) != len(values):
        raise ScenarioError(f"{value!r} names a value twice; expected cbf, none or cbf,none", "--safety-filter")
    return values


def add_controller(p: argparse.ArgumentParser, *aliases: str, single: bool) -> None:
    what = ("law NAME for every robot of ROLE (leader or follower)" if single else
            "laws compared for every robot of ROLE (leader or follower); repeatable; default: the file's")
    p.add_argument("--controller", *aliases, dest="controller", action="append",
                   metavar="ROLE=NAME" if single else "ROLE=NAME[,NAME...]", help=what)
