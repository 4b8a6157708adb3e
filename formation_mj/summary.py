"""Human-readable summaries of metrics (the table `formation-mj run` prints)."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import IO, Any

from formation_mj.safety import contact_line


def _fmt(x: Any, scale: float = 1.0, digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and x != x):
        return "-"
    return f"{x * scale:.{digits}f}"


def print_summary(metrics: Mapping[str, Any], file: IO[str] = sys.stdout) -> None:
    """One line per robot: role, law, errors [mm / mrad], settling time, saturation shares; then,
    when chassis touched, a `COLLISION:` line naming the pairs and times."""
    print(f"{metrics['scenario']}: {metrics['status']}"
          + (f" ({metrics['reason']})" if metrics.get("reason") else "")
          + f"  plant={metrics.get('plant')}  sim {metrics['sim_time_s']:.2f} s"
          + (f"  x{metrics['real_time_factor']:.1f} real time" if metrics.get("real_time_factor") else ""), file=file)
    head = f"{'robot':10s} {'role':8s} {'controller':18s} {'rms err mm':>10s} {'final mm':>9s} {'bearing mrad':>12s}"
    head += f" {'settle s':>8s} {'motor sat':>9s} {'input sat':>9s}"
    print(head, file=file)
    for name, r in metrics["robots"].items():
        if r["role"] == "leader":
            err, final, bearing, settle = r.get("tracking_error_rms_m"), r.get("tracking_error_final_m"), None, None
        else:
            err, final = r.get("position_error_rms_m"), r.get("position_error_final_m")
            bearing, settle = r.get("bearing_error_rms_rad"), r.get("settling_time_s")
        print(f"{name:10s} {r['role']:8s} {r['controller']:18s} {_fmt(err, 1e3):>10s} {_fmt(final, 1e3):>9s} "
              f"{_fmt(bearing, 1e3):>12s} {_fmt(settle, 1, 2):>8s} {_fmt(r['motor_saturation_fraction'], 100):>8s}% "
              f"{_fmt(r['input_saturation_fraction'], 100):>8s}%", file=file)
    line = contact_line(metrics)
    if line:
        print(line, file=file)
