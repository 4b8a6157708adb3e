"""The registry of control laws by name: scenario validation and `formation-mj list` read it.

The built-in laws register when `formation_mj.control.laws` is imported (each module decorates
its classes), which the lookups here do first. Plugins are not loaded here: `formation_mj.plugins`
does that, called by the API, the CLI and the batch workers.
"""

from __future__ import annotations

from collections.abc import Callable

from formation_mj.control.base import Controller
from formation_mj.registry import Registry

CONTROLLERS: Registry[type[Controller]] = Registry("controller")


def register_controller(name: str | None = None) -> Callable[[type[Controller]], type[Controller]]:
    """Class decorator adding a law to the registry under `name` (default: the class's `name`).

    Raises:
        ValueError: if the name is taken or the class is not a `Controller`.
    """

    def add(cls: type[Controller]) -> type[Controller]:
        key = name or cls.name
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise ValueError(f"{key!r}: a controller must subclass formation_mj.api.Controller")
        if not key:
            raise ValueError(f"{cls.__name__} has no name")
        existing = CONTROLLERS.get(key)
        if existing is not None and existing is not cls:
            raise ValueError(f"controller {key!r} is already registered ({existing.__module__})")
        if cls.role not in ("leader", "follower", "any"):  # any: the external law, either role
            raise ValueError(f"{key!r}: role must be 'leader' or 'follower', not {cls.role!r}")
        CONTROLLERS.add(key, cls)
        cls.name = key
        return cls

    return add


def get_controller(name: str) -> type[Controller]:
    """The law registered as `name`; KeyError lists the known names."""
    _builtin()
    return CONTROLLERS[name]


def all_controllers() -> dict[str, type[Controller]]:
    """Every registered law by name, sorted."""
    _builtin()
    return dict(sorted(CONTROLLERS.items()))


def _builtin() -> None:
    # imported here, not at the top: the law modules import this one to register
    import formation_mj.control.laws  # noqa: F401
