"""The controller interface: what a law sees each control step and what it returns.

A law never sees MuJoCo. Each control step it receives an `Observation` (time, its own measured
state, the leader state as received, its goal, neighbours and obstacles) and returns a
`Command` of one of the kinds in `COMMAND_KINDS`; the robot's drive layer turns that into wheel
torques with the nominal `RobotParams`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from formation_mj.control.channels import Channel, default_channels
from formation_mj.control.gains import GainRange
from formation_mj.kinds import OMNIDIRECTIONAL, UNICYCLE, kind_name
from formation_mj.params import RobotParams

if TYPE_CHECKING:  # control.reference builds on ReferenceSample below
    from formation_mj.control.reference import Reference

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
        reference: the leader's `Reference` (`reference(t)` samples it at any time), for laws that
            run their own reference clock (seed 000's reference freeze); None for followers.
    """

    t: float
    own: RobotState
    goal: ReferenceSample | FormationSlot
    leader: RobotState | None = None
    neighbours: Mapping[str, RobotState] = field(default_factory=dict)
    neighbour_slots: Mapping[str, FormationSlot] = field(default_factory=dict)
    obstacles: tuple[Obstacle, ...] = ()
    reference: Reference | None = None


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
        steer: (n,) steering angles [rad] (car-like robots; 0 for the others); None where not given.
        neighbours: (n, m, 8) the other robots of each row's world as measured, in the world's robot
            order without the row's own; only for a law with `uses_neighbours` (else None).
        neighbour_slots: (n, m, 4) their formation slots (NaN for a robot without one), likewise.
        per_robot: each robot's `Observation`, built on call (laws read what stays fixed for a run
            there at reset: obstacles, neighbour names, the `Reference`).
    """

    t: float
    own: np.ndarray
    leader: np.ndarray | None = None
    slots: np.ndarray | None = None
    reference: ReferenceSample | None = None
    steer: np.ndarray | None = None
    neighbours: np.ndarray | None = None
    neighbour_slots: np.ndarray | None = None
    per_robot: Callable[[], Sequence[Observation]] | None = None


class BatchLaw:
    """The array interface the loop runs every law through: the n robots of a group at once, row j
    the group's robot j. Each `Controller` class is one (its array form), and `StepLaws` runs the
    laws that write only the per-robot `step` through it.

    `command_kind` and `command_width` name the command each step returns: (n, width) values of
    that kind (`StepLaws` learns them from its robots' commands). Diagnostics are (n,) arrays of the
    law's `signals`. A law with `uses_neighbours` is given the other robots' states and slots
    (`BatchObservation.neighbours`); the others are not, which saves the gather every step.
    """

    command_kind: str = "velocity"
    command_width: int = 2
    uses_neighbours: bool = False

    def reset_rows(self, obs: BatchObservation) -> None:
        """Initialise from the first observation."""

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        """(n, width) commands of `command_kind`."""
        raise NotImplementedError

    def applied_rows(self, values: np.ndarray) -> None:
        """Told the (n, width) commands actually applied after input limits (observers use it)."""

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        """signal -> (n,) values of this step."""
        return {}


class LawFault(Exception):
    """The law of one robot of a `BatchLaw` failed: `row` is the robot's row in the block.

    Either `error` is what it raised, or `returned` completes "... returned <returned>".
    """

    def __init__(self, row: int, error: Exception | None = None, returned: str = ""):
        super().__init__(returned or str(error))
        self.row, self.error, self.returned = row, error, returned


class StepLaws(BatchLaw):
    """Laws that write only the per-robot `step`, as one `BatchLaw`: each robot's `step` in robot
    order, the commands checked (kind, shape, finite) and stacked. One kind and width per step for all."""

    def __init__(self, laws: Sequence[Controller]):
        self.laws = list(laws)
        self.command_kind, self.command_width = "", 0  # not known before the first step
        self._commands: list[Command] = []
        self._shapes = [accepted_shapes(law.params) for law in self.laws]
        # the law's `applied` only where it has one (its own, or its array form's): it is called
        # every step for every robot
        self._observers = [j for j, law in enumerate(self.laws) if type(law).applied is not Controller.applied
                           or type(law).applied_rows is not BatchLaw.applied_rows]

    def reset_rows(self, obs: BatchObservation) -> None:
        assert obs.per_robot is not None  # the loop gives every group its robots' observations
        for j, (law, o) in enumerate(zip(self.laws, obs.per_robot(), strict=True)):
            try:
                law.reset(o)
            except Exception as exc:  # a law's bug: the loop names law, robot and step
                raise LawFault(j, exc) from exc

    def step_rows(self, obs: BatchObservation) -> np.ndarray:
        assert obs.per_robot is not None  # the loop gives every group its robots' observations
        commands = self._commands = []
        for j, (law, o) in enumerate(zip(self.laws, obs.per_robot(), strict=True)):
            try:
                cmd = law.step(o)
            except Exception as exc:
                raise LawFault(j, exc) from exc
            _check_command(j, self._shapes[j], cmd)
            commands.append(cmd)
        first = commands[0]
        kind, width = self.command_kind, self.command_width = first.kind, len(first.values)
        for j, cmd in enumerate(commands):
            if cmd.kind != kind or len(cmd.values) != width:
                raise LawFault(j, returned=f"a {cmd.kind} command of {len(cmd.values)} values, unlike the "
                                          f"{kind} command of {width} of its law's first robot")
        return np.array([cmd.values for cmd in commands], float)

    def applied_rows(self, values: np.ndarray) -> None:
        for j in self._observers:
            cmd = self._commands[j]
            # the law's own command where the limits left it, as `clip_command` gave it before
            same = np.array_equal(values[j], cmd.values)
            self.laws[j].applied(cmd if same else Command(cmd.kind, values[j].copy()))

    def diagnostics_rows(self) -> dict[str, np.ndarray]:
        diags = [law.diagnostics() for law in self.laws]
        return {s: np.array([d.get(s, np.nan) for d in diags], float) for s in self.laws[0].signals}


def _check_command(row: int, shapes: dict[str, tuple[tuple[int, ...], ...]], cmd: object) -> None:
    """A `Command` of a shape the robot takes, finite; else `LawFault` saying what came back."""
    if isinstance(cmd, Command) and isinstance(cmd.values, np.ndarray) and \
            cmd.values.shape in shapes.get(cmd.kind, ()) and math.isfinite(float(cmd.values.sum())):
        return  # the common case, checked cheaply every step
    if not isinstance(cmd, Command):
        raise LawFault(row, returned=f"{type(cmd).__name__}, not a Command")
    values = np.asarray(cmd.values)
    if values.shape not in shapes.get(cmd.kind, ()):
        raise LawFault(row, returned=f"a {cmd.kind} command of shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise LawFault(row, returned=f"a non-finite command {values.tolist()}")


def accepted_shapes(params: RobotParams) -> dict[str, tuple[tuple[int, ...], ...]]:
    """The command shapes a robot takes, by kind (a holonomic robot also takes unicycle commands)."""
    body = ((2,), (3,)) if params.holonomic else ((2,),)
    return {"velocity": body, "acceleration": body, "wrench": body,
            "wheel_torque": ((params.n_wheels,),), "drive_steer": ((2,),)}


def batch_law(laws: Sequence[Controller]) -> BatchLaw:
    """The `BatchLaw` that runs `laws` (instances of one class): the class's array form where it
    has one and one block of it can run them all (`stackable`), else `StepLaws`."""
    cls = type(laws[0])
    return cls.stack(laws) if cls.array_form() and cls.stackable(laws) else StepLaws(laws)


class Controller(BatchLaw):
    """Base class of every leader tracker and follower law: one class per law.

    An instance is built for one robot (`__init__`: its `params`, its `gains`, the law's `defaults`
    updated with the scenario's `[controllers.<name>]` table and the robot's own, and the
    `control_period`). The law itself is its array form (`BatchLaw`): `stack` joins the robots of
    one group into one instance of the class whose `members` are their instances, row j robot j;
    `setup` builds that block's constant arrays from its `members`, and `reset_rows`, `step_rows`,
    `applied_rows` and `diagnostics_rows` run it. The per-robot methods (`reset`, `step`, `applied`,
    `diagnostics`) then need not be written: they run the robot alone as a block of one.

    A law may instead write only the per-robot `step(obs) -> Command` (and `reset`, `applied`,
    `diagnostics`) with its state on the instance; the loop then runs it through `StepLaws`. A
    subclass that overrides `step` runs its own `step`, never an array form it inherits.

    Class attributes:
        name: registry name used in scenario files.
        role: `leader` or `follower`.
        source: paper and equation, e.g. "seed 004 eq. 23-27 (Desai/Das SBC)".
        description: one line for `formation-mj list`.
        kinds: Campion kinds of robot the law can drive (formation_mj/kinds.py): it asks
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
        control_period_range_s: (shortest, longest) control period [s] the law is made for, both
            included, or None (the default): any. A law is always built with the scenario's
            period; this says which periods it refuses, checked by `validate` and the constructor.
        command_kind, command_width, uses_neighbours: of the array form (`BatchLaw`); `setup`
            may set the first two per block (e.g. by the robots' holonomy).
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
    control_period_range_s: ClassVar[tuple[float, float] | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "robot_types" in cls.__dict__:  # the old declaration would be silently ignored
            raise TypeError(f"{cls.__name__}: laws declare the Campion kinds they drive, not robot_types: "
                            "kinds = (UNICYCLE, ...) from formation_mj.kinds")
        if "batch" in cls.__dict__:  # the old two-class array form would be silently ignored
            raise TypeError(f"{cls.__name__}: a law's array form is the class itself (setup, step_rows, ...; "
                            "docs/api.md), not a classmethod batch returning a second class")

    @classmethod
    def unsupported(cls, robot: str, robot_type: str, kind: str) -> str | None:
        """Why the law cannot drive robot `robot` (of `robot_type`, Campion `kind`); None if it can."""
        if kind in cls.kinds:
            return None
        needs = " or ".join(kind_name(k) for k in cls.kinds)
        return (f"law {cls.name!r} does not support robot {robot!r} (type {robot_type}, {kind_name(kind)}): "
                f"it needs a robot of kind {needs}")

    @classmethod
    def period_unsupported(cls, robot: str, control_period: float) -> str | None:
        """Why the law cannot run robot `robot` at `control_period` [s]; None if it can."""
        needs = cls.control_period_range_s
        if needs is None or needs[0] <= control_period <= needs[1]:
            return None
        wanted = f"{needs[0]:g} s" if needs[0] == needs[1] else f"{needs[0]:g} to {needs[1]:g} s"
        return f"robot {robot!r}: law {cls.name!r} needs a control period of {wanted}, not {control_period:g} s"

    @classmethod
    def command_channels(cls, kind: str, width: int) -> tuple[Channel, ...]:
        """The channels of this law's commands of `kind` and `width`: its own declaration, else the kind's."""
        if cls.channels is not None and len(cls.channels) == width:
            return cls.channels
        return default_channels(kind, width)

    def __init__(self, params: RobotParams, gains: Mapping[str, Any] | None = None, *, control_period: float):
        """`control_period` [s] is the scenario's, always given: no law runs at a period of its own."""
        unknown = set(gains or {}) - set(self.defaults)
        if unknown:
            raise KeyError(f"{self.name}: unknown gain(s) {sorted(unknown)}; expected {sorted(self.defaults)}")
        reason = self.period_unsupported(params.name, control_period)
        if reason is not None:
            raise ValueError(reason)
        self.params = params
        self.control_period = float(control_period)
        self.gains: dict[str, Any] = {**self.defaults, **(gains or {})}
        self.members: tuple[Controller, ...] = (self,)  # the rows of a block made by `stack`

    def check(self, obstacles: tuple[Obstacle, ...]) -> None:
        """Reject a set-up the law cannot run (called once at scenario load).

        Raises:
            ValueError: with a message naming the gain or obstacle at fault.
        """

    @classmethod
    def array_form(cls) -> bool:
        """Whether the class runs its array form: a class in its lineage writes `step_rows` and no
        class below that one overrides the per-robot `step`."""
        for klass in cls.__mro__:
            if "step_rows" in vars(klass):
                return klass is not BatchLaw
            if "step" in vars(klass):
                return False
        return False

    @classmethod
    def stackable(cls, laws: Sequence[Controller]) -> bool:
        """Whether one block can run all of `laws` (instances of `cls`), e.g. one command kind and
        width; where not, each robot runs alone (its block of one, through `StepLaws`)."""
        return True

    @classmethod
    def stack(cls, laws: Sequence[Controller]) -> Controller:
        """The robots of `laws` (instances of `cls`, one control period) as the rows of one
        instance of `cls`: `members` are `laws`, in row order. The block has no `params` and
        `gains` of its own: its array form reads each row's from `members`."""
        block = cls.__new__(cls)
        block.members = tuple(laws)
        block.setup()
        return block

    def setup(self) -> None:
        """The block's constant arrays (gains and parameters per row) from `members`; called once
        when the block is made, before `reset_rows`."""

    def reset(self, obs: Observation) -> None:
        """Initialise internal state from the first observation (an array-form law: its block of one)."""
        if self._writes_rows():
            self._alone().reset_rows(_one_row(obs))

    def step(self, obs: Observation) -> Command:
        """The law's command: an array-form law runs its block of one."""
        if not self._writes_rows():
            raise NotImplementedError(f"{type(self).__name__} defines neither step nor step_rows")
        one = self._alone()
        return Command(one.command_kind, one.step_rows(_one_row(obs))[0])

    def applied(self, command: Command) -> None:
        """Told the command actually applied after input limits (observers use it); an array-form
        law's block of one is told it as its one row."""
        one = self.__dict__.get("_one")
        if one is not None:
            one.applied_rows(np.asarray(command.values, float)[None])

    def diagnostics(self) -> dict[str, float]:
        """Current values of `signals` (empty by default; a block of one's, for an array-form law)."""
        one = self.__dict__.get("_one")
        return {} if one is None else {s: float(v[0]) for s, v in one.diagnostics_rows().items()}

    def _writes_rows(self) -> bool:
        return type(self).step_rows is not BatchLaw.step_rows

    def _alone(self) -> Controller:
        """This robot alone as a block of its class (made on first use)."""
        one = self.__dict__.get("_one")
        if one is None:
            one = self._one = type(self).stack([self])
        return one


def _one_row(obs: Observation) -> BatchObservation:
    """`obs` as the `BatchObservation` of a group of one robot."""
    row = lambda s: np.array([[s.x, s.y, s.theta, s.u, s.w, s.omega, s.a, s.alpha]])  # noqa: E731 (STATE_COLUMNS)
    goal = obs.goal
    one = lambda: (obs,)  # noqa: E731 (the robot's own `Observation`, as the loop's `per_robot`)
    steer = np.array([obs.own.steer])
    names = list(obs.neighbours)
    slot = lambda s: [np.nan] * 4 if s is None else [s.l_d, s.psi_d, s.dl_d, s.dpsi_d]  # noqa: E731
    nb = np.array([[row(obs.neighbours[n])[0] for n in names]]).reshape(1, len(names), 8)
    nb_slots = np.array([[slot(obs.neighbour_slots.get(n)) for n in names]]).reshape(1, len(names), 4)
    if isinstance(goal, FormationSlot):
        return BatchObservation(obs.t, row(obs.own), row(obs.leader),
                                np.array([[goal.l_d, goal.psi_d, goal.dl_d, goal.dpsi_d]]), steer=steer, per_robot=one,
                                neighbours=nb, neighbour_slots=nb_slots)
    return BatchObservation(obs.t, row(obs.own), reference=goal, steer=steer, per_robot=one,
                            neighbours=nb, neighbour_slots=nb_slots)
