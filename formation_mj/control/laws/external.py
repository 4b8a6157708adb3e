"""Commands from outside the loop: the law of a robot whose commands the caller of
`formation_mj.Simulation.step` gives every control step (`controller = "external"`).

No paper: the robot runs no law of formation-mj. Its commands pass through the same input limits,
drive layer and plant as any law's. The gain `command` names their kind (a kind of
`COMMAND_KINDS` that the robot's drive takes); the width is the robot's full body command (3 for
a holonomic robot, 2 otherwise), or one torque per driven wheel.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from formation_mj.control.base import COMMAND_KINDS, BatchLaw, BatchObservation, Controller, accepted_shapes
from formation_mj.control.gains import choice
from formation_mj.control.registry import register_controller
from formation_mj.kinds import KIND_NAMES

ANY_ROLE = "any"
EXTERNAL = "external"


def command_width(law: Controller) -> int:
    """The width of the external commands of the robot `law` runs."""
    shapes = accepted_shapes(law.params)[law.gains["command"]]
    return max(s[0] for s in shapes)


@register_controller()
class External(Controller):
    name = EXTERNAL
    role = ANY_ROLE
    source = "none: the caller of Simulation.step gives the commands"
    description = "commands given every control step by the caller (formation_mj.Simulation)"
    kinds = tuple(KIND_NAMES)
    defaults = {"command": "velocity"}
    gain_ranges = {"command": choice(*COMMAND_KINDS, why="the kind of the commands the caller gives")}

    @classmethod
    def batch(cls, laws: Sequence[Controller]) -> BatchLaw:
        return _Waiting(laws[0].gains["command"], command_width(laws[0]), len(laws))


class _Waiting(BatchLaw):
    """NaN rows: the caller's commands replace them (a missing one is refused before the step)."""

    def __init__(self, kind: str, width: int, n: int):
        self.kind, self.width = kind, width
        self._rows = np.full((n, width), np.nan)

    def step(self, obs: BatchObservation) -> np.ndarray:
        return self._rows
