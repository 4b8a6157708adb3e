"""A run's trajectory has exactly the keys formation_mj/trajectory.py declares, with the declared
shapes and dtypes, on both plants; every key the package reads by name is a declared one."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from formation_mj import trajectory
from formation_mj.control.controllers import get_controller
from formation_mj.runner import run

ROOT = Path(__file__).resolve().parents[1]
# the names the package gives a trajectory mapping
TRAJECTORY_NAMES = {"traj", "trajectory", "arrays", "tr"}


@pytest.mark.parametrize("plant", ["mujoco", "nominal"])
@pytest.mark.parametrize("scenario", ["triangle_line", "seed000_sine_obstacles", "seed003_type11_pair"])
def test_a_run_has_exactly_the_declared_keys_shapes_and_dtypes(plant, scenario):
    res = run(scenario, duration=0.02, plant=plant)
    traj, sc = res.trajectory, res.scenario
    diag = {f"diag/{r.name}/{s}" for r in sc.robots for s in get_controller(r.controller).signals}
    assert set(traj) == set(trajectory.LAYOUT) | diag
    sizes = {"n": len(traj["t"]), "R": len(sc.robots), "W": max(len(p.wheel_positions) for p in res.params),
             "m": len(traj["contact_events"]), "B": len(traj["contact_bodies"])}
    for key, a in traj.items():
        k = trajectory.declared(key)
        assert a.shape == k.shape(sizes), key
        assert a.dtype.kind == "U" if k.dtype == "str" else a.dtype == np.dtype(k.dtype), key


def test_the_layout_is_complete_and_its_plot_groups_are_declared():
    for k in trajectory.LAYOUT.values():
        assert k.unit and k.meaning and k.dtype in {"float64", "bool", "int64", "str"}, k.name
    groups = (*trajectory.FOLLOWER_SIGNALS, *trajectory.WHEEL_SIGNALS, *trajectory.SATURATION_SIGNALS)
    assert {trajectory.LAYOUT[g].axes[:2] for g in groups} == {("n", "R")}
    with pytest.raises(KeyError, match="not the declared"):
        trajectory.robot_columns({"robot_names": np.array(["a"])})


def _keys_read(tree: ast.AST) -> set[str]:
    """String keys read from a trajectory mapping: m["key"], m.get("key"), "key" in m."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in TRAJECTORY_NAMES:
            key = node.slice
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get"
              and isinstance(node.func.value, ast.Name) and node.func.value.id in TRAJECTORY_NAMES and node.args):
            key = node.args[0]
        elif (isinstance(node, ast.Compare) and isinstance(node.ops[0], ast.In) and isinstance(node.comparators[0], ast.Name)
              and node.comparators[0].id in TRAJECTORY_NAMES):
            key = node.left
        else:
            continue
        if isinstance(key, ast.Constant) and isinstance(key.value, str):
            found.add(key.value)
    return found


def test_every_key_the_package_reads_is_declared():
    read = {}
    for path in (ROOT / "formation_mj").rglob("*.py"):
        for key in _keys_read(ast.parse(path.read_text())):
            read.setdefault(key, path.relative_to(ROOT).as_posix())
    assert {"pose", "command_kind", "voltage_limit", "robot_contacts"} <= set(read)  # metrics' reads are seen
    undeclared = {k: p for k, p in read.items() if trajectory.declared(k) is None}
    assert not undeclared
