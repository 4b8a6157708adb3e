"""The public Python API: everything a user needs to bring their own law, robot preset, reference.

    from formation_mj.api import Command, Controller, Observation, register_controller

A **law** subclasses `Controller` and is registered by name with `@register_controller(name)`.
Each control step the loop calls `step(obs)` with an `Observation`:

- `obs.t` simulated time [s];
- `obs.own` the robot's own measured `RobotState` (pose, body velocities, accelerations,
  wheel rates, `stamp`);
- `obs.leader` the followed robot's state as received (delayed or stale under a radio model;
  None for a leader);
- `obs.goal` a `FormationSlot` (leader name, l_d, psi_d and their rates) for a follower, a
  `ReferenceSample` (p, dp, ddp, theta, v, omega, dv, domega) for a leader;
- `obs.neighbours` / `obs.neighbour_slots` the other robots' states and slots by name;
- `obs.obstacles` the scene's obstacles; `obs.reference` the leader's `Reference` (leaders
  only): `obs.reference(t)` samples it at any time, `sample_many(ts)` at many.

and the law returns a `Command(kind, values)` with `kind` one of `COMMAND_KINDS`: `velocity`
(v, omega) or (u, w, omega), `acceleration` (a, beta) or (a_u, a_w, beta), `wrench` (F_u, M) or
(F_u, F_w, M), `wheel_torque` (one per driven wheel), `drive_steer` (car-like). The drive layer
turns it into wheel torques with the nominal `RobotParams` (`self.params`: mass, inertia,
wheel geometry, motor constants, look-ahead `lookahead`). Gains arrive as `self.gains`: the
class's `defaults` updated with the scenario's `[controllers.<name>]` table and the robot's
`gains`; an unknown gain is a scenario error. State kept between steps lives on the instance
(one instance per robot per run); `reset(obs)` is called once before the first step. A law
that raises or returns a wrong shape or a non-finite command fails its run, naming the law,
the robot and the step.

**Robot types** (`register_robot_type`) are robot files with their Campion kind, presets and drive;
**presets** (`register_preset`) are named overrides on a robot file; **reference types**
(`register_reference`, usually returning a `PathReference`) are Python builders that scenario
files name with `[reference] type = "..."`. Scenario files stay data: user code arrives only
through `--plugin FILE.py` (or `load_plugins`) and the `formation_mj.controllers` entry points,
which `run`, `load_scenario`, `parse_scenario`, `get_controller` and `all_controllers` of this
module load (once per process) before they look anything up.

docs/api.md has the whole story and examples/ has runnable examples.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

from formation_mj import runner as _runner
from formation_mj.control import controllers as _controllers
from formation_mj.control.base import (
    COMMAND_KINDS,
    BatchLaw,
    BatchObservation,
    Command,
    Controller,
    FormationSlot,
    Observation,
    Obstacle,
    ReferenceSample,
    RobotState,
)
from formation_mj.control.controllers import register_controller
from formation_mj.control.geometry import l_psi, l_psi_rates, leader_frame_offset, rot, slot_position, wrap
from formation_mj.control.reference import Reference
from formation_mj.kinds import CAR_LIKE, OMNIDIRECTIONAL, UNICYCLE
from formation_mj.params import MotorParams, RobotParams
from formation_mj.plugins import ENTRY_POINT_GROUP, load_entry_points, load_plugins
from formation_mj.robots.types import PRESET_KEYS, ROBOT_TYPES, Preset, RobotType, register_preset, register_robot_type
from formation_mj.runner import RunResult
from formation_mj.scenario import schema as _schema
from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import check_keys, get_angle, get_float, get_int, get_str, get_vector
from formation_mj.scenario.profiles import REFERENCE_TYPES, PathReference, build_reference, register_reference
from formation_mj.scenario.schema import Scenario
from formation_mj.simulation import CommandError, Sample, Simulation

if TYPE_CHECKING:
    from formation_mj.batch.compare import compare
    from formation_mj.batch.sweep import sweep

# the batch tools pull in matplotlib: imported on first use
_LAZY = {"compare": "formation_mj.batch.compare", "sweep": "formation_mj.batch.sweep"}

__all__ = [
    "CAR_LIKE",
    "COMMAND_KINDS",
    "ENTRY_POINT_GROUP",
    "OMNIDIRECTIONAL",
    "PRESET_KEYS",
    "REFERENCE_TYPES",
    "ROBOT_TYPES",
    "UNICYCLE",
    "BatchLaw",
    "BatchObservation",
    "Command",
    "CommandError",
    "Controller",
    "FormationSlot",
    "MotorParams",
    "Observation",
    "Obstacle",
    "PathReference",
    "Preset",
    "Reference",
    "ReferenceSample",
    "RobotParams",
    "RobotState",
    "RobotType",
    "RunResult",
    "Sample",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "all_controllers",
    "build_reference",
    "check_keys",
    "compare",
    "get_angle",
    "get_controller",
    "get_float",
    "get_int",
    "get_str",
    "get_vector",
    "l_psi",
    "l_psi_rates",
    "leader_frame_offset",
    "load_entry_points",
    "load_plugins",
    "load_scenario",
    "parse_scenario",
    "register_controller",
    "register_preset",
    "register_reference",
    "register_robot_type",
    "rot",
    "run",
    "run_worlds",
    "slot_position",
    "sweep",
    "wrap",
]


_F = TypeVar("_F", bound=Callable[..., Any])


def _with_entry_points(fn: _F) -> _F:
    """The API's entry: the installed packages' entry points are loaded (once) before `fn` runs."""

    @functools.wraps(fn)
    def call(*args: Any, **kwargs: Any) -> Any:
        load_entry_points()
        return fn(*args, **kwargs)

    return call  # type: ignore[return-value]


get_controller = _with_entry_points(_controllers.get_controller)
all_controllers = _with_entry_points(_controllers.all_controllers)
load_scenario = _with_entry_points(_schema.load_scenario)
parse_scenario = _with_entry_points(_schema.parse_scenario)
run = _with_entry_points(_runner.run)
run_worlds = _with_entry_points(_runner.run_worlds)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
