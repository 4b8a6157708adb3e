"""Imports follow the layers of docs/architecture.md: every module imports (at module level or
inside a function) only rooms of its own layer or a lower one, and the rooms marked *no MuJoCo*
import no MuJoCo. The exceptions below are known and each is to be removed."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "formation_mj"
DOC = ROOT / "docs" / "architecture.md"
MUJOCO = {"mujoco", "dm_control"}

# (importing file, imported module): known violations, each to be removed.
EXCEPTIONS: set[tuple[str, str]] = set()


def layers() -> tuple[dict[str, int], set[str]]:
    """Room -> layer, and the rooms without MuJoCo, read from the table of docs/architecture.md."""
    layer, no_mujoco = {}, set()
    for line in DOC.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4 or not cells[0].isdigit():
            continue
        for room in re.findall(r"`([^`]+)`", cells[1]):
            room = room.rstrip("/")
            layer[room] = int(cells[0])
            if "no MuJoCo" in cells[3]:
                no_mujoco.add(room)
    return layer, no_mujoco


def room_of(module: str) -> str | None:
    """The room of a module `formation_mj.<room>[.<...>]`; None for the bare package."""
    parts = module.split(".")
    if parts == ["formation_mj"]:
        return None
    return parts[1]


def imports(path: Path, text: str | None = None) -> list[str]:
    """Every module `path` (or `text`, as if it were that file) imports, at any depth, as absolute names."""
    rel = path.relative_to(ROOT).with_suffix("").parts
    package = list(rel if rel[-1] == "__init__" else rel[:-1])
    if package[-1:] == ["__init__"]:
        package = package[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text() if text is None else text)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], *([node.module] if node.module else [])])
            if base == "formation_mj":  # `from formation_mj import trajectory`: the module, if it is one
                found += [f"formation_mj.{a.name}" if (PACKAGE / f"{a.name}.py").exists() or (PACKAGE / a.name).is_dir()
                          else "formation_mj" for a in node.names]
            else:
                found.append(base)
    return found


def source_room(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    if rel.as_posix() == "__init__.py":
        return "formation_mj/__init__"
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def problems(name: str, src: str, modules: list[str], used: set[tuple[str, str]]) -> list[str]:
    """The imports of file `name` (room `src`) against the table; listed exceptions go to `used`."""
    layer, no_mujoco = layers()
    bad = []
    for module in modules:
        top = module.split(".")[0]
        if top in MUJOCO and src in no_mujoco:
            bad.append(f"{name} imports {module} (room {src} has no MuJoCo)")
        if top != "formation_mj" or (dst := room_of(module)) is None:
            continue
        assert dst in layer, f"{name} imports {module}: room {dst!r} is not in docs/architecture.md"
        if layer[dst] <= layer[src]:
            continue
        if (name, module) in EXCEPTIONS:
            used.add((name, module))
        else:
            bad.append(f"{name} (layer {layer[src]}) imports {module} (layer {layer[dst]})")
    return bad


def violations() -> tuple[list[str], set[tuple[str, str]]]:
    bad: list[str] = []
    used: set[tuple[str, str]] = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        bad += problems(path.relative_to(ROOT).as_posix(), source_room(path), imports(path), used)
    return bad, used


def test_every_room_of_the_package_has_a_layer():
    layer, no_mujoco = layers()
    rooms = {source_room(p) for p in PACKAGE.rglob("*.py")}
    assert rooms == set(layer)
    assert {"control", "scenario"} <= no_mujoco


def test_imports_follow_the_layers():
    bad, _ = violations()
    assert not bad, "\n".join(bad)


def test_every_listed_exception_is_still_needed():
    _, used = violations()
    assert not EXCEPTIONS - used, f"remove from EXCEPTIONS (and docs/architecture.md): {sorted(EXCEPTIONS - used)}"


def test_the_check_sees_relative_and_function_level_imports():
    code = "from .base import Controller\n\n\ndef f():\n    import mujoco\n    from formation_mj.sim import loop\n"
    path = PACKAGE / "control" / "probe.py"
    modules = imports(path, code)
    assert modules == ["formation_mj.control.base", "mujoco", "formation_mj.sim"]
    bad = problems("formation_mj/control/probe.py", "control", modules, set())
    assert len(bad) == 2 and "no MuJoCo" in bad[0] and "formation_mj.sim (layer 4)" in bad[1]
