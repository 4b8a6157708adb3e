"""Nothing outside formation_mj/robots/ compares robot-type names: it asks the capabilities.

A comparison (==, !=, in, not in) fails the test when one side is a string literal naming a
registered robot type (or a tuple/list/set of literals holding one), or reads `.robot_type`.
Data may name types (a table keyed by type, a tuple class attribute): only comparisons count.
"""

from __future__ import annotations

import ast
from pathlib import Path

from formation_mj.robots.types import ROBOT_TYPES

PACKAGE = Path(__file__).resolve().parents[2] / "formation_mj"
COMPARE_OPS = (ast.Eq, ast.NotEq, ast.In, ast.NotIn)


def _names_a_type(node: ast.expr, names: set[str]) -> bool:
    if isinstance(node, ast.Constant):
        return isinstance(node.value, str) and node.value in names
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return any(_names_a_type(e, names) for e in node.elts)
    return isinstance(node, ast.Attribute) and node.attr == "robot_type"


def type_comparisons(source: str, names: set[str]) -> list[int]:
    """Line numbers of the comparisons in `source` that test a robot type's name."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        operands = [node.left, *node.comparators]
        for op, left, right in zip(node.ops, operands[:-1], operands[1:], strict=True):
            if isinstance(op, COMPARE_OPS) and (_names_a_type(left, names) or _names_a_type(right, names)):
                lines.append(node.lineno)
                break
    return lines


def test_the_check_finds_each_form_of_comparison():
    names = {"omni", "carlike"}
    source = (
        "a = p.robot_type == 'omni'\n"
        "b = kind in ('omni', 'x')\n"
        "c = 'carlike' != t\n"
        "d = params.robot_type not in allowed\n"
        "e = kind == 'velocity'\n"  # not a type name
        "SPACING = {'omni': 0.8}\n"  # data
        "class Law:\n    types = ('omni',)\n"  # data
    )
    assert type_comparisons(source, names) == [1, 2, 3, 4]


def test_no_robot_type_comparisons_outside_robots():
    names = set(ROBOT_TYPES)
    assert {"diffdrive", "omni", "carlike"} <= names
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("robots/"):
            continue
        lines = type_comparisons(path.read_text(encoding="utf-8"), names)
        if lines:
            found[rel] = lines
    assert not found, f"robot-type names compared outside robots/ (ask holonomic, steered, kind instead): {found}"
