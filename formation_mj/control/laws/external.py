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

from formation_mj.control.base import COMMAND_KINDS, BatchObservation, Controller, accepted_shapes
from formation_mj.control.controllers import register_controller
from formation_mj.control.gains import choice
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
    def stackable(cls, laws: Sequence[Controller]) -> bool:
        """One block for robots whose commands have one kind and width."""
        return len({(law.gains["command"], command_width(law)) for law in laws}) == 1

    def setup(self) -> None:
        first = self.members[0]
        self.command_kind, self.command_width = first.gains["command"], command_width(first)
        # NaN rows: the caller's commands replace them (a missing one is refused before the step)
        self._waiting = np.full((len(self.members), self.command_width), np.nan)

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        return self._waiting
