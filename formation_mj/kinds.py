"""Campion's kinematic classes (m, s) of wheeled robots: what a law asks of a robot.

m is the degree of mobility (independent velocities the wheels leave free), s the degree of
steerability (independently steered wheels). A robot type declares its kind; a control law
declares the kinds it can drive (`Controller.kinds`), so no law names a robot type. Plain data:
the control package imports it, so it imports nothing.
"""

from __future__ import annotations

OMNIDIRECTIONAL = "(3,0)"
UNICYCLE = "(2,0)"
STEERED_UNICYCLE = "(2,1)"
CAR_LIKE = "(1,1)"
TWO_STEER = "(1,2)"

KIND_NAMES: dict[str, str] = {
    OMNIDIRECTIONAL: "omnidirectional",
    UNICYCLE: "unicycle",
    STEERED_UNICYCLE: "steered unicycle",
    CAR_LIKE: "car-like",
    TWO_STEER: "two-steer",
}


def mobility_steerability(kind: str) -> tuple[int, int]:
    """(m, s) of a kind string such as "(2,0)".

    Raises:
        ValueError: not one of Campion's five classes.
    """
    if kind not in KIND_NAMES:
        raise ValueError(f"unknown Campion kind {kind!r}; expected one of {', '.join(KIND_NAMES)}")
    m, s = kind.strip("()").split(",")
    return int(m), int(s)


def is_holonomic(kind: str) -> bool:
    """A robot of this kind can move sideways: mobility 3, Campion's (3,0)."""
    return mobility_steerability(kind)[0] == 3


def is_steered(kind: str) -> bool:
    """A robot of this kind turns by steering a wheel: steerability at least 1."""
    return mobility_steerability(kind)[1] >= 1


class KindCapabilities:
    """`holonomic` and `steered` of anything with a Campion `kind` (robot types, RobotParams)."""

    kind: str  # a class without fields of its own: the dataclasses that mix it in declare `kind`

    @property
    def holonomic(self) -> bool:
        """The robot can move sideways."""
        return is_holonomic(self.kind)

    @property
    def steered(self) -> bool:
        """The robot turns by steering a wheel (steerability at least 1: car-like, steered unicycle, two-steer)."""
        return is_steered(self.kind)

    @property
    def carlike(self) -> bool:
        """The robot is Campion's (1,1): one steered axle, the bicycle model's geometry."""
        return self.kind == CAR_LIKE


def kind_name(kind: str) -> str:
    """A kind in words, for messages: "car-like (1,1)"."""
    return f"{KIND_NAMES.get(kind, 'unknown')} {kind}"
