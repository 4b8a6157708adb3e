"""Typed reads from TOML tables that fail with a `ScenarioError` naming the key path.

Every reader takes the table, the key and the table's own path (e.g. `robots[1]`), so an error
says exactly where it is. Angles may be given in radians (`psi_d`) or degrees (`psi_d_deg`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, Literal, TypeVar, overload

from formation_mj.scenario.errors import ScenarioError

_MISSING = object()
_T = TypeVar("_T")
MAX_DEPTH = 32  # arrays / tables nested deeper than this are refused (no scenario needs more than 4)
DEG_TURNS = 4  # degree keys: at most this many turns (a larger value is a typo, not a heading)
INT_MAX = 2**63 - 1  # integer keys (seeds, indices) beyond this are refused, not carried into numpy


def join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def check_depth(data: Any, path: str = "") -> None:
    """Refuse structures nested deeper than MAX_DEPTH (walked without recursion)."""
    stack = [(data, path, 0)]
    while stack:
        value, where, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ScenarioError(f"arrays or tables nested more than {MAX_DEPTH} levels deep: expected a flat "
                                f"scenario", where or "")
        if isinstance(value, Mapping):
            stack.extend((v, join(where, str(k)), depth + 1) for k, v in value.items())
        elif isinstance(value, list | tuple):
            stack.extend((v, join(where, i), depth + 1) for i, v in enumerate(value))


def check_keys(table: Mapping[str, Any], allowed: Sequence[str], path: str) -> None:
    """Reject unknown keys (a typo must not be silently ignored)."""
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"unknown key; expected one of {', '.join(sorted(allowed))}", join(path, key))


def require_table(value: Any, path: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ScenarioError(f"expected a table, got {_kind(value)}", path)
    return value


def _read(table: Mapping[str, Any], key: str, path: str, default: Any, what: str, convert: Callable[[Any, str], _T]) -> _T:
    """`convert(table[key], its key path)`; absent: `default`, or a "missing required `what`" error."""
    if key not in table:
        if default is _MISSING:
            raise ScenarioError(f"missing required {what}", join(path, key))
        return default
    return convert(table[key], join(path, key))


def table_array(raw: Any, path: str) -> Iterator[tuple[int, str, Mapping[str, Any]]]:
    """(index, path, table) of each element of the array of tables `[[path]]`, checked one by one."""
    if not isinstance(raw, list):
        raise ScenarioError(f"expected an array of tables ([[{path}]])", path)
    for i, item in enumerate(raw):
        yield i, join(path, i), require_table(item, join(path, i))


def get_table(table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING) -> Mapping[str, Any]:
    return _read(table, key, path, default, "table", require_table)


def get_float(
    table: Mapping[str, Any],
    key: str,
    path: str,
    default: Any = _MISSING,
    *,
    positive: bool = False,
    non_negative: bool = False,
) -> float:
    return _read(table, key, path, default, "number",
                 lambda v, p: to_float(v, p, positive=positive, non_negative=non_negative))


def to_float(value: Any, path: str, *, positive: bool = False, non_negative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"expected a number, got {_kind(value)}", path)
    try:
        x = float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise ScenarioError(f"expected a finite number, got an integer of {len(str(abs(value)))} digits", path) from None
    if not math.isfinite(x):
        raise ScenarioError("expected a finite number", path)
    if positive and x <= 0.0:
        raise ScenarioError(f"expected a positive number, got {value}", path)
    if non_negative and x < 0.0:
        raise ScenarioError(f"expected a non-negative number, got {value}", path)
    return x


def get_int(table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING, *, minimum: int | None = None) -> int:
    return _read(table, key, path, default, "integer", lambda v, p: to_int(v, p, minimum=minimum))


def to_int(value: Any, path: str, *, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"expected an integer, got {_kind(value)}", path)
    if minimum is not None and value < minimum:
        raise ScenarioError(f"expected an integer >= {minimum}, got {_kind(value)}", path)
    if abs(value) > INT_MAX:
        raise ScenarioError(f"expected an integer of magnitude at most {INT_MAX}, got {_kind(value)}", path)
    return value


def get_str(
    table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING, *, choices: Sequence[str] | None = None
) -> str:
    return _read(table, key, path, default, "string", lambda v, p: to_str(v, p, choices=choices))


def to_str(value: Any, path: str, *, choices: Sequence[str] | None = None) -> str:
    if not isinstance(value, str):
        raise ScenarioError(f"expected a string, got {_kind(value)}", path)
    if choices is not None and value not in choices:
        raise ScenarioError(f"unknown value {value!r}; expected one of {', '.join(choices)}", path)
    return value


def get_bool(table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING) -> bool:
    return _read(table, key, path, default, "boolean", to_bool)


def to_bool(value: Any, path: str) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"expected true or false, got {_kind(value)}", path)
    return value


@overload
def get_vector(table: Mapping[str, Any], key: str, path: str, length: Literal[2],
               default: Any = _MISSING) -> tuple[float, float]: ...


@overload
def get_vector(table: Mapping[str, Any], key: str, path: str, length: Literal[3],
               default: Any = _MISSING) -> tuple[float, float, float]: ...


@overload
def get_vector(table: Mapping[str, Any], key: str, path: str, length: int | None = None,
               default: Any = _MISSING) -> tuple[float, ...]: ...


def get_vector(
    table: Mapping[str, Any], key: str, path: str, length: int | None = None, default: Any = _MISSING
) -> tuple[float, ...]:
    """An array of numbers (exactly `length` of them where given: typed as a pair or a triple)."""
    return _read(table, key, path, default, "array of numbers", lambda v, p: to_vector(v, p, length))


def to_vector(value: Any, path: str, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"expected an array of numbers, got {_kind(value)}", path)
    if length is not None and len(value) != length:
        raise ScenarioError(f"expected {length} numbers, got {len(value)}", path)
    return tuple(to_float(v, join(path, i)) for i, v in enumerate(value))


def check_angle(value: float, key: str, path: str, *, degrees: bool, turns: float | None = None) -> float:
    """Refuse an angle that is surely a unit mistake: beyond +-2 pi in a radian key (a value in
    degrees, most likely), or beyond +-`DEG_TURNS` turns in a degree key (x `turns` where given)."""
    if degrees:
        limit = 360.0 * (turns or DEG_TURNS)
        if abs(value) > limit:
            raise ScenarioError(f"{value:g} deg is more than {limit / 360:g} turns: expected an angle within "
                                f"+-{limit:g} deg", join(path, key))
    else:
        limit = 2 * math.pi * (turns or 1.0)
        if abs(value) > limit:
            hint = f"; an angle in degrees goes in `{key}_deg`" if abs(value) <= 360.0 * (turns or DEG_TURNS) else ""
            raise ScenarioError(f"{value:g} rad is beyond +-{limit:.4g} rad{hint}", join(path, key))
    return value


def get_angle(table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING, *,
              turns: float | None = None) -> float:
    """Read `key` in radians or `key_deg` in degrees (not both), within +-2 pi rad / +-DEG_TURNS
    turns (`turns` for keys that may wind several times, such as an arc's sweep)."""
    deg = f"{key}_deg"
    if key in table and deg in table:
        raise ScenarioError(f"give either {key} or {deg}, not both", join(path, deg))
    if deg in table:
        return math.radians(check_angle(get_float(table, deg, path), deg, path, degrees=True, turns=turns))
    value = get_float(table, key, path, default)
    if value is default:
        return value
    return check_angle(value, key, path, degrees=False, turns=turns)


def get_pose(table: Mapping[str, Any], key: str, path: str, default: Any = _MISSING) -> tuple[float, float, float]:
    """A pose [x, y, theta] in radians, or `key_deg` = [x, y, theta_deg]."""
    deg = f"{key}_deg"
    if key in table and deg in table:
        raise ScenarioError(f"give either {key} or {deg}, not both", join(path, deg))
    if deg in table:
        x, y, th = get_vector(table, deg, path, 3)
        return x, y, math.radians(check_angle(th, f"{deg}[2]", path, degrees=True))
    value = get_vector(table, key, path, 3, default)
    if value is default:
        return value
    check_angle(value[2], f"{key}[2]", path, degrees=False)
    return value[0], value[1], value[2]


def angle_keys(*names: str) -> list[str]:
    """Allowed-key list entries for angle keys: each name and its `_deg` form."""
    return [k for n in names for k in (n, f"{n}_deg")]


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int) and abs(value) > INT_MAX:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, int | float):
        return f"the number {value}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return "an array"
    return type(value).__name__
