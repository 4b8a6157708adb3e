"""What each channel of a law's command is: symbol, unit and name, for figures and tables.

By default a channel follows from the command kind and its width (`default_channels`); a law
whose numbers mean something else declares its own `Controller.channels`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Channel:
    """One command component. `symbol` is matplotlib mathtext without the dollars (`\\omega`)."""

    symbol: str
    unit: str
    name: str

    @property
    def label(self) -> str:
        """Axis label: `$\\omega$ [rad/s]`."""
        return f"${self.symbol}$ [{self.unit}]"


_BY_KIND: dict[tuple[str, int], tuple[Channel, ...]] = {
    ("velocity", 2): (Channel("v", "m/s", "forward speed"), Channel(r"\omega", "rad/s", "yaw rate")),
    ("velocity", 3): (Channel("u", "m/s", "forward speed"), Channel("w", "m/s", "lateral speed"),
                      Channel(r"\omega", "rad/s", "yaw rate")),
    ("acceleration", 2): (Channel("a", "m/s²", "forward acceleration"), Channel(r"\beta", "rad/s²", "yaw acceleration")),
    ("acceleration", 3): (Channel("a_u", "m/s²", "forward acceleration"), Channel("a_w", "m/s²", "lateral acceleration"),
                          Channel(r"\beta", "rad/s²", "yaw acceleration")),
    ("wrench", 2): (Channel("F_x", "N", "forward force"), Channel("M_z", "N·m", "yaw torque")),
    ("wrench", 3): (Channel("F_x", "N", "forward force"), Channel("F_y", "N", "lateral force"),
                    Channel("M_z", "N·m", "yaw torque")),
    ("drive_steer", 2): (Channel(r"\tau", "N·m", "rear-axle torque"), Channel(r"\dot\delta", "rad/s", "steering rate")),
}


def default_channels(kind: str, width: int) -> tuple[Channel, ...]:
    """The channels of a command of `kind` with `width` values (wheel torques: one per wheel)."""
    if kind == "wheel_torque":
        return tuple(Channel(f"\\tau_{{{i + 1}}}", "N·m", f"wheel {i + 1} torque") for i in range(width))
    if (kind, width) in _BY_KIND:
        return _BY_KIND[(kind, width)]
    return tuple(Channel(f"u_{{{i + 1}}}", "–", f"{kind} component {i + 1}") for i in range(width))
