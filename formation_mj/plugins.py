"""User code, loaded explicitly: `--plugin my_laws.py` files and installed entry points.

Scenario files stay data: they can only *name* laws, presets and references that some plugin
(or formation_mj itself) registered. User code reaches a run in exactly two ways:

- `--plugin FILE.py` on `run`, `validate`, `list`, `compare` and `sweep`: the file is imported
  (by the batch workers too) and registers with `register_controller`, `register_preset`,
  `register_reference`.
- an installed package declaring entry points in the group `formation_mj.controllers`, each a
  module (imported for its registrations) or a `Controller` subclass (registered under the entry
  point's name). The API (`formation_mj.api`), the CLI and each batch worker import them once per
  process, before they look anything up; the registries themselves load nothing:

      [project.entry-points."formation_mj.controllers"]
      my_law = "my_package.laws"                  # a module that registers its laws
      my_other_law = "my_package.laws:OtherLaw"   # a Controller subclass, registered as my_other_law

A plugin that fails to import is bad input: a `ScenarioError` (exit status 2) naming the file
or the entry point, the exception and the plugin's line.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import sys
import traceback
import types
from collections.abc import Sequence
from pathlib import Path

from formation_mj.control import controllers
from formation_mj.control.base import Controller
from formation_mj.scenario.errors import ScenarioError

ENTRY_POINT_GROUP = "formation_mj.controllers"

# plugin files imported by this process -> SHA-256 of the bytes imported (the effective scenario names them)
LOADED: dict[Path, str] = {}


def module_name(path: Path) -> str:
    """The `sys.modules` name of a plugin file: its stem plus a digest of its absolute path, so two
    files with the same name in different folders are two plugins."""
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:10]
    return f"formation_mj_plugin_{path.stem}_{digest}"


def load_plugins(paths: Sequence[str | Path]) -> list[types.ModuleType]:
    """Import plugin files (each once per process: a second call returns the same module).

    Returns:
        The plugin modules, in the order given.

    Raises:
        ScenarioError: a path is not an existing .py file, or the file raised while importing.
    """
    controllers.all_controllers()  # the built-ins first: a plugin law taking a built-in name fails as its own import
    modules = []
    for path in paths:
        p = Path(path).resolve()
        if not p.is_file() or p.suffix != ".py":
            raise ScenarioError("expected an existing .py file", "--plugin", str(path))
        name = module_name(p)
        if name in sys.modules:
            modules.append(sys.modules[name])
            continue
        spec = importlib.util.spec_from_file_location(name, p)
        assert spec is not None and spec.loader is not None  # a .py file always has a source loader
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except (Exception, SystemExit) as exc:
            del sys.modules[name]
            raise ScenarioError(f"plugin failed to import: {_describe(exc, str(p))}", "--plugin", str(path)) from None
        LOADED[p] = hashlib.sha256(p.read_bytes()).hexdigest()
        modules.append(module)
    return modules


@functools.cache
def load_entry_points() -> None:
    """Import the `formation_mj.controllers` entry points of installed packages (once per process:
    the result is cached; a call that raised caches nothing, so the next one tries again).

    Raises:
        ScenarioError: an entry point failed to import, or is neither a module nor a `Controller`
            subclass.
    """
    controllers.all_controllers()  # the built-ins first, as for plugin files
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        _load_entry_point(ep)


def _load_entry_point(ep: importlib.metadata.EntryPoint) -> None:
    where = f"entry point {ep.name} = {ep.value!r}" + (f" of {ep.dist.name}" if ep.dist is not None else "")
    try:
        obj = ep.load()
    except (Exception, SystemExit) as exc:
        raise ScenarioError(f"{where} failed to import: {_describe(exc)}", ENTRY_POINT_GROUP) from None
    if isinstance(obj, type) and issubclass(obj, Controller):
        if all(law is not obj for _, law in controllers.CONTROLLERS.items()):
            try:
                controllers.register_controller(ep.name)(obj)
            except ValueError as exc:
                raise ScenarioError(f"{where}: {exc}", ENTRY_POINT_GROUP) from None
    elif not isinstance(obj, types.ModuleType):
        raise ScenarioError(f"{where}: expected a module or a Controller subclass, got {type(obj).__name__}",
                            ENTRY_POINT_GROUP)


def _describe(exc: BaseException, file: str | None = None) -> str:
    """`Type: message`, plus the line of the plugin where it happened (the deepest frame in `file`)."""
    text = f"{type(exc).__name__}: {exc}"
    if isinstance(exc, SyntaxError):
        return text  # its message already names the line
    frames = traceback.extract_tb(exc.__traceback__)
    if file:
        ours = [f for f in frames if f.filename == file]
    else:  # the user's own frames, not the import machinery's
        machinery = str(Path(importlib.__file__).parent)
        ours = [f for f in frames if not f.filename.startswith(("<", machinery))]
    if ours:
        text += f" (line {ours[-1].lineno}{'' if file else ' of ' + ours[-1].filename})"
    return text
