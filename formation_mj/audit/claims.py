"""`scenarios/claims.toml`: the seeds' checkable claims, validated into `Claim`s.

Besides what to run and measure, each claim states where its threshold and its window come from
(`source` = "paper" with the equation, figure or sentence in `basis`, or "project" with a one-line
reason), how many seeds it runs (`seeds`, `quick_seeds`) and what varies between them (`vary`:
option tables merged into the scenario, by default `[defaults] vary`). A comparative claim states
its `margin` (an effect inside it is not a visible difference) with its own source; a window may
state `end_s`, where the sentence's window ends (the measure and the contacts see the run up to
there, and a quick run that ends earlier cannot decide it); and
`by_construction` names, per plant, why that plant makes the claim true whatever the law does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from formation_mj.audit.measures import MEASURES
from formation_mj.audit.verdicts import TESTS, VERDICTS
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_float, get_int, get_str, join, require_table

PLANTS = ("nominal", "mujoco")
SOURCES = ("paper", "project")
CLAIM_KEYS = ["id", "text", "scenario", "measure", "robots", "args", "test", "threshold", "source", "basis", "window",
              "margin", "by_construction", "paired", "method", "controllers", "against", "quick_duration_s", "seeds",
              "quick_seeds", "vary", "expected", "expected_quick", "why"]


@dataclass(frozen=True)
class Source:
    kind: str  # paper | project
    basis: str  # the paper's equation / figure / sentence, or the project's reason


@dataclass(frozen=True)
class Window(Source):
    end_s: float | None = None  # where the sentence's window ends (None: the run's end); the run must reach it


@dataclass(frozen=True)
class Margin(Source):
    value: float = 0.0  # relative (ratio) or in the measure's units (difference)


@dataclass(frozen=True)
class Claim:
    id: str
    text: str
    scenario: str
    measure: str
    robots: tuple[str, ...]  # names, or "followers" / "leader" / "all"
    args: Mapping[str, Any]
    test: str  # below | above | within | less_than
    threshold: float
    source: Source = Source("project", "")
    window: Window = Window("project", "")
    margin: Margin = Margin("project", "")
    by_construction: Mapping[str, str] = field(default_factory=dict)  # plant -> why it cannot fail there
    paired: str = "ratio"  # less_than: ratio (log a/b) or difference (a - threshold b)
    method: str = "t"  # less_than: t interval or sign test
    controllers: Mapping[str, str] = field(default_factory=dict)
    against: tuple[Mapping[str, str], ...] = ()  # other law sets, for less_than
    quick_duration: float | None = None
    seeds: int = 10
    quick_seeds: int = 10
    vary: Mapping[str, Any] = field(default_factory=dict)
    expected: Mapping[str, str] = field(default_factory=dict)
    expected_quick: Mapping[str, str] = field(default_factory=dict)
    why: Mapping[str, str] = field(default_factory=dict)  # plant -> what the numbers show where it does not hold
    index: int = 0  # position in the file, for error messages


def _window(c: Mapping[str, Any], path: str) -> Window:
    if "window" not in c:
        raise ScenarioError("missing required table { source, basis }: where the claim's time window comes from",
                            join(path, "window"))
    q = join(path, "window")
    t = require_table(c["window"], q)
    check_keys(t, ["source", "basis", "end_s"], q)
    return Window(get_str(t, "source", q, choices=SOURCES), get_str(t, "basis", q),
                  get_float(t, "end_s", q, None, positive=True))


def _margin(c: Mapping[str, Any], test: str, path: str) -> Margin:
    q = join(path, "margin")
    if test != "less_than":
        if "margin" in c:
            raise ScenarioError("a margin belongs to a less_than claim only", q)
        return Margin("project", "")
    if "margin" not in c:
        raise ScenarioError("missing required table { value, source, basis }: the smallest difference the "
                            "sentence claims (an effect inside it is inconclusive)", q)
    t = require_table(c["margin"], q)
    check_keys(t, ["value", "source", "basis"], q)
    return Margin(get_str(t, "source", q, choices=SOURCES), get_str(t, "basis", q),
                  value=get_float(t, "value", q, non_negative=True))


def _per_plant(c: Mapping[str, Any], key: str, path: str) -> dict[str, str]:
    """A table of texts by plant (`{ mujoco = "..." }`): each applies to its plant only."""
    q = join(path, key)
    t = require_table(c.get(key, {}), q)
    check_keys(t, list(PLANTS), q)
    return {plant: get_str(t, plant, q) for plant in t}


def merge_tables(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """`base` with `over` merged in, table by table (over wins)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge_tables(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
    return out


def load_claims(path: str | Path) -> list[Claim]:
    """Read and validate the claims file.

    Raises:
        ScenarioError: the file or a claim is malformed (names the key).
    """
    from formation_mj.scenario.schema import parse_toml

    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read the claims: {exc}", file=str(p)) from None
    data = parse_toml(text, str(p))
    try:
        return _parse(data)
    except ScenarioError as exc:
        raise exc.with_file(str(p)) from None


def _parse(data: Mapping[str, Any]) -> list[Claim]:
    check_keys(data, ["defaults", "claims"], "")
    defaults = require_table(data.get("defaults", {}), "defaults")
    check_keys(defaults, ["seeds", "quick_seeds", "vary"], "defaults")
    seeds = get_int(defaults, "seeds", "defaults", 10, minimum=1)
    quick_seeds = get_int(defaults, "quick_seeds", "defaults", seeds, minimum=1)
    vary = require_table(defaults.get("vary", {}), "defaults.vary")
    claims = []
    for i, c in enumerate(data.get("claims", [])):
        q = f"claims[{i}]"
        c = require_table(c, q)
        check_keys(c, CLAIM_KEYS, q)
        test = get_str(c, "test", q, choices=TESTS)
        robots = c.get("robots", "followers")
        robots = (robots,) if isinstance(robots, str) else robots
        if not isinstance(robots, list | tuple) or not robots or not all(isinstance(r, str) for r in robots):
            raise ScenarioError("expected a robot name, 'followers', 'leader', 'all', or an array of names", join(q, "robots"))
        for key in ("expected", "expected_quick"):
            for plant, verdict in require_table(c.get(key, {}), join(q, key)).items():
                if plant not in PLANTS or verdict not in VERDICTS:
                    raise ScenarioError(f"expected plant in {PLANTS} and verdict in {VERDICTS}", f"{q}.{key}.{plant}")
        if test == "less_than" and not c.get("against"):
            raise ScenarioError("a less_than claim needs the laws it is compared with", join(q, "against"))
        claims.append(Claim(
            id=get_str(c, "id", q), text=get_str(c, "text", q), scenario=get_str(c, "scenario", q),
            measure=get_str(c, "measure", q, choices=tuple(MEASURES)), robots=tuple(robots),
            args=dict(require_table(c.get("args", {}), join(q, "args"))), test=test,
            threshold=get_float(c, "threshold", q, positive=True),
            source=Source(get_str(c, "source", q, choices=SOURCES), get_str(c, "basis", q)),
            window=_window(c, q), margin=_margin(c, test, q), by_construction=_per_plant(c, "by_construction", q),
            paired=get_str(c, "paired", q, "ratio", choices=("ratio", "difference")),
            method=get_str(c, "method", q, "t", choices=("t", "sign")),
            controllers=dict(require_table(c.get("controllers", {}), join(q, "controllers"))),
            against=tuple(dict(require_table(a, f"{q}.against[{k}]")) for k, a in enumerate(c.get("against", []))),
            quick_duration=get_float(c, "quick_duration_s", q, None, positive=True),
            seeds=get_int(c, "seeds", q, seeds, minimum=1), quick_seeds=get_int(c, "quick_seeds", q, quick_seeds, minimum=1),
            vary=merge_tables(vary, require_table(c.get("vary", {}), join(q, "vary"))),
            expected=dict(c.get("expected", {})), expected_quick=dict(c.get("expected_quick", {})),
            why=_per_plant(c, "why", q), index=i,
        ))
    return claims
