"""Robotarium scripts on MuJoCo physics: the Robotarium simulator's `Robotarium` class, constants and
sensors on the GTernal robot (docs/robotarium.md)."""

from formation_mj.robotarium.robotarium import Robotarium

__all__ = ["Robotarium"]
