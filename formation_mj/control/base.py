"""The controller interface: what a law sees each control step and what it returns.

A law never sees MuJoCo. Each control step it receives an `Observation` (time, its own measured
state, the leader state as received, its goal, neighbours and obstacles) and returns a
`Command` of one of the kinds in `COMMAND_KINDS`; the robot's drive layer turns that into wheel
torques with the nominal `RobotParams`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from formation_mj.control.channels import Channel, default_channels
from formation_mj.control.gains import GainRange
from formation_mj.params import RobotParams
from formation_mj.robots.kinds import OMNIDIRECTIONAL, UNICYCLE, kind_name

# kind -> meaning of `Command.values`
COMMAND_KINDS: dict[str, str] = {
    "velocity": "(v, omega) unicycle, or (u, w, omega) holonomic body-frame velocities [m/s, rad/s]",
    "acceleration": "(a, beta) unicycle, or (a_u, a_w, beta) holonomic body-frame accelerations",
    "wrench": "(F_u, M) unicycle, or (F_u, F_w, M) holonomic body-frame force [N] and yaw torque [N m]",
    "wheel_torque": "one torque request per driven wheel [N m]",
    "drive_steer": "car-like only: (rear-axle torque [N m], steering rate [rad/s])",
}


@dataclass(frozen=True)
class RobotState:
    """Measured state of one robot. Velocities are of the body origin, in the body frame.

    Attributes:
        x, y, theta: pose in the world [m, m, rad].
        u, w, omega: forward and lateral velocity [m/s] and yaw rate [rad/s].
        a, alpha: forward and yaw accelerations (backward differences over the control period).
        wheel_rates: (n_wheels,) driven-wheel rates [rad/s].
        steer: steering angle [rad] (car-like only).
        stamp: time at which this state was measured [s] (older than `t` when delayed).
    """

    x: float
    y: float
    theta: float
    u: float = 0.0
    w: float = 0.0
    omega: float = 0.0
    a: float = 0.0
    alpha: float = 0.0
    wheel_rates: np.ndarray = field(default_factory=lambda: np.zeros(0))
    steer: float = 0.0
    stamp: float = 0.0

    @property
    def v(self) -> float:
        """Forward speed (unicycle name for `u`)."""
        return self.u

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])

    def lookahead_point(self, d: float) -> np.ndarray:
        """P = p + d e(theta)."""
        return np.array([self.x + d * np.cos(self.theta), self.y + d * np.sin(self.theta)])


@dataclass(frozen=True)
class ReferenceSample:
    """Leader reference at one instant: pose, velocities and their derivatives.

    Attributes:
        p, dp, ddp: (2,) position [m], velocity [m/s], acceleration [m/s^2] in the world.
        theta: reference heading [rad]; v: signed forward speed (negative when reversing).
        omega: reference yaw rate; dv, domega: their time derivatives.
    """

    p: np.ndarray
    dp: np.ndarray
    ddp: np.ndarray
    theta: float
    v: float
    omega: float
    dv: float = 0.0
    domega: float = 0.0


@dataclass(frozen=True)
class FormationSlot:
    """A follower's desired place relative to the robot it follows (the l-psi convention).

    psi is measured counter-clockwise from the leader's heading to the ray from the leader's
    origin to the follower's look-ahead point P = p + d e(theta); psi = pi is straight behind.

    Attributes:
        leader: name of the robot followed.
        l_d, psi_d: desired separation [m] and bearing [rad].
        dl_d, dpsi_d: their rates (feed-forward, zero for piecewise-constant formations).
    """

    leader: str
    l_d: float
    psi_d: float
    dl_d: float = 0.0
    dpsi_d: float = 0.0

    @property
    def offset(self) -> np.ndarray:
        """Desired look-ahead point in the leader frame, (l*_X, l*_Y) = l_d e(psi_d)."""
        return np.array([self.l_d * np.cos(self.psi_d), self.l_d * np.sin(self.psi_d)])


@dataclass(frozen=True)
class Obstacle:
    """A vertical obstacle seen from above: a disc (radius) or a box (half sizes, yaw)."""

    name: str
    shape: str
    center: np.ndarray
    radius: float = 0.0
    half_size: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0


@dataclass(frozen=True)
class Observation:
    """Everything a law may use at one control step.

    Attributes:
        t: simulated time [s].
        own: the robot's own measured state.
        goal: a `ReferenceSample` for a leader tracker, a `FormationSlot` for a follower.
        leader: the followed robot's state as received (possibly delayed or stale); None for leaders.
        neighbours: the other robots' states by name (as measured), for consensus-type laws.
        neighbour_slots: the other followers' formation slots by name.
        obstacles: obstacles of the scene.
        reference: the leader reference as a function of time, for laws that run their own
            reference clock (seed 000's reference freeze); None for followers.
    """

    t: float
    own: RobotState
    goal: ReferenceSample | FormationSlot
    leader: RobotState | None = None
    neighbours: Mapping[str, RobotState] = field(default_factory=dict)
    neighbour_slots: Mapping[str, FormationSlot] = field(default_factory=dict)
    obstacles: tuple[Obstacle, ...] = ()
    reference: Callable[[float], ReferenceSample] | None = None


@dataclass(frozen=True)
class Command:
    """A law's output: `kind` names the meaning of `values` (see COMMAND_KINDS)."""

    kind: str
    values: np.ndarray

    def __post_init__(self) -> None:
        if self.kind not in COMMAND_KINDS:
            raise ValueError(f"unknown command kind {self.kind!r}; expected one of {sorted(COMMAND_KINDS)}")


# columns of a state row in `BatchObservation` (a `RobotState` without wheel rates, steer and stamp)
STATE_COLUMNS = ("x", "y", "theta", "u", "w", "omega", "a", "alpha")


@dataclass(frozen=True)
class BatchObservation:
    """What a group of robots running one law sees at one control step, as arrays; row j is the
    group's robot j.

    Attributes:
        t: simulated time [s].
        own: (n, 8) measured states, columns `STATE_COLUMNS`.
        leader: (n, 8) the followed robots' states as received; None for a group of leaders.
        slots: (n, 4) formation slots (l_d, psi_d, dl_d, dpsi_d); None for a group of leaders.
        reference: the leader reference at t; None for followers.
    """

    t: float
    own: np.ndarray
    leader: np.ndarray | None = None
    slots: np.ndarray | None = None
    reference: ReferenceSample | None = None


class BatchLaw:
    """A vectorised stand-in for several instances of one law (`Controller.batch`).

    `kind` and `width` fix the command every step returns: (n, width) values of that kind.
    Diagnostics are (n,) arrays of the law's `signals`.
    """

    kind: str = "velocity"
    width: int = 2

    def reset(self, obs: BatchObservation) -> None:
        """Initialise from the first observation."""

    def step(self, obs: BatchObservation) -> np.ndarray:
        raise NotImplementedError

    def diagnostics(self) -> dict[str, np.ndarray]:
        return {}


class Controller:
    """Base class of every leader tracker and follower law.

    Subclasses set the class attributes, read gains from `self.gains` (the law's `defaults`
    updated with the scenario's `[controllers.<name>]` table) and implement `step`. State kept
    between steps lives on the instance; `reset` is called once before the first step.

    Class attributes:
        name: registry name used in scenario files.
        role: `leader` or `follower`.
        source: paper and equation, e.g. "seed 004 eq. 23-27 (Desai/Das SBC)".
        description: one line for `formation-mj list`.
        kinds: Campion kinds of robot the law can drive (formation_mj/robots/kinds.py): it asks
            the robot's capabilities, never its type's name.
        defaults: default gains (the paper's where it prints them).
        gain_ranges: gain -> `GainRange` (formation_mj/control/gains.py): the sign and range the
            law's stability argument needs, enforced by `validate` (a law without one is unchecked).
        signals: names of the diagnostic signals `diagnostics()` returns (sliding surfaces,
            observer estimates), recorded each control step.
        signal_units: unit of each signal where it has one (figures label their axes with it).
        channels: what the command's values are (symbol, unit); None: they follow from the
            command kind (`default_channels`), which is right for every law that returns a
            kind's own quantities.
    """

    name: ClassVar[str] = ""
    role: ClassVar[str] = "follower"
    source: ClassVar[str] = ""
    description: ClassVar[str] = ""
    kinds: ClassVar[tuple[str, ...]] = (UNICYCLE, OMNIDIRECTIONAL)
    defaults: ClassVar[dict[str, Any]] = {}
    gain_ranges: ClassVar[dict[str, GainRange]] = {}
    signals: ClassVar[tuple[str, ...]] = ()
    signal_units: ClassVar[dict[str, str]] = {}
    channels: ClassVar[tuple[Channel, ...] | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "robot_types" in cls.__dict__:  # the old declaration would be silently ignored
            raise TypeError(f"{cls.__name__}: laws declare the Campion kinds they drive, not robot_types: "
                            "kinds = (UNICYCLE, ...) from formation_mj.robots.kinds")

    @classmethod
    def unsupported(cls, robot: str, robot_type: str, kind: str) -> str | None:
        """Why the law cannot drive robot `robot` (of `robot_type`, Campion `kind`); None if it can."""
        if kind in cls.kinds:
            return None
        needs = " or ".join(kind_name(k) for k in cls.kinds)
        return (f"law {cls.name!r} does not support robot {robot!r} (type {robot_type}, {kind_name(kind)}): "
                f"it needs a robot of kind {needs}")

    @classmethod
    def command_channels(cls, kind: str, width: int) -> tuple[Channel, ...]:
        """The channels of this law's commands of `kind` and `width`: its own declaration, else the kind's."""
        if cls.channels is not None and len(cls.channels) == width:
            return cls.channels
        return default_channels(kind, width)

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, dt: float = 0.01):
        unknown = set(gains or {}) - set(self.defaults)
        if unknown:
            raise KeyError(f"{self.name}: unknown gain(s) {sorted(unknown)}; expected {sorted(self.defaults)}")
        self.params = params
        self.dt = float(dt)
        self.gains: dict[str, Any] = {**self.defaults, **(gains or {})}

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """Reject a set-up the law cannot run (called once at scenario load).

        Raises:
            ValueError: with a message naming the gain or obstacle at fault.
        """

    def reset(self, obs: Observation) -> None:
        """Initialise internal state from the first observation."""

    def step(self, obs: Observation) -> Command:
        raise NotImplementedError

    def applied(self, command: Command) -> None:
        """Told the command actually applied after input limits (observers use it)."""

    def diagnostics(self) -> dict[str, float]:
        """Current values of `signals` (empty by default)."""
        return {}

    @classmethod
    def batch(cls, laws: Sequence[Controller]) -> BatchLaw | None:
        """A `BatchLaw` running `laws` (instances of `cls`) on arrays, or None (the default): then
        the loop calls each law's `step`. Laws that need `applied`, neighbours or obstacles keep None.
        """
        return None
