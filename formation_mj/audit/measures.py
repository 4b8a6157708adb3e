"""The audit's measures: one number per run and robot, computed from the run's trajectory and metrics.

A measure that the run's plant cannot produce raises `NotApplicable` (the nominal plant has no
motors, so it has no motor saturation); the claim is then `not applicable` on that plant instead
of a vacuous verdict. Laws are compared only on quantities every law and both plants produce:
the body's own motion (`acceleration_tv_per_s`, `yaw_rate_tv_per_s`), errors, or commands of the
same kind and units.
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


@measure("metric", "a value of metrics.json's robots.<robot> (args: key)")
def _metric(traj, metrics, robot, key):
    if key in MUJOCO_ONLY and metrics.get("plant") != "mujoco":
        raise NotApplicable(MUJOCO_ONLY[key])
    value = metrics["robots"][robot][key] if robot else metrics["formation"][key]
    return float("nan") if value is None else float(value)


@measure("reaching_time_ratio", "time for |s| to reach 1e-3 and stay, over |s(0)|/f; of the listed surfaces the "
         "ratio farthest from 1 (args: signals, gain)")
def _reaching_ratio(traj, metrics, robot, signals, gain):
    ratios = []
    t = traj["t"]
    for signal in signals:
        s = np.abs(traj[f"diag/{robot}/{signal}"])
        outside = np.nonzero(~(s < 1e-3))[0]
        if outside.size and outside[-1] == len(s) - 1:
            return float("nan")  # never reached and stayed
        ratios.append(0.0 if outside.size == 0 else float(t[outside[-1] + 1] / (s[0] / gain)))
    return max(ratios, key=lambda r: abs(r - 1.0))


@measure("first_time_below", "first time every listed signal is below a bound (args: signals, bound)")
def _first_below(traj, metrics, robot, signals, bound):
    s = np.max(np.abs(np.stack([traj[f"diag/{robot}/{name}"] for name in signals])), axis=0)
    hit = np.nonzero(s < bound)[0]
    return float(traj["t"][hit[0]]) if hit.size else float("inf")


@measure("command_tv_per_s", "total variation per second of the law's command channels, summed; for laws whose "
         "commands share kind and units (args: channels, start)", window="start")
def _command_tv(traj, metrics, robot, channels=(0, 1), start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    w = t >= start
    return float(sum(total_variation_per_s(t[w], traj["command"][w, i, c]) for c in channels))


@measure("acceleration_tv_per_s", "total variation per second of the body's planar acceleration (world frame, "
         "from the measured velocity), x and y summed [m/s^3] (args: start)", window="start")
def _acceleration_tv(traj, metrics, robot, start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    acc = np.diff(world_velocity(traj, i), axis=0) / np.diff(t)[:, None]
    w = t[1:] >= start
    return float(sum(total_variation_per_s(t[1:][w], acc[w, c]) for c in (0, 1)))


@measure("yaw_rate_tv_per_s", "total variation per second of the body's measured yaw rate [rad/s^2] (args: start)",
         window="start")
def _yaw_rate_tv(traj, metrics, robot, start=0.0):
    i, t = robot_index(traj, robot), traj["t"]
    w = t >= start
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
    window = (t >= start) & (speed > v_min)
    e = np.maximum(np.abs(traj["distance_error"][window, i]) / l_tol, np.abs(traj["bearing_error"][window, i]) / psi_tol)
    return float(np.nanmax(e)) if e.size else float("nan")


@measure("rms_position_error_after", "RMS of the position error after `start` (args: start)", window="start")
def _rms_after(traj, metrics, robot, start):
    i = robot_index(traj, robot)
    return rms(traj["position_error"][traj["t"] >= start, i])


@measure("ndob_estimate_error_max", "max |d_hat - d| after `start`, d the lumped disturbance T'' - G u (args: start)",
         window="start")
def _ndob_error(traj, metrics, robot, start=0.0):
    i = robot_index(traj, robot)
    d = lumped_disturbance(traj, i)
    d_hat = np.column_stack([traj[f"diag/{robot}/dhat1"], traj[f"diag/{robot}/dhat2"]])
    w = traj["t"] >= start
    return float(np.nanmax(np.abs(d_hat - d)[w]))
