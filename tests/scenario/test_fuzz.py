"""Property-based input hardening: random and mutated scenario files only ever load, or fail with
a ScenarioError (exit status 2 and one message) — never a traceback, a hang or a partial output.

Default profile: a few thousand cases in well under a minute. Long run:
    HYPOTHESIS_PROFILE=fuzz-long python -m pytest tests/scenario/test_fuzz.py
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path
from typing import Any

import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formation_mj.cli import main
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.schema import parse_scenario

ROOT = Path(__file__).resolve().parents[2]
BASE = tomllib.loads((ROOT / "scenarios" / "triangle_line.toml").read_text())

settings.register_profile("default", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz-long", deadline=None, max_examples=50_000,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
LONG = os.environ.get("HYPOTHESIS_PROFILE") == "fuzz-long"

SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.floats(-1e3, 1e3), max_size=4), st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*prefix, i))
    return out


def _get(data: Any, path: tuple) -> Any:
    for key in path:
        data = data[key]
    return data


def _set(data: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    if value is _DELETE:
        del data[path[-1]]
    else:
        data[path[-1]] = value


_DELETE = object()
PATHS = _paths(BASE)
# numbers at the edges: zero, negative, NaN, infinities, the largest floats, integers of 400 digits
EXTREMES = [0, -0.0, -1e308, 1e308, -math.inf, 5e-324, 10**400, -(10**400), 2**63, -(2**63) - 1]


def _nest(depth: int, kind: str, leaf: Any = 1.0) -> Any:
    """`depth` arrays or tables around `leaf`, built without recursion."""
    value = leaf
    for _ in range(depth):
        value = [value] if kind == "array" else {"a": value}
    return value


@st.composite
def mutated(draw: st.DrawFn) -> dict:
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        choice = draw(st.integers(0, 3))
        try:
            if choice == 0:
                _set(data, path, _DELETE)
            elif choice == 1:
                _set(data, path, draw(SCALARS))
            elif choice == 2:  # a plausible number, often out of range, or an extreme one
                _set(data, path, draw(st.sampled_from([0, -1, 0.0, -0.001, 1e9, math.nan, math.inf, 0.0105, 7, *EXTREMES])))
            else:
                _set(data, (*path[:-1], draw(st.text(min_size=1, max_size=8))), draw(SCALARS))
        except (KeyError, IndexError, TypeError):
            pass
    return data


def _parse_only(data: Any) -> None:
    try:
        parse_scenario(data)
    except ScenarioError as exc:
        assert str(exc)  # a message naming what is wrong


@given(mutated())
@settings(max_examples=50_000 if LONG else 2000)
def test_mutated_scenarios_load_or_raise_scenario_error(data):
    _parse_only(data)


@given(path=st.sampled_from(PATHS), depth=st.integers(1, 3000), kind=st.sampled_from(["array", "table"]))
@settings(max_examples=5000 if LONG else 150)
def test_deeply_nested_values_raise_scenario_error(path, depth, kind):
    data = copy.deepcopy(BASE)
    _set(data, path, _nest(depth, kind))
    _parse_only(data)


@given(key=st.sampled_from(["speed", "duration_s", "alpha1", "pose"]), depth=st.integers(1, 5000),
       kind=st.sampled_from(["array", "table"]))
@settings(max_examples=2000 if LONG else 40, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_deeply_nested_files_exit_2_without_traceback(tmp_path_factory, capsys, key, depth, kind):
    base = (ROOT / "scenarios" / "triangle_line.toml").read_text()
    opened, closed = ("[" * depth, "]" * depth) if kind == "array" else ("{a = " * depth, "}" * depth)
    lines = [f"{key} = {opened}1.0{closed}" if line.split(" = ")[0] == key else line for line in base.splitlines()]
    path = tmp_path_factory.mktemp("deep") / "s.toml"
    path.write_text("\n".join(lines) + "\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@given(path=st.sampled_from([p for p in PATHS if isinstance(_get(BASE, p), int | float)]),
       value=st.sampled_from([*EXTREMES, math.nan]))
@settings(max_examples=3000 if LONG else 200)
def test_every_number_at_an_extreme_loads_or_raises_scenario_error(path, value):
    data = copy.deepcopy(BASE)
    _set(data, path, value)
    _parse_only(data)


@given(st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                    st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                    max_leaves=12))
@settings(max_examples=50_000 if LONG else 1000)
def test_arbitrary_documents_load_or_raise_scenario_error(data):
    _parse_only(data)


@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200)))
@settings(max_examples=20_000 if LONG else 300)
def test_random_file_contents_exit_0_or_2_without_traceback(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass"))
    rc = main(["validate", str(path)])
    assert rc in (0, 2)


@given(data=mutated())
@settings(max_examples=2000 if LONG else 40, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                    HealthCheck.too_slow])
def test_mutated_scenarios_run_or_exit_2_without_partial_output(tmp_path_factory, data, capsys):
    """Through the CLI, on short runs: exit 0 / 3 with both output files, or 2 with none."""
    folder = tmp_path_factory.mktemp("fuzzrun")
    path = folder / "s.toml"
    path.write_text(_to_toml(data))
    out = folder / "out"
    rc = main(["run", str(path), "--duration", "0.05", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if rc == 2:
        assert not out.exists()
        assert err.startswith("error: ")
    else:
        assert rc in (0, 3)
        assert (out / "metrics.json").is_file() and (out / "trajectory.npz").is_file()
        assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


def _to_toml(data: Any) -> str:
    """A small TOML writer for the fuzz cases (keys quoted; non-finite floats as nan/inf)."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, str):
            return '"' + v.encode("unicode_escape").decode().replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v if x is not None) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items() if x is not None) + "}"
        raise TypeError(type(v))

    def key(k: Any) -> str:
        return '"' + str(k).encode("unicode_escape").decode().replace('"', '\\"') + '"'

    return "\n".join(f"{key(k)} = {value(v)}" for k, v in data.items() if v is not None) + "\n"


def test_the_toml_writer_round_trips_the_base_scenario():
    assert tomllib.loads(_to_toml(BASE)) == BASE


@pytest.mark.parametrize("text", ['name = "x"\nrobots = []\n', "[[robots]]\n", 'duration_s = 1e400\n'])
def test_edge_cases_exit_2(tmp_path, text, capsys):
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err
