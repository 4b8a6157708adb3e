"""A file robot's own wheel actuators, commanded in their own terms (`actuation = "model"`).

MuJoCo applies every actuator in one form: force = g ctrl + b0 + b1 q_a + b2 v_a (gain and bias
parameters, q_a = N q and v_a = N qdot the actuator's length and velocity, N its gear), clipped to
the force range, and the joint gets N times that. What the control means follows from the
compiled model's numbers (`classify`):
- torque: fixed gain, no bias (`<motor>`, or `<general>` without a bias): the control is a force;
  the drive layer's wheel torques become ctrl = tau / (N g). It carries every command kind the
  drive layer turns into wheel torques (velocity, acceleration, wrench, wheel torques).
- velocity servo: fixed gain and a bias on the velocity only, b2 < 0 (`<velocity>`, or a
  `<general>` with biasprm "0 0 -kv"): the control is the actuator velocity it holds, -g ctrl / b2.
  A velocity command (u, omega) becomes the rolling rates of its wheels, w_n = B^T (u, 0, omega),
  held by each servo: ctrl = -b2 N w_n / g. It carries velocity commands only: its force is
  kv times the rate error of each physics step, so a torque asked of it at a control instant
  is gone within the servo's time constant and cannot be held over the control period.
- refused, with the reason: a position servo (b1 != 0: a wheel-rate command integrated into its
  target angle winds up while the wheel is held, and the measured state has wheel rates, not
  angles, to bound that), activation
  dynamics (dyntype: the force lags the control), a gain that is not fixed, a bias offset.
`WheelActuators` (params.py) carries the numbers; `motor_equivalent` gives the DC-motor
constants that the limits and checks read (`RobotParams.motor`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from formation_mj.params import MotorParams, RobotParams, WheelActuators, short_of
from formation_mj.robots.drive import CommandRejected, Drive, DriveGains

SERVOS = ("torque", "velocity")
# command kinds each servo carries (the drive layer's; "wheel_torque" included)
CARRIED = {"torque": ("velocity", "acceleration", "wrench", "wheel_torque"), "velocity": ("velocity",)}
SERVO_WORDS = {"torque": "torque actuators", "velocity": "velocity servos"}
MARKER = "model_actuation"  # a numeric formation-mj adds to a robot with actuation = "model"


def classify(model: mujoco.MjModel, actuator: int) -> tuple[str, str]:
    """("torque" | "velocity", its numbers in words), or ("", why it cannot be commanded)."""
    gain, bias = model.actuator_gainprm[actuator], model.actuator_biasprm[actuator]
    if int(model.actuator_dyntype[actuator]) != int(mujoco.mjtDyn.mjDYN_NONE):
        dyn = _enum_word(model.actuator_dyntype[actuator], mujoco.mjtDyn)
        return "", f"it has activation dynamics (dyntype {dyn}): its force lags the control"
    if int(model.actuator_gaintype[actuator]) != int(mujoco.mjtGain.mjGAIN_FIXED) or not gain[0] > 0.0:
        return "", "its gain is not a fixed positive number"
    affine = int(model.actuator_biastype[actuator]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
    b0, b1, b2 = (float(x) for x in bias[:3]) if affine else (0.0, 0.0, 0.0)
    if int(model.actuator_biastype[actuator]) not in (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE)):
        return "", "its bias is not affine"
    gear = float(model.actuator_gear[actuator, 0])
    if gear == 0.0:
        return "", "its gear is 0: it moves no joint"
    if b1 != 0.0:
        return "", (f"it is a position servo (kp {-b1:g}): a wheel-rate command integrated into its target angle "
                    "winds up while the wheel is held (a stall, a contact), and the drive layer, which measures "
                    "wheel rates and not angles, cannot bound that")
    if b0 != 0.0:
        return "", f"its bias has an offset ({b0:g}): a constant force on the wheel"
    low, high = (float(x) for x in model.actuator_ctrlrange[actuator])
    if model.actuator_ctrllimited[actuator] and not low < 0.0 < high:
        return "", f"its control range [{low:g}, {high:g}] does not turn the wheel both ways"
    if b2 == 0.0:
        return "torque", f"torque actuators (gain {gain[0]:g}, gear {gear:g})"
    if b2 > 0.0:
        return "", f"its velocity bias {b2:g} is positive: it would push the wheel faster the faster it turns"
    return "velocity", f"velocity servos (kv {-b2:g}, gain {gain[0]:g}, gear {gear:g})"


def _enum_word(value: int, enum: type) -> str:
    return str(enum(int(value))).rsplit("_", 1)[-1].lower()


def read_wheel_actuators(model: mujoco.MjModel, actuators: Sequence[int]) -> WheelActuators:
    """The robot's wheel actuators' numbers (all of one servo kind, `classify`).

    Raises:
        ValueError: an actuator that cannot be commanded, or a mix of kinds.
    """
    kinds = {classify(model, a)[0] for a in actuators}
    if len(kinds) != 1 or "" in kinds:
        raise ValueError(f"wheel actuators of kinds {sorted(kinds)}: expected one of {', '.join(SERVOS)}")
    ids = np.asarray(actuators, int)
    limited = model.actuator_ctrllimited[ids].astype(bool)
    forced = model.actuator_forcelimited[ids].astype(bool)
    bias = np.where(model.actuator_biastype[ids] == int(mujoco.mjtBias.mjBIAS_AFFINE), model.actuator_biasprm[ids, 2], 0.0)
    return WheelActuators(
        servo=kinds.pop(),
        gain=model.actuator_gainprm[ids, 0].copy(),
        damping=bias,
        gear=model.actuator_gear[ids, 0].copy(),
        ctrl_low=np.where(limited, model.actuator_ctrlrange[ids, 0], -np.inf),
        ctrl_high=np.where(limited, model.actuator_ctrlrange[ids, 1], np.inf),
        force_limit=np.where(forced, np.abs(model.actuator_forcerange[ids]).min(axis=1), np.inf),
    )


def motor_equivalent(acts: WheelActuators, rotor_inertia: float) -> MotorParams:
    """DC-motor constants that give the actuators' limits (the first wheel's), for the checks and
    metrics that read `RobotParams.motor`: a velocity servo is the voltage form exactly (K = -b2/g,
    R = K/g, the control range as supply voltage, the force range as K i_max), so its no-load
    speed is the highest rate its control range holds; a torque actuator has no speed limit (an
    infinite supply) and the torque limit N min(g ctrl_max, force limit)."""
    g, b, n = float(acts.gain[0]), float(acts.damping[0]), float(acts.gear[0])
    ctrl_max = float(min(abs(acts.ctrl_low[0]), abs(acts.ctrl_high[0])))
    force = float(acts.force_limit[0])
    if acts.servo == "velocity":
        k = -b / g
        return MotorParams(k=k, resistance=k / g, gear=n, v_max=ctrl_max, i_max=force / k, rotor_inertia=rotor_inertia)
    return MotorParams(k=1.0, resistance=1.0, gear=n, v_max=math.inf, i_max=min(abs(g) * ctrl_max, force),
                       rotor_inertia=rotor_inertia)


def refusal(params: RobotParams, kind: str) -> str | None:
    """Why a robot's own actuators cannot carry commands of `kind`; None when they can (or it has none)."""
    acts = params.actuators
    if acts is None or not kind or kind in CARRIED[acts.servo]:
        return None
    return (f"actuation 'model' with {SERVO_WORDS[acts.servo]} carries {', '.join(CARRIED[acts.servo])} commands only, "
            f"not {kind}")


class ModelActuated(Drive):
    """The drive layer on a robot's own wheel actuators: mixed in before a drive class (`model_drive`).

    Torque actuators: the base drive's wheel torques, as controls ctrl = tau / (N g). Velocity servos:
    a velocity command's rolling wheel rates as the servos' set points. `motor_voltages` returns the
    controls in the actuators' own units (a force, an actuator velocity: the `voltage` record of such a
    robot is its actuators' control), from one inversion of the affine form for both kinds.
    """

    def __init__(self, params: RobotParams | Sequence[RobotParams],
                 gains: DriveGains | Sequence[DriveGains | None] | None = None, *, control_period: float):
        super().__init__(params, gains, control_period=control_period)
        given = [p.actuators for p in self.params]
        servos = {a.servo if a is not None else "" for a in given}
        if len(servos) != 1 or "" in servos:
            raise ValueError(f"a model-actuated drive takes robots with one kind of own actuators, got {sorted(servos)}")
        acts = [a for a in given if a is not None]
        self.servo = servos.pop()
        self._gain, self._damping, self._gear = (np.stack([getattr(a, f) for a in acts]) for f in ("gain", "damping", "gear"))
        self._ctrl = (np.stack([a.ctrl_low for a in acts]), np.stack([a.ctrl_high for a in acts]))
        self._force = np.stack([a.force_limit for a in acts])

    def wheel_torques(self, kind: str, values: np.ndarray, rows: np.ndarray, rates: np.ndarray,
                      steer: np.ndarray) -> np.ndarray:
        if self.servo == "torque":
            return super().wheel_torques(kind, values, rows, rates, steer)
        if kind != "velocity":
            raise CommandRejected(0, f"its own velocity servos (actuation 'model') take velocity commands only, not {kind!r}")
        width = values.shape[1]
        if width not in ((2, 3) if self.holonomic else (2,)):
            raise CommandRejected(0, f"expected {'2 or 3' if self.holonomic else 2} command values, got {width}")
        body = values if width == 3 else np.column_stack([values[:, 0], np.zeros(len(values)), values[:, 1]])
        set_point = (self.rolling @ body[:, :, None])[:, :, 0]  # wheel rates [rad/s]
        self.slipping[:] = False
        # the torque each servo applies now towards its set point: the request the controls below invert
        ctrl = -self._damping * self._gear * set_point / self._gain
        return self._gear * (self._gain * ctrl + self._damping * self._gear * rates)

    def motor_voltages(self, torques: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """(n, W) controls that make the actuators apply `torques` at `rates`, within their control range."""
        velocity = self._gear * rates
        ctrl = np.clip((torques / self._gear - self._damping * velocity) / self._gain, *self._ctrl)
        delivered = self._gear * np.clip(self._gain * ctrl + self._damping * velocity, -self._force, self._force)
        self.saturated = np.asarray(short_of(torques, delivered).any(axis=1))
        return ctrl


@functools.cache
def model_drive(base: type[Drive]) -> type[Drive]:
    """`base` commanding the robots' own actuators (one class per base: the loop banks drives by class)."""
    return type(f"ModelActuated{base.__name__}", (ModelActuated, base), {"__doc__": ModelActuated.__doc__})


def drive_class(base: type[Drive], params: RobotParams) -> type[Drive]:
    """The drive class of a robot of a type whose drive is `base`."""
    return base if params.actuators is None else model_drive(base)  # type: ignore[arg-type]  # a class hashes by identity


def actuation_line(params: RobotParams) -> str:
    """What `inspect` and `validate` print of a robot's own wheel actuators (its first wheel's numbers)."""
    acts = params.actuators
    assert acts is not None
    g, b, n = float(acts.gain[0]), float(acts.damping[0]), float(acts.gear[0])
    numbers = f"kv {-b:g}, gain {g:g}, gear {n:g}" if acts.servo == "velocity" else f"gain {g:g}, gear {n:g}"
    speed = params.motor.no_load_speed * params.wheel_radius
    top = f"{speed:.3g} m/s" if math.isfinite(speed) else "no limit"
    return (f"actuation model: {SERVO_WORDS[acts.servo]} ({numbers}), control range "
            f"[{acts.ctrl_low[0]:g}, {acts.ctrl_high[0]:g}], wheel torque limit {params.motor.torque_limit:g} N m, "
            f"top speed {top}; carries {', '.join(CARRIED[acts.servo])} commands")
