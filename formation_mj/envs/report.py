"""The examples' comparison: a policy's formation metrics beside the shipped law's on the same
scenario (the run's own metrics, README "Metrics")."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from formation_mj.outcome import RunResult

COLUMNS = ("position_error_rms_m", "position_error_final_m", "settling_time_s")


def last_seconds_error(result: RunResult, robot: str, seconds: float = 5.0) -> float:
    """A follower's largest slot error [m] over the last `seconds` of the run."""
    traj = result.trajectory
    i = [str(n) for n in traj["robot_names"]].index(robot)
    t = traj["t"]
    late = t >= t[-1] - seconds + 1e-9
    return float(np.nanmax(traj["position_error"][late, i]))


def formation_table(results: Mapping[str, RunResult], followers: Sequence[str]) -> str:
    """One line per (run, follower): the metrics of `COLUMNS`, the largest slot error over the last
    5 s and whether anything touched, in millimetres and seconds."""
    head = f"{'policy':<28} {'robot':<6} {'rms [mm]':>9} {'final [mm]':>10} {'settle [s]':>10} {'max last 5 s [mm]':>18} contact"
    lines = [head, "-" * len(head)]
    for label, res in results.items():
        for f in followers:
            m = res.metrics["robots"][f]
            settle = m.get("settling_time_s")
            lines.append(f"{label:<28} {f:<6} {1e3 * m['position_error_rms_m']:>9.2f} {1e3 * m['position_error_final_m']:>10.2f} "
                         f"{'-' if settle is None else f'{settle:.2f}':>10} {1e3 * last_seconds_error(res, f):>18.2f} "
                         f"{'yes' if res.metrics['collision'] else 'no'}")
    return "\n".join(lines)
