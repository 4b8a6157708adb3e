"""Metrics: pure functions of a trajectory (the arrays of `trajectory.npz`). Each is defined once.

Definitions (README "Metrics"):
- slot: p_leader + l_d e(theta_leader + psi_d), compared with the follower's look-ahead point
  P = p + d e(theta); `position_error` is |P - slot|.
- distance error: l - l_d; bearing error: wrap(psi - psi_d).
- RMS windows start at `metrics_from_s`.
- settling time: the last entry of the position error into max(2 % of its initial value, 5 mm);
  None when it is outside that band at the end.
- motor_saturation_fraction: share of control steps in which the motor could not deliver a torque
  request (voltage or current limit); input_saturation_fraction: share of steps in which a command
  limit cut the law's output.

Further metrics (`extra_metrics`, per robot; `formation_metrics`, scene-wide). T is the control
period; "steps" are control steps; the window is t >= `metrics_from_s`, as for the RMS metrics.
- control_effort_n2m2s: sum over the control steps of the whole run of |tau_delivered|^2 T, the
  squared norm of the robot's delivered wheel torques [N m] held over each step [N^2 m^2 s].
- command<c>_tv_per_s: total variation of channel c of the law's own output (after the command
  limits, as applied) in the window, sum |u_c[k+1] - u_c[k]|, divided by the window's length
  [channel unit / s]. Channels are those of the law's `Command.values` (0, 1 and, for holonomic
  commands, 2); a channel the law never fills has no entry.
- command<c>_sign_changes_per_s: in the window, the number of sign reversals of channel c divided
  by the window's length [1/s]; samples with |u_c| <= 1e-9 max |u_c| (numerical zeros) are skipped,
  so a channel resting at zero does not count.
- command<c>_saturation_fraction: share of the window's control steps in which a command limit cut
  the law's output and channel c sits at its limit (|u_c| >= b_c); b_c from the robot's `limits`
  and its command kind (velocity: v_max, omega_max; acceleration: a_max, beta_max; holonomic
  commands repeat the linear limit for the lateral channel). Only where derivable: limits were
  given, and the kind is recorded in `command_kind` or is the only one of the two whose bounds all
  recorded commands respect.
- torque_tv_per_s: total variation per second of the delivered wheel torques in the window, the
  mean over the robot's driven wheels [N m / s]; torque_sign_changes_per_s likewise [1/s].
- wheel<j>_saturation_fraction: share of the control steps of the whole run in which wheel j's
  motor is at a limit: |V_j| >= V_max (voltage) or |tau_delivered_j| >= N K I_max (current).
- min_interrobot_distance_m: over all samples and pairs of robots, the smallest gap between
  chassis footprints, |p_i - p_j| - r_i - r_j with r the `body_radius` (negative: overlap).
- robot_contacts / obstacle_contacts: number of control instants with at least one chassis-chassis
  contact / chassis-obstacle or chassis-wall contact (MuJoCo's contact list on the MuJoCo plant,
  overlapping footprints on the nominal plant: `formation_mj.safety`).
- min_obstacle_clearance_m: over all samples, robots and obstacles, the distance from p_i to the
  obstacle's footprint (a cylinder's circle, a box's own rectangle: `ObstacleSpec.gap`) less r_i;
  None without obstacles.
Torque and wheel metrics need the MuJoCo plant (the nominal plant records no torques): there they
are NaN (null in metrics.json, an empty cell in results.csv).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

SETTLING_FRACTION = 0.02
SETTLING_FLOOR_M = 0.005


def rms(x: np.ndarray) -> float:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def settling_time(t: np.ndarray, error: np.ndarray) -> float | None:
    """Last entry into the band max(2 % of error[0], 5 mm); None if outside it at the end."""
    e = np.abs(np.asarray(error, float))
    if e.size == 0 or not np.isfinite(e[-1]):
        return None
    band = max(SETTLING_FRACTION * e[0], SETTLING_FLOOR_M)
    outside = np.nonzero(~(e <= band))[0]
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == e.size - 1 else float(t[last + 1])


def robot_metrics(traj: Mapping[str, np.ndarray], i: int, role: str, metrics_from: float) -> dict[str, Any]:
    t = traj["t"]
    window = t >= metrics_from - 1e-12
    out: dict[str, Any] = {}
    if role == "follower":
        out["distance_error_rms_m"] = rms(traj["distance_error"][window, i])
        out["bearing_error_rms_rad"] = rms(traj["bearing_error"][window, i])
        pe = traj["position_error"][:, i]
        out["position_error_rms_m"] = rms(pe[window])
        out["position_error_final_m"] = float(pe[-1]) if pe.size else float("nan")
        out["settling_time_s"] = settling_time(t, pe)
    else:  # the distance from the reference this leader tracks (NaN for a leader on the caller's commands)
        te = np.hypot(*(traj["pose"][:, i, :2] - traj["robot_reference"][:, i, :2]).T)
        out["tracking_error_rms_m"] = rms(te[window])
        out["tracking_error_final_m"] = float(te[-1]) if te.size else float("nan")
    n = max(len(t) - 1, 1)  # the last sample has no applied step
    out["motor_saturation_fraction"] = float(np.sum(traj["motor_saturated"][:-1, i]) / n) if len(t) > 1 else 0.0
    out["input_saturation_fraction"] = float(np.sum(traj["input_saturated"][:-1, i]) / n) if len(t) > 1 else 0.0
    return out


def decay_rate(t: np.ndarray, error: np.ndarray, *, start: float = 0.0, until_fraction: float = 0.1) -> float:
    """Rate lambda of an exponential |e| ~ exp(-lambda t) fitted (least squares on log |e|) from
    `start` until |e| first falls below `until_fraction` of its value at `start`."""
    t = np.asarray(t, float)
    e = np.abs(np.asarray(error, float))
    first = int(np.searchsorted(t, start - 1e-12))
    below = np.nonzero(e[first:] < until_fraction * e[first])[0]
    last = first + (int(below[0]) if below.size else e.size - first)
    if last - first < 3:
        return float("nan")
    slope = np.polyfit(t[first:last], np.log(e[first:last]), 1)[0]
    return float(-slope)


def compute_metrics(traj: Mapping[str, np.ndarray], roles: list[str], names: list[str], controllers: list[str],
                    metrics_from: float) -> dict[str, Any]:
    """The `robots` section of metrics.json."""
    return {
        name: {"role": role, "controller": law, **robot_metrics(traj, i, role, metrics_from)}
        for i, (name, role, law) in enumerate(zip(names, roles, controllers, strict=True))
    }


_ZERO_FRACTION = 1e-9  # |u| below this share of max |u| counts as an exact zero for sign changes
_AT_LIMIT = 1.0 - 1e-9  # relative tolerance for "at the limit" (clipping sets the value exactly)


def _finite_samples(t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """The samples where u is finite; (None, u) when fewer than two span a positive time."""
    t, u = np.asarray(t, float), np.asarray(u, float)
    ok = np.isfinite(u)
    t, u = t[ok], u[ok]
    return (None, u) if u.size < 2 or t[-1] <= t[0] else (t, u)


def total_variation_per_s(t: np.ndarray, u: np.ndarray) -> float:
    """Sum |u[k+1] - u[k]| over finite samples, divided by the time they span; NaN if undefined."""
    ts, u = _finite_samples(t, u)
    if ts is None:
        return float("nan")
    return float(np.sum(np.abs(np.diff(u))) / (ts[-1] - ts[0]))


def sign_changes_per_s(t: np.ndarray, u: np.ndarray) -> float:
    """Sign reversals of u per second, skipping numerical zeros; NaN if undefined."""
    ts, u = _finite_samples(t, u)
    if ts is None:
        return float("nan")
    span = ts[-1] - ts[0]
    big = np.abs(u) > _ZERO_FRACTION * np.max(np.abs(u))
    s = np.sign(u[big])
    return float(np.count_nonzero(s[1:] != s[:-1]) / span)


def control_effort(t: np.ndarray, torque: np.ndarray) -> float:
    """Sum over control steps of |tau|^2 T for a (n, n_wheels) torque series; NaN without torques."""
    tau = np.asarray(torque, float)[:-1]  # the last sample has no applied step
    if len(t) < 2 or tau.size == 0 or not np.isfinite(tau).all():
        return float("nan")
    return float(np.sum(tau**2) * (t[1] - t[0]))


def _limit_of(limits: Any, key: str) -> float:
    value = limits.get(key, np.inf) if isinstance(limits, Mapping) else getattr(limits, key, np.inf)
    return float(value)


def channel_bounds(kind: str, n_channels: int, limits: Any) -> np.ndarray | None:
    """Per-channel command limits of a `velocity` or `acceleration` command; None for other kinds."""
    names = {"velocity": ("v_max", "omega_max"), "acceleration": ("a_max", "beta_max")}.get(kind)
    if names is None:
        return None
    linear, angular = (_limit_of(limits, n) for n in names)
    return np.array([linear, angular] if n_channels == 2 else [linear, linear, angular])


def _command_kind(traj: Mapping[str, np.ndarray], i: int, u: np.ndarray, limits: Any) -> str | None:
    recorded = str(traj["command_kind"][i]) if "command_kind" in traj else ""
    if recorded:
        return recorded
    fits = []
    for kind in ("velocity", "acceleration"):
        b = channel_bounds(kind, u.shape[1], limits)
        if b is not None and np.isfinite(b).any() and np.all(np.abs(u) <= b + 1e-12 * np.maximum(b, 1.0)):
            fits.append(kind)
    return fits[0] if len(fits) == 1 else None


def command_metrics(traj: Mapping[str, np.ndarray], i: int, metrics_from: float,
                    limits: Any = None) -> dict[str, float]:
    """Chattering (and, where derivable, saturation duty) of each channel of robot i's law output."""
    t = np.asarray(traj["t"], float)
    window = t >= metrics_from - 1e-12
    cmd = np.asarray(traj["command"][:, i, :], float)
    channels = [c for c in range(cmd.shape[1]) if np.isfinite(cmd[:, c]).any()]
    out: dict[str, float] = {}
    for c in channels:
        out[f"command{c}_tv_per_s"] = total_variation_per_s(t[window], cmd[window, c])
        out[f"command{c}_sign_changes_per_s"] = sign_changes_per_s(t[window], cmd[window, c])
    if limits is None or not channels:
        return out
    u = cmd[:, channels]
    u = u[np.isfinite(u).all(axis=1)]
    kind = _command_kind(traj, i, u, limits)
    bounds = channel_bounds(kind, len(channels), limits) if kind else None
    if bounds is None:
        return out
    steps = window.copy()
    steps[-1] = False  # the last sample's command is never applied
    cut = np.asarray(traj["input_saturated"][:, i], bool)[steps]
    n = max(int(np.sum(steps)), 1)
    for c, b in zip(channels, bounds, strict=True):
        at = cut & (np.abs(cmd[steps, c]) >= _AT_LIMIT * b)
        out[f"command{c}_saturation_fraction"] = float(np.sum(at) / n)
    return out


def torque_metrics(traj: Mapping[str, np.ndarray], i: int, metrics_from: float) -> dict[str, float]:
    """Effort, chattering and per-wheel saturation duty of robot i's delivered wheel torques."""
    t = np.asarray(traj["t"], float)
    tau_all = np.asarray(traj["torque_delivered"][:, i, :], float)
    wheels = [j for j in range(tau_all.shape[1]) if _wheel_exists(traj, i, j)]
    tau = tau_all[:, wheels]
    out: dict[str, float] = {"control_effort_n2m2s": control_effort(t, tau)}
    window = t >= metrics_from - 1e-12
    tvs = [total_variation_per_s(t[window], tau[window, j]) for j in range(tau.shape[1])]
    signs = [sign_changes_per_s(t[window], tau[window, j]) for j in range(tau.shape[1])]
    out["torque_tv_per_s"] = float(np.mean(tvs)) if tvs else float("nan")
    out["torque_sign_changes_per_s"] = float(np.mean(signs)) if signs else float("nan")
    volts = np.asarray(traj["voltage"][:-1, i, :], float)
    v_max = float(traj["voltage_limit"][i]) if "voltage_limit" in traj else np.inf
    t_max = float(traj["torque_limit"][i]) if "torque_limit" in traj else np.inf
    n = max(len(t) - 1, 1)
    for j in wheels:
        v, tq = volts[:, j], tau_all[:-1, j]
        if len(t) < 2 or not (np.isfinite(v).all() and np.isfinite(tq).all()):
            out[f"wheel{j}_saturation_fraction"] = float("nan")
            continue
        at = (np.abs(v) >= _AT_LIMIT * v_max) | (np.abs(tq) >= _AT_LIMIT * t_max)
        out[f"wheel{j}_saturation_fraction"] = float(np.sum(at) / n)
    return out


def _wheel_exists(traj: Mapping[str, np.ndarray], i: int, j: int) -> bool:
    # Columns beyond a robot's own wheels stay NaN; wheel rates are measured on both plants.
    return bool(np.isfinite(np.asarray(traj["wheel_rate"][:, i, j], float)).any())


def extra_metrics(traj: Mapping[str, np.ndarray], robot_names: Sequence[str], metrics_from: float, *,
                  limits: Sequence[Any] | None = None) -> dict[str, dict[str, float]]:
    """Effort, chattering and saturation-duty metrics per robot (module docstring).

    Args:
        traj: the trajectory arrays (`trajectory.npz`).
        robot_names: per robot, in trajectory order (these metrics mean the same for leaders and
            followers, so they take no roles).
        metrics_from: start of the window for the chattering metrics [s].
        limits: per robot, its command limits (a `Limits` or a mapping with a_max, beta_max,
            v_max, omega_max); without them the command saturation duty is not derived.

    Returns:
        robot name -> metric name -> value, to merge into metrics.json's `robots.<name>`.
    """
    out = {}
    for i, name in enumerate(robot_names):
        lim = limits[i] if limits is not None else None
        out[name] = {**torque_metrics(traj, i, metrics_from), **command_metrics(traj, i, metrics_from, lim)}
    return out


def formation_metrics(traj: Mapping[str, np.ndarray], obstacles: Sequence[Any] = ()) -> dict[str, Any]:
    """Scene-wide safety metrics (module docstring): footprint gaps, contact counts, clearance.

    Args:
        traj: the trajectory arrays; uses `pose` (n, R, 3), `body_radius` (R,), `robot_contacts`
            and `obstacle_contacts` (n,).
        obstacles: the Scenario's `.obstacles` (their `gap`: a box's own footprint, not its circle).
    """
    pos = np.asarray(traj["pose"], float)[:, :, :2]
    radius = np.asarray(traj["body_radius"], float)
    out: dict[str, Any] = {}
    n_robots = pos.shape[1]
    if n_robots >= 2:
        i, j = np.triu_indices(n_robots, k=1)
        gap = np.linalg.norm(pos[:, i] - pos[:, j], axis=-1) - radius[i] - radius[j]
        out["min_interrobot_distance_m"] = float(np.nanmin(gap)) if np.isfinite(gap).any() else float("nan")
    else:
        out["min_interrobot_distance_m"] = None
    for key in ("robot_contacts", "obstacle_contacts"):
        out[key] = int(np.count_nonzero(np.asarray(traj[key]) > 0)) if key in traj else 0
    if obstacles:
        gap = np.stack([o.gap(pos) for o in obstacles], axis=-1) - radius[None, :, None]
        out["min_obstacle_clearance_m"] = float(np.nanmin(gap)) if np.isfinite(gap).any() else float("nan")
    else:
        out["min_obstacle_clearance_m"] = None
    return out


def lumped_disturbance(traj: Mapping[str, np.ndarray], i: int, *, smooth_s: float = 0.02) -> np.ndarray:
    """Seed 002's lumped formation disturbance d = T'' - G u of follower i (eq. 7), from the run.

    T = (l, psi) is differentiated twice (central differences of the recorded samples), G is the
    l-psi input matrix at the recorded geometry (docs/models.md §1.2, d = the follower's look-ahead) and u the
    applied acceleration command; the result is averaged over `smooth_s` to remove the sampling
    ripple of the piecewise-constant input. Returns (n, 2), NaN at the ends.
    """
    t, dt = traj["t"], float(traj["t"][1] - traj["t"][0])
    l, psi = traj["l"][:, i], np.unwrap(traj["psi"][:, i])
    lead = str(traj["leaders"][i])
    j = [str(n) for n in traj["robot_names"]].index(lead)
    gamma = traj["pose"][:, j, 2] + psi - traj["pose"][:, i, 2]
    d = float(traj["lookahead"][i])
    u = traj["command"][:, i, :2]
    acc = np.full((len(t), 2), np.nan)
    acc[1:-1, 0] = (l[2:] - 2 * l[1:-1] + l[:-2]) / dt**2
    acc[1:-1, 1] = (psi[2:] - 2 * psi[1:-1] + psi[:-2]) / dt**2
    g_u = np.column_stack([np.cos(gamma) * u[:, 0] + d * np.sin(gamma) * u[:, 1],
                           (-np.sin(gamma) * u[:, 0] + d * np.cos(gamma) * u[:, 1]) / l])
    lumped = acc - g_u
    w = max(1, round(smooth_s / dt))
    kernel = np.ones(w) / w
    return np.column_stack([np.convolve(lumped[:, c], kernel, mode="same") for c in range(2)])
