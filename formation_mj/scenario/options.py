"""Uncertainty, disturbance, sensor, communication and fault options of a scenario.

Each option is off unless its table is present; every random draw comes from the scenario's
seeded RNG (one independent stream per option), so switching one option on never changes the
numbers of another, and a run with every option off is bit-identical to the baseline.
Controllers always keep the nominal `RobotParams`: these options change only the simulated
physics and what the sensors and the radio deliver. Both plants apply the options of the papers'
model (mass and inertia errors, external loads, sensor noise, the radio, leader failure); what
the nominal model has no part for (tyres, floor, wheel bearings, motors) is refused on that plant
(`Options.refused_on`), never ignored.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from formation_mj.scenario.errors import ScenarioError
from formation_mj.scenario.fields import (
    check_keys,
    get_angle,
    get_float,
    get_int,
    get_str,
    get_vector,
    join,
    require_table,
)

ALL = "all"
LEADER = "leader"
FOLLOWERS = "followers"


@dataclass(frozen=True)
class Uncertainty:
    """Relative parameter variation, drawn uniformly in [-x, +x] (seed 002 eq. 26: 0.15)."""

    mass: float = 0.0
    inertia: float = 0.0
    friction: float = 0.0
    motor_k: float = 0.0
    motor_r: float = 0.0
    resample: str = "run"  # "run": drawn once; "step": redrawn every control step
    robots: tuple[str, ...] = (ALL,)
    fixed: Mapping[str, float] = field(default_factory=dict)  # exact factors instead of draws, e.g. mass = 1.15


@dataclass(frozen=True)
class Disturbance:
    """External load on robot chassis through `xfrc_applied`.

    kind `sine`: accelerations amplitude (ax, ay, atheta) * sin(2 pi f t + phase), applied as
    mass x term (force, world frame) and yaw inertia x term (torque) (seed 002 eq. 27);
    `constant`: force (fx, fy) [N] and torque [N m] from t_start to t_end; `impulse`: the same
    force held for `duration` from `t_start`.
    """

    kind: str
    robots: tuple[str, ...]
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    freq_hz: float = 0.0
    phase: float = 0.0
    force: tuple[float, float] = (0.0, 0.0)
    torque: float = 0.0
    t_start: float = 0.0
    t_end: float = math.inf


@dataclass(frozen=True)
class FloorPatch:
    """A floor region with its own wheel-floor sliding friction coefficient."""

    pos: tuple[float, float]
    half_size: tuple[float, float]
    friction: float


@dataclass(frozen=True)
class WheelLoss:
    """Bearing losses on the driven wheels: dry friction [N m] and viscous damping [N m s/rad]."""

    frictionloss: float = 0.0
    damping: float = 0.0
    robots: tuple[str, ...] = (ALL,)


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise (standard deviations) and constant biases on what the laws measure."""

    position: float = 0.0
    heading: float = 0.0
    velocity: float = 0.0
    yaw_rate: float = 0.0
    position_bias: tuple[float, float] = (0.0, 0.0)
    heading_bias: float = 0.0
    robots: tuple[str, ...] = (ALL,)


@dataclass(frozen=True)
class Communication:
    """Leader -> follower radio: update rate, fixed + random delay, packet loss (per follower)."""

    rate_hz: float = math.inf
    delay: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0


@dataclass(frozen=True)
class MotorFault:
    """From `t`, wheel `wheel` of `robot` loses `torque_loss` of its torque (`weak`), or is stuck."""

    robot: str
    wheel: int
    t: float
    kind: str  # "weak" | "stuck"
    torque_loss: float = 0.0


@dataclass(frozen=True)
class LeaderFailure:
    """At `t` the leader fails.

    mode `stop`: its motors are cut (it coasts to a stop and keeps broadcasting);
    `silent`: it keeps driving but stops broadcasting. Fallback: after `timeout` seconds without a
    message the followers switch to a virtual leader extrapolated from the last received state at
    its last velocities (`extrapolate`), or hold that last state (`hold`).
    """

    t: float
    mode: str = "silent"
    fallback: str = "extrapolate"
    timeout: float = 0.1


@dataclass(frozen=True)
class StartJitter:
    """Monte Carlo variation of the start poses, drawn once per run from the run's seed.

    Each selected robot's x and y move by independent draws of `position` [m] and its heading by
    `heading` [rad]: uniform in [-x, +x], or normal with standard deviation x. A draw that makes
    robots overlap (or leave the arena, or enter an obstacle) is redrawn, at most `attempts` times.
    """

    position: float = 0.0
    heading: float = 0.0
    distribution: str = "uniform"  # "uniform" | "normal"
    robots: tuple[str, ...] = (ALL,)
    attempts: int = 100


@dataclass(frozen=True)
class Options:
    uncertainty: Uncertainty | None = None
    disturbances: tuple[Disturbance, ...] = ()
    wheel_loss: WheelLoss | None = None
    floor_patches: tuple[FloorPatch, ...] = ()
    sensors: SensorNoise | None = None
    communication: Communication | None = None
    faults: tuple[MotorFault, ...] = ()
    leader_failure: LeaderFailure | None = None
    start_jitter: StartJitter | None = None

    @property
    def any(self) -> bool:
        return any((self.uncertainty, self.disturbances, self.wheel_loss, self.floor_patches, self.sensors, self.communication,
                    self.faults, self.leader_failure, self.start_jitter))

    def refused_on(self, plant: str) -> tuple[str, str] | None:
        """(key path, what is missing) of the first option `plant` cannot express; None if it
        expresses them all. The nominal plant is a rigid body driven by its commands: it has no
        tyres, floor, wheel bearings or motors."""
        if plant != "nominal":
            return None
        u = self.uncertainty
        for key, part in (("friction", "tyres"), ("motor_k", "motors"), ("motor_r", "motors")):
            if u is not None and (key in u.fixed or getattr(u, key) > 0):
                return (f"uncertainty.fixed.{key}" if key in u.fixed else f"uncertainty.{key}"), f"no {part}"
        if self.wheel_loss is not None:
            return "disturbances.wheels", "no wheel bearings"
        if self.floor_patches:
            return "disturbances.floor_patch", "no floor contact"
        if self.faults:
            return "faults.motor[0]", "no motors"
        if self.leader_failure is not None and self.leader_failure.mode == "stop":
            return "leader_failure.mode", "no motors to cut"
        return None

    def random_elements(self, plant: str) -> list[str]:
        """The options that draw random numbers on `plant`; empty: every seed gives the same run."""
        out = []
        u = self.uncertainty
        keys = ("mass", "inertia", "friction", "motor_k", "motor_r") if plant == "mujoco" else ("mass", "inertia")
        if u is not None and any(getattr(u, k) > 0 and k not in u.fixed for k in keys):
            out.append("uncertainty")
        s = self.sensors
        if s is not None and max(s.position, s.heading, s.velocity, s.yaw_rate) > 0:
            out.append("sensor noise")
        c = self.communication
        if c is not None and (c.jitter > 0 or c.loss > 0):
            out.append("radio jitter or loss")
        j = self.start_jitter
        if j is not None and max(j.position, j.heading) > 0:
            out.append("start jitter")
        return out


def refuse_on_plant(options: Options, plant: str, file: str | None = None) -> None:
    """Raise for an option `plant` cannot express (one line naming the key).

    Raises:
        ScenarioError: `options.refused_on(plant)` names one.
    """
    refused = options.refused_on(plant)
    if refused is not None:
        key, missing = refused
        raise ScenarioError(f"the {plant} plant cannot apply this option ({missing} in its model): "
                            "expected it removed, or --plant mujoco", key, file)


def _robots(table: Mapping[str, Any], path: str, names: Sequence[str], default: str = ALL) -> tuple[str, ...]:
    value = table.get("robots", default)
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list | tuple) or not all(isinstance(x, str) for x in items):
        raise ScenarioError("expected a robot name, 'all', 'leader', 'followers', or an array of names",
                            join(path, "robots"))
    for x in items:
        if x not in (ALL, LEADER, FOLLOWERS, *names):
            raise ScenarioError(f"no robot named {x!r}", join(path, "robots"))
    return tuple(items)


def select(robots: Sequence[str], names: Sequence[str], roles: Sequence[str]) -> list[int]:
    """Indices of the robots a `robots` selector names."""
    out = []
    for i, (n, role) in enumerate(zip(names, roles, strict=True)):
        if ALL in robots or n in robots or (LEADER in robots and role == "leader") or (
            FOLLOWERS in robots and role == "follower"
        ):
            out.append(i)
    return out


def _fraction(table: Mapping[str, Any], key: str, path: str) -> float:
    x = get_float(table, key, path, 0.0, non_negative=True)
    if x >= 1.0:
        raise ScenarioError("expected a fraction in [0, 1)", join(path, key))
    return x


def _spread_angle(table: Mapping[str, Any], path: str) -> float:
    """A non-negative angle spread given as `heading_rad` or `heading_deg` (not both), in radians."""
    if "heading_rad" in table and "heading_deg" in table:
        raise ScenarioError("give either heading_rad or heading_deg, not both", join(path, "heading_deg"))
    if "heading_deg" in table:
        return math.radians(get_float(table, "heading_deg", path, non_negative=True))
    return get_float(table, "heading_rad", path, 0.0, non_negative=True)


FACTOR_RANGE = (0.25, 4.0)  # a robot 4x heavier (or weaker) than its model is another robot, not an uncertainty


def _factor(table: Mapping[str, Any], key: str, path: str) -> float:
    """A fixed parameter factor, relative to the robot's own compiled value (mass x 1.15 and the like)."""
    x = get_float(table, key, path, positive=True)
    lo, hi = FACTOR_RANGE
    if not lo <= x <= hi:
        raise ScenarioError(f"factor {x:g} on the robot's own {key}: expected {lo:g} to {hi:g} (1 = as modelled)",
                            join(path, key))
    return x


def parse_options(raw: Mapping[str, Any], names: Sequence[str], n_wheels: Mapping[str, int] | None = None) -> Options:
    """Validate the option tables (`uncertainty`, `disturbances`, `sensors`, `communication`,
    `faults`, `leader_failure`, `start_jitter`)."""
    out: dict[str, Any] = {}
    for key, parse in _PARSERS.items():  # in this order: the first bad table is the one reported
        if key in raw:
            out.update(parse(require_table(raw[key], key), key, names, n_wheels))
    return Options(**out)


Fields = dict[str, Any]  # keyword arguments of `Options`
Wheels = Mapping[str, int] | None


def _uncertainty(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["mass", "inertia", "friction", "motor_k", "motor_r", "resample", "robots", "fixed"], p)
    fixed = require_table(t.get("fixed", {}), join(p, "fixed"))
    check_keys(fixed, ["mass", "inertia", "friction", "motor_k", "motor_r"], join(p, "fixed"))
    return {"uncertainty": Uncertainty(
        **{k: _fraction(t, k, p) for k in ("mass", "inertia", "friction", "motor_k", "motor_r")},
        resample=get_str(t, "resample", p, "run", choices=("run", "step")),
        robots=_robots(t, p, names),
        fixed={k: _factor(fixed, k, join(p, "fixed")) for k in fixed},
    )}


def _disturbances(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["force", "wheels", "floor_patch"], p)
    out: Fields = {"floor_patches": tuple(_floor_patch(f, f"{p}.floor_patch[{i}]")
                                          for i, f in enumerate(t.get("floor_patch", [])))}
    if "wheels" in t:
        q = f"{p}.wheels"
        w = require_table(t["wheels"], q)
        check_keys(w, ["frictionloss", "damping", "robots"], q)
        out["wheel_loss"] = WheelLoss(get_float(w, "frictionloss", q, 0.0, non_negative=True),
                                      get_float(w, "damping", q, 0.0, non_negative=True), _robots(w, q, names))
    out["disturbances"] = tuple(_force(d, f"{p}.force[{i}]", names) for i, d in enumerate(t.get("force", [])))
    return out


def _floor_patch(f: Any, q: str) -> FloorPatch:
    f = require_table(f, q)
    check_keys(f, ["pos", "half_size", "friction"], q)
    hs = get_vector(f, "half_size", q, 2)
    if min(hs) <= 0:
        raise ScenarioError("expected two positive numbers", join(q, "half_size"))
    return FloorPatch(get_vector(f, "pos", q, 2), hs, get_float(f, "friction", q, positive=True))


def _force(d: Any, q: str, names: Sequence[str]) -> Disturbance:
    d = require_table(d, q)
    kind = get_str(d, "kind", q, choices=("sine", "constant", "impulse"))
    allowed = {"sine": ["accel", "freq_hz", *("phase", "phase_deg")],
               "constant": ["force", "torque", "t_start", "t_end"],
               "impulse": ["force", "torque", "t_start", "duration"]}[kind]
    check_keys(d, ["kind", "robots", *allowed], q)
    if kind == "sine":
        return Disturbance(kind, _robots(d, q, names), accel=get_vector(d, "accel", q, 3),
                           freq_hz=get_float(d, "freq_hz", q, positive=True), phase=get_angle(d, "phase", q, 0.0))
    start = get_float(d, "t_start", q, 0.0, non_negative=True)
    end = start + get_float(d, "duration", q, positive=True) if kind == "impulse" else get_float(
        d, "t_end", q, math.inf, positive=True)
    return Disturbance(kind, _robots(d, q, names), force=get_vector(d, "force", q, 2, (0.0, 0.0)),
                       torque=get_float(d, "torque", q, 0.0), t_start=start, t_end=end)


def _sensors(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["position_noise_m", "heading_noise_rad", "velocity_noise", "yaw_rate_noise",
                   "position_bias_m", "heading_bias_rad", "robots"], p)
    return {"sensors": SensorNoise(
        position=get_float(t, "position_noise_m", p, 0.0, non_negative=True),
        heading=get_float(t, "heading_noise_rad", p, 0.0, non_negative=True),
        velocity=get_float(t, "velocity_noise", p, 0.0, non_negative=True),
        yaw_rate=get_float(t, "yaw_rate_noise", p, 0.0, non_negative=True),
        position_bias=get_vector(t, "position_bias_m", p, 2, (0.0, 0.0)),
        heading_bias=get_float(t, "heading_bias_rad", p, 0.0),
        robots=_robots(t, p, names),
    )}


def _communication(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["rate_hz", "delay_s", "jitter_s", "packet_loss"], p)
    return {"communication": Communication(
        rate_hz=get_float(t, "rate_hz", p, math.inf, positive=True),
        delay=get_float(t, "delay_s", p, 0.0, non_negative=True),
        jitter=get_float(t, "jitter_s", p, 0.0, non_negative=True),
        loss=_fraction(t, "packet_loss", p),
    )}


def _faults(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["motor"], p)
    return {"faults": tuple(_motor_fault(f, f"{p}.motor[{i}]", names, n_wheels) for i, f in enumerate(t.get("motor", [])))}


def _motor_fault(f: Any, q: str, names: Sequence[str], n_wheels: Wheels) -> MotorFault:
    f = require_table(f, q)
    check_keys(f, ["robot", "wheel", "t_s", "kind", "torque_loss"], q)
    robot = get_str(f, "robot", q, choices=tuple(names))
    wheel = get_int(f, "wheel", q, minimum=0)
    if n_wheels is not None and wheel >= n_wheels[robot]:
        raise ScenarioError(f"robot {robot!r} has wheels 0..{n_wheels[robot] - 1}", join(q, "wheel"))
    kind = get_str(f, "kind", q, choices=("weak", "stuck"))
    frac = get_float(f, "torque_loss", q, 0.5, non_negative=True) if kind == "weak" else 1.0
    if frac > 1.0:
        raise ScenarioError("expected a fraction in [0, 1]", join(q, "torque_loss"))
    return MotorFault(robot, wheel, get_float(f, "t_s", q, non_negative=True), kind, frac)


def _leader_failure(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["t_s", "mode", "fallback", "timeout_s"], p)
    return {"leader_failure": LeaderFailure(
        t=get_float(t, "t_s", p, non_negative=True),
        mode=get_str(t, "mode", p, "silent", choices=("silent", "stop")),
        fallback=get_str(t, "fallback", p, "extrapolate", choices=("extrapolate", "hold")),
        timeout=get_float(t, "timeout_s", p, 0.1, positive=True),
    )}


def _start_jitter(t: Mapping[str, Any], p: str, names: Sequence[str], n_wheels: Wheels) -> Fields:
    check_keys(t, ["position_m", "heading_rad", "heading_deg", "distribution", "robots", "attempts"], p)
    return {"start_jitter": StartJitter(
        position=get_float(t, "position_m", p, 0.0, non_negative=True),
        heading=_spread_angle(t, p),
        distribution=get_str(t, "distribution", p, "uniform", choices=("uniform", "normal")),
        robots=_robots(t, p, names),
        attempts=get_int(t, "attempts", p, 100, minimum=1),
    )}


# One parser per table: (table, its path, robot names, driven wheels per robot) -> Options fields.
_PARSERS: dict[str, Callable[[Mapping[str, Any], str, Sequence[str], Wheels], Fields]] = {
    "uncertainty": _uncertainty,
    "disturbances": _disturbances,
    "sensors": _sensors,
    "communication": _communication,
    "faults": _faults,
    "leader_failure": _leader_failure,
    "start_jitter": _start_jitter,
}
