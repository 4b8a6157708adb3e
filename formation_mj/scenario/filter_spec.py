"""`[safety] filter = { ... }`: the safety filter a scenario runs with (docs/safety-filter.md §6)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_bool, get_float, get_str, require_table

FILTER_TYPES = ("cbf", "none")  # none: the filter off (a variant of compare and sweep)
FORMS = ("centralised", "decentralised")
FILTER_KEYS = ["type", "form", "gain_per_s", "margin_m", "point_ahead_m", "turn_deg", "robots", "obstacles", "walls"]
PATH = "safety.filter"


@dataclass(frozen=True)
class FilterSpec:
    """The filter's settings: its type, the class-K gain gamma [1/s], the margin beyond the
    footprints [m], how far ahead of a unicycle's axle its barrier point lies [m] (None: its
    look-ahead d; 0: the axle, the footprint's own disc, braking only), the robots it filters
    (None: all), the obstacles it keeps them from (None: all), whether the arena's walls are
    barriers, the turn of the right-hand rule [deg] (0: off), and the form: one program per
    world (centralised) or one per robot with each pair's barrier shared (decentralised)."""

    type: str = "cbf"
    gain: float = 2.0
    margin: float = 0.01
    point_ahead: float | None = None
    turn_deg: float = 0.0
    form: str = "centralised"
    robots: tuple[str, ...] | None = None
    obstacles: tuple[str, ...] | None = None
    walls: bool = True

    def as_data(self) -> dict[str, Any]:
        """The table as the effective scenario writes it (every setting spelled out)."""
        out: dict[str, Any] = {"type": self.type, "form": self.form, "gain_per_s": self.gain, "margin_m": self.margin,
                               "walls": self.walls}
        if self.turn_deg:
            out["turn_deg"] = self.turn_deg
        if self.point_ahead is not None:
            out["point_ahead_m"] = self.point_ahead
        if self.robots is not None:
            out["robots"] = list(self.robots)
        out["obstacles"] = True if self.obstacles is None else list(self.obstacles)
        return out


def set_filter(data: dict[str, Any], kind: str) -> None:
    """`--safety-filter KIND`: set `[safety] filter.type` in a raw scenario mapping (its other
    settings kept)."""
    if kind not in FILTER_TYPES:
        raise ScenarioError(f"unknown value {kind!r}; expected one of {', '.join(FILTER_TYPES)}", "--safety-filter")
    safety = data.setdefault("safety", {})
    if not isinstance(safety, dict):
        raise ScenarioError("expected a table", "safety")
    table = safety.setdefault("filter", {})
    if not isinstance(table, dict):
        raise ScenarioError("expected a table", PATH)
    table["type"] = kind


def parse_filter(raw: Any, robots: Sequence[str], obstacles: Sequence[str]) -> FilterSpec | None:
    """The `[safety] filter` table, its robot and obstacle names checked against the scenario's;
    None for `type = "none"`."""
    table = require_table(raw, PATH)
    check_keys(table, FILTER_KEYS, PATH)
    names = _names(table, "robots", robots, "robot")
    covered = table.get("obstacles", True)
    if isinstance(covered, bool):
        obstacle_names: tuple[str, ...] | None = None if covered else ()
    else:
        obstacle_names = _names(table, "obstacles", obstacles, "obstacle")
    kind = get_str(table, "type", PATH, "cbf", choices=FILTER_TYPES)
    if kind == "none":
        return None
    return FilterSpec(type=kind,
                      gain=get_float(table, "gain_per_s", PATH, 2.0, positive=True),
                      margin=get_float(table, "margin_m", PATH, 0.01, non_negative=True),
                      point_ahead=get_float(table, "point_ahead_m", PATH, None, non_negative=True),
                      turn_deg=_turn(table), form=get_str(table, "form", PATH, "centralised", choices=FORMS),
                      robots=names, obstacles=obstacle_names, walls=get_bool(table, "walls", PATH, True))


def _turn(table: Mapping[str, Any]) -> float:
    turn = get_float(table, "turn_deg", PATH, 0.0)
    if not 0.0 <= turn < 90.0:
        raise ScenarioError(f"expected a turn in [0, 90) degrees, got {turn:g}", f"{PATH}.turn_deg")
    return turn


def _names(table: Mapping[str, Any], key: str, known: Sequence[str], what: str) -> tuple[str, ...] | None:
    if key not in table:
        return None
    value = table[key]
    path = f"{PATH}.{key}"
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"expected a list of {what} names" + (" or true/false" if key == "obstacles" else ""), path)
    for v in value:
        if v not in known:
            raise ScenarioError(f"unknown {what} {v!r}; expected one of {', '.join(known) or '(none)'}", path)
    return tuple(value)
