"""The layout of a run's trajectory (`RunResult.trajectory`, `trajectory.npz`): every key, its
shape, dtype, unit and meaning, in the order a run writes them.

Axes: `n` control instants, `R` robots, `W` the most driven wheels of any robot (a robot with
fewer has NaN in the rest), `m` contact events, `B` bodies that can touch (robots, then
obstacles, then walls). The loop allocates the per-sample arrays from `SAMPLES`, the runner adds
`ROBOT_COLUMNS` and `SAFETY`; metrics, figures, the audit and the recordings read these keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Key:
    """One trajectory array: its name, axes (`n`, `R`, `W`, `m`, `B` or a fixed length), dtype,
    unit, meaning and (per-sample arrays) the value it holds until written."""

    name: str
    axes: tuple[str | int, ...]
    dtype: str  # "float64", "bool", "int64" or "str"
    unit: str
    meaning: str
    fill: float | bool | int = np.nan

    def shape(self, sizes: Mapping[str, int]) -> tuple[int, ...]:
        """The array's shape for the axis sizes of one run."""
        return tuple(a if isinstance(a, int) else sizes[a] for a in self.axes)


def _k(name: str, axes: str, dtype: str, unit: str, meaning: str, fill: float | bool | int = np.nan) -> Key:
    return Key(name, tuple(int(a) if a.isdigit() else a for a in axes.split()), dtype, unit, meaning, fill)


# Written by the loop (sim/loop.py), one row per control instant.
SAMPLES: tuple[Key, ...] = (
    _k("t", "n", "float64", "s", "simulated time of each control instant"),
    _k("pose", "n R 3", "float64", "m, m, rad", "true world pose (x, y, theta) of each robot's body origin"),
    _k("pos3", "n R 3", "float64", "m", "3-D position of each root body (nominal plant: z = 0)"),
    _k("quat", "n R 4", "float64", "1", "orientation quaternion (w, x, y, z) of each root body"),
    _k("vel", "n R 3", "float64", "m/s, m/s, rad/s", "true body-frame velocity (u, w, omega)"),
    _k("command", "n R 3", "float64", "per command kind", "the law's command values (kind: `command_kind`)"),
    _k("torque_request", "n R W", "float64", "N m", "wheel torque the drive asked for"),
    _k("torque_delivered", "n R W", "float64", "N m", "wheel torque the plant applied (motor limits included)"),
    _k("voltage", "n R W", "float64", "V", "motor voltage"),
    _k("wheel_rate", "n R W", "float64", "rad/s", "wheel spin rate"),
    _k("wheel_angle", "n R W", "float64", "rad", "wheel spin angle (nominal plant: integrated rate)"),
    _k("reference", "n 3", "float64", "m, m, rad", "the leader's reference (x, y, theta); NaN without one"),
    _k("robot_reference", "n R 3", "float64", "m, m, rad",
       "the reference each leader with a law tracks (its own `reference`, else the scenario's); NaN for the others"),
    _k("l", "n R", "float64", "m", "follower's distance l to its leader's look-ahead point"),
    _k("psi", "n R", "float64", "rad", "follower's bearing psi from its leader"),
    _k("l_d", "n R", "float64", "m", "desired l of the follower's slot"),
    _k("psi_d", "n R", "float64", "rad", "desired psi of the follower's slot"),
    _k("distance_error", "n R", "float64", "m", "l - l_d"),
    _k("bearing_error", "n R", "float64", "rad", "psi - psi_d, wrapped (NaN for a slot on the leader, l_d = 0)"),
    _k("position_error", "n R", "float64", "m", "distance of the follower's look-ahead point from its slot"),
    _k("slot", "n R 2", "float64", "m", "world position of the follower's slot"),
    _k("tracking_error", "n", "float64", "m", "distance of the leader from its reference"),
    _k("motor_saturated", "n R", "bool", "-", "a motor hit its voltage or current limit", False),
    _k("input_saturated", "n R", "bool", "-", "the law's command was clipped to the robot's limits", False),
    _k("filter_changed", "n R", "bool", "-", "the safety filter changed the robot's command (`command` is the filtered one)",
       False),
    _k("filter_deviation", "n R", "float64", "command units^2", "|u - u_law|^2: how far the safety filter moved the command",
       0.0),
    _k("filter_deviation_acc", "n R", "float64", "(m/s^2)^2",
       "the filter's change as the barrier point's acceleration, |J (u - u_law)|^2 (velocity commands: per control period)",
       0.0),
    _k("filter_fallback", "n R", "bool", "-", "the filter's program failed or was infeasible: the robot braked", False),
    _k("robot_contacts", "n", "int64", "-", "robot-robot pairs in contact", 0),
    _k("obstacle_contacts", "n", "int64", "-", "robot-obstacle and robot-wall pairs in contact", 0),
    _k("fallback_active", "n R", "bool", "-", "the follower runs its communication fallback", False),
    _k("steer", "n R", "float64", "rad", "steering angle (car-like robots; 0 otherwise)", 0.0),
)
# A law's diagnostic signal s of robot r: `diag/<r>/<s>`, shape (n,), float64 (the law's `signals`).
DIAG_PREFIX = "diag/"
# Written by the loop after the run: one row per contact (step, body a, body b, depth [m]).
EVENTS = _k("contact_events", "m 4", "float64", "-, -, -, m", "contacts: step, body a, body b (in `contact_bodies`), depth")

# Per-robot descriptive columns (runner.robot_columns), in the scenario's robot order.
ROBOT_COLUMNS: tuple[Key, ...] = (
    _k("robot_names", "R", "str", "-", "robot names"),
    _k("robot_types", "R", "str", "-", "robot types (diffdrive, omni, carlike, ...)"),
    _k("roles", "R", "str", "-", "leader or follower"),
    _k("leaders", "R", "str", "-", "the robot each one follows ('' for a leader)"),
    _k("controllers", "R", "str", "-", "each robot's law"),
    _k("command_kind", "R", "str", "-", "what `command` holds: velocity, acceleration, wrench or drive_steer"),
    _k("voltage_limit", "R", "float64", "V", "motor voltage limit"),
    _k("torque_limit", "R", "float64", "N m", "wheel torque limit of the motor"),
    _k("lookahead", "R", "float64", "m", "look-ahead distance d"),
    _k("body_radius", "R", "float64", "m", "radius of the robot's footprint circle"),
)

# Added by safety.annotate.
SAFETY: tuple[Key, ...] = (
    _k("min_clearance_m", "n", "float64", "m", "smallest footprint clearance at each instant (negative: overlap)"),
    _k("contact_bodies", "B", "str", "-", "names of the bodies that can touch"),
    _k("contact_kinds", "B", "str", "-", "kind of each body: robot, obstacle or wall"),
)

LAYOUT: dict[str, Key] = {k.name: k for k in (*SAMPLES, EVENTS, *ROBOT_COLUMNS, *SAFETY)}

# Groups the recordings plot, in their order (record/rerun_log.py).
FOLLOWER_SIGNALS = ("distance_error", "bearing_error", "l", "l_d", "psi", "psi_d", "position_error")
WHEEL_SIGNALS = ("torque_request", "torque_delivered", "voltage", "wheel_rate")
SATURATION_SIGNALS = ("motor_saturated", "input_saturated")


def allocate(n: int, robots: int, wheels: int, period: float) -> dict[str, np.ndarray]:
    """The loop's per-sample arrays for n instants, filled with each key's `fill`; `t` is set."""
    sizes = {"n": n, "R": robots, "W": wheels}
    return {k.name: np.arange(n) * period if k.name == "t" else np.full(k.shape(sizes), k.fill, dtype=k.dtype)
            for k in SAMPLES}


def robot_columns(values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-robot columns in the declared order; a missing or undeclared column is an error."""
    names = [k.name for k in ROBOT_COLUMNS]
    if set(values) != set(names):
        raise KeyError(f"robot columns {sorted(values)} are not the declared {names}")
    return {name: values[name] for name in names}


def declared(key: str) -> Key | None:
    """The declaration of a trajectory key (a `diag/<robot>/<signal>` key: float64 over `n`)."""
    if key.startswith(DIAG_PREFIX):
        return Key(key, ("n",), "float64", "law's", "a law's diagnostic signal")
    return LAYOUT.get(key)
