"""Print the C000-1/2 comparison table of docs/seed000.md §6 (24 runs of 40 s, about 3 min).

    python tools/seed000_comparison.py [DURATION_S]
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from formation_mj.metrics import command_metrics, rms, torque_metrics
from formation_mj.runner import RunResult, run
from formation_mj.scenario.options import WheelLoss

# The scenario helpers are the acceptance tests' own (tests/physics/test_seed000_mujoco.py), so the tables measure what they test.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests/physics"))
from test_seed000_mujoco import DELAY_S, SINE, scenario

# -- C000-1/2 comparison (docs/seed000.md §6) ----------------------------------------------------

def path_jerk_rms(t: np.ndarray, pose: np.ndarray, vel: np.ndarray, stride: int = 5) -> float:
    """RMS of the path jerk d^2 v / dt^2 of a robot's centre [m/s^3]: world velocity R(theta)(u, w),
    sampled every `stride` control steps, second differences."""
    th = pose[:, 2]
    v = np.stack([vel[:, 0] * np.cos(th) - vel[:, 1] * np.sin(th), vel[:, 0] * np.sin(th) + vel[:, 1] * np.cos(th)],
                 axis=1)[::stride]
    h = float(t[stride] - t[0])
    jerk = (v[2:] - 2.0 * v[1:-1] + v[:-2]) / h**2
    return rms(np.linalg.norm(jerk, axis=1))


# Note §2.5's friction condition on every wheel joint: frictionloss 0.2 N m, damping 0.05 N m s.
WHEEL_FRICTION = WheelLoss(frictionloss=0.2, damping=0.05)


def comparison_row(res: RunResult, i: int) -> dict[str, float]:
    """C000-1/2 metrics of follower i from `metrics_from_s` on: RMS and max error [mm], path jerk,
    total variation of the law's command channels and (MuJoCo) of the delivered wheel torques."""
    traj, sc = res.trajectory, res.scenario
    t = traj["t"]
    window = t >= sc.metrics_from - 1e-12
    err = traj["position_error"][window, i]
    row = {"rms_mm": 1e3 * rms(err), "max_mm": 1e3 * float(np.max(err)),
           "jerk": path_jerk_rms(t[window], traj["pose"][window, i], traj["vel"][window, i])}
    cmd = command_metrics(traj, i, sc.metrics_from)
    row.update({k.removesuffix("_per_s"): v for k, v in cmd.items() if k.endswith("_tv_per_s")})
    if sc.plant == "mujoco":
        row["torque_tv"] = torque_metrics(traj, i, sc.metrics_from)["torque_tv_per_s"]
    return row


# (label, follower law, gains replacing the file's); "rbf wide" widens the RBF node span and adds
# a boundary layer (docs/seed000.md §6).
LAWS = (("rbf_dsmc_omni", "rbf_dsmc_omni", {}), ("rbf wide", "rbf_dsmc_omni",
        {"centres": [-3.0, -1.5, 0.0, 1.5, 3.0], "width": 1.5, "boundary_layer": 0.05}),
        ("apf", "apf", {}), ("consensus", "consensus", {}))
CONDITIONS = (("nominal", "nominal", False, False), ("nominal", "delay", True, False),
              ("mujoco", "nominal", False, False), ("mujoco", "friction", False, True),
              ("mujoco", "delay", True, False), ("mujoco", "delay+friction", True, True))


def comparison(duration: float = 40.0) -> None:
    """Print the markdown table of docs/seed000.md §6 (both followers' mean per cell)."""
    print("| plant | condition | law | RMS err mm | max err mm | path jerk m/s^3 | command TV /s (ch0, ch1, ch2) "
          "| wheel torque TV N m/s |")
    print("|---|---|---|---|---|---|---|---|")
    for plant, cond, delay, friction in CONDITIONS:
        for label, law, gains in LAWS:
            sc = scenario(SINE, law, delay=DELAY_S if delay else 0.0)
            table = {**sc.controllers.get(law, {}), **gains}
            sc = replace(sc, controllers={**sc.controllers, law: table})
            if friction:
                sc = replace(sc, options=replace(sc.options, wheel_loss=WHEEL_FRICTION))
            res = run(sc, plant=plant, duration=duration)
            rows = [comparison_row(res, i) for i in (1, 2)]
            mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
            tv = ", ".join(f"{mean[k]:.3g}" for k in sorted(mean) if k.startswith("command"))
            torque = f"{mean['torque_tv']:.3g}" if "torque_tv" in mean else "-"
            status = "" if res.ok else f" ({res.status})"
            print(f"| {plant} | {cond} | {label}{status} | {mean['rms_mm']:.3g} | {mean['max_mm']:.3g} | "
                  f"{mean['jerk']:.3g} | {tv} | {torque} |", flush=True)


if __name__ == "__main__":
    comparison(float(sys.argv[1]) if len(sys.argv) > 1 else 40.0)
