"""The audit's measures: one number per run and robot, computed from the run's trajectory and metrics.

A measure that the run's plant cannot produce raises `NotApplicable` (the nominal plant has no
motors, so it has no motor saturation); the claim is then `not applicable` on that plant instead
of a vacuous verdict. Laws are compared only on quantities every law and both plants produce:
the body's own motion (`acceleration_tv_per_s`, `yaw_rate_tv_per_s`), errors, or commands of the
same kind and units. A measure whose window holds no sample raises `EmptyWindow` (never a NaN that
would read as a failed claim). No band or window here is fitted to the run being judged: each is
an argument that claims.toml derives from the paper or a stated physical quantity.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from formation_mj.metrics import decay_rate, lumped_disturbance, rms, total_variation_per_s

Traj = Mapping[str, np.ndarray]
Measure = Callable[..., float]

# metrics.json values that only the MuJoCo plant produces (the nominal plant has no motor model)
MUJOCO_ONLY = {"motor_saturation_fraction": "the nominal plant has no motors, so nothing saturates there"}


class NotApplicable(Exception):
    """The plant of this run cannot produce the measure."""


class EmptyWindow(Exception):
    """The measure's window holds no sample of this run (it starts after the run ends)."""


def in_window(t: np.ndarray, start: float) -> np.ndarray:
    """The samples at t >= start.

    Raises:
        EmptyWindow: none (the run ends before the window starts).
    """
    w = t >= start
    if not w.any():
        raise EmptyWindow(f"the window starts at {start:g} s, after the run ends at {float(t[-1]):g} s")
    return w


@dataclass(frozen=True)
class MeasureSpec:
    fn: Measure
    doc: str
    window: str | None = None  # the argument that starts the measure's time window, if any


MEASURES: dict[str, MeasureSpec] = {}


def measure(name: str, doc: str, window: str | None = None) -> Callable[[Measure], Measure]:
    def add(fn: Measure) -> Measure:
        MEASURES[name] = MeasureSpec(fn, doc, window)
        return fn

    return add


def robot_index(traj: Traj, robot: str) -> int:
    names = [str(n) for n in traj["robot_names"]]
    if robot not in names:
        raise KeyError(f"no robot {robot!r} in the run (robots: {', '.join(names)})")
    return names.index(robot)


def world_velocity(traj: Traj, i: int) -> np.ndarray:
    """(n, 2) planar velocity of robot i in the world frame, from its body-frame (u, w)."""
    th, u, w = traj["pose"][:, i, 2], traj["vel"][:, i, 0], traj["vel"][:, i, 1]
    return np.column_stack([u * np.cos(th) - w * np.sin(th), u * np.sin(th) + w * np.cos(th)])


def plant_cannot(measure_name: str, args: Mapping[str, object], plant: str) -> str:
    """Why `plant` cannot produce the measure at all (known before any run), or ""."""
    key = args.get("key")
    if measure_name == "metric" and isinstance(key, str) and key in MUJOCO_ONLY and plant != "mujoco":
        return MUJOCO_ONLY[key]
    return ""


@measure("metric", "a value of metrics.json's robots.<robot> (args: key)")
def _metric(traj, metrics, robot, key):
    if key in MUJOCO_ONLY and metrics.get("plant") != "mujoco":
        raise NotApplicable(MUJOCO_ONLY[key])
    value = metrics["robots"][robot][key] if robot else metrics["formation"][key]
    return float("nan") if value is None else float(value)


def first_sign_change(t: np.ndarray, s: np.ndarray) -> float:
    """The first time s reaches 0: it changes sign or is exactly 0 (inf if never). This needs no
    band: the sampled sgn law crosses its surface within one control period of reaching it."""
    hit = np.nonzero(np.sign(s) != np.sign(s[0]))[0]
    return float(t[hit[0]]) if hit.size else float("inf")


@measure("sliding_mode_ratio", "seed 001's two halves, for each listed surface: the time s first reaches 0 (changes "
         "sign) over the predicted |s(0)|/f, and the decay rate of its error e after that time over k (fitted "
         "until |e| falls to 10 %); of all the ratio farthest from 1, inf if a surface is never reached "
         "(args: signals, errors, gain f, rate k)")
def _sliding_mode_ratio(traj, metrics, robot, signals, errors, gain, rate):
    t, ratios = traj["t"], []
    for signal, error in zip(signals, errors, strict=True):
        s = traj[f"diag/{robot}/{signal}"]
        reached = first_sign_change(t, s)
        if not np.isfinite(reached):
            return float("inf")  # never reached in the run
        ratios += [reached / (abs(float(s[0])) / gain), decay_rate(t, traj[f"diag/{robot}/{error}"], start=reached) / rate]
    return max(ratios, key=lambda r: abs(r - 1.0) if np.isfinite(r) else np.inf)


@measure("first_time_below", "first time every listed signal is below a bound (args: signals, bound)")
def _first_below(traj, metrics, robot, signals, bound):
    s = np.max(np.abs(np.stack([traj[f"diag/{robot}/{name}"] for name in signals])), axis=0)
    hit = np.nonzero(s < bound)[0]
    return float(traj["t"][hit[0]]) if hit.size else float("inf")


@measure("command_tv_per_s", "total variation per second of the law's command channels, summed; for laws whose "
         "commands share kind and units (args: channels, start)", window="start")
def _command_tv(traj, metrics, robot, channels=(0, 1), start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    w = in_window(t, start)
    return float(sum(total_variation_per_s(t[w], traj["command"][w, i, c]) for c in channels))


@measure("acceleration_tv_per_s", "total variation per second of the body's planar acceleration (world frame, "
         "from the measured velocity), x and y summed [m/s^3] (args: start)", window="start")
def _acceleration_tv(traj, metrics, robot, start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    acc = np.diff(world_velocity(traj, i), axis=0) / np.diff(t)[:, None]
    w = in_window(t[1:], start)
    return float(sum(total_variation_per_s(t[1:][w], acc[w, c]) for c in (0, 1)))


@measure("yaw_rate_tv_per_s", "total variation per second of the body's measured yaw rate [rad/s^2] (args: start)",
         window="start")
def _yaw_rate_tv(traj, metrics, robot, start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    w = in_window(t, start)
    return total_variation_per_s(t[w], traj["vel"][w, i, 2])


@measure("decay_rate_over_gain", "fitted exponential decay rate of each listed error over a gain; the ratio farthest "
         "from 1 (args: gain, errors)")
def _decay_ratio(traj, metrics, robot, gain, errors=("distance_error",)):
    i = robot_index(traj, robot)
    ratios = [decay_rate(traj["t"], traj[e][:, i]) / gain for e in errors]
    return max(ratios, key=lambda r: abs(r - 1.0) if np.isfinite(r) else np.inf)


@measure("formation_error_moving", "max over the window of max(|l - l_d| / l_tol, |psi - psi_d| / psi_tol) while the "
         "leader's reference speed exceeds v_min: 1 = at a tolerance (args: l_tol, psi_tol, v_min, start)", window="start")
def _formation_error_moving(traj, metrics, robot, l_tol, psi_tol, v_min=0.02, start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    ref = traj["reference"][:, :2]
    speed = np.zeros(len(t))
    speed[1:] = np.linalg.norm(np.diff(ref, axis=0), axis=1) / np.diff(t)
    window = in_window(t, start) & (speed > v_min)
    if not window.any():
        raise EmptyWindow(f"the leader's reference never moves faster than {v_min:g} m/s after {start:g} s")
    e = np.maximum(np.abs(traj["distance_error"][window, i]) / l_tol, np.abs(traj["bearing_error"][window, i]) / psi_tol)
    return float(np.nanmax(e))


@measure("rms_position_error_after", "RMS of the position error after `start` (args: start)", window="start")
def _rms_after(traj, metrics, robot, start):
    i = robot_index(traj, robot)
    return rms(traj["position_error"][in_window(traj["t"], start), i])


@measure("ndob_estimate_error_max", "max |d_hat - d| after `start`, d the lumped disturbance T'' - G u averaged over "
         "`smooth_s` (args: start, smooth_s)", window="start")
def _ndob_error(traj, metrics, robot, start=0.0, smooth_s=0.02):
    # The second difference of the recorded l, psi carries sampling and contact noise far faster than
    # the observer; the claim is about the part of d the observer can follow, so d is averaged over
    # the observer's own fastest time constant (claims.toml states it), not over a span fitted to the run.
    i = robot_index(traj, robot)
    d = lumped_disturbance(traj, i, smooth_s=smooth_s)
    d_hat = np.column_stack([traj[f"diag/{robot}/dhat1"], traj[f"diag/{robot}/dhat2"]])
    w = in_window(traj["t"], start)
    return float(np.nanmax(np.abs(d_hat - d)[w]))
