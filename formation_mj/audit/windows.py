"""The time windows of claims: whether a run is long enough for a claim's window, and a run cut
short at an earlier end (for the flip analysis of every measure, `metric` ones included)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from formation_mj.audit.claims import Claim
from formation_mj.audit.measures import MEASURES
from formation_mj.metrics import robot_metrics


def window_start(claim: Claim, args: Mapping[str, Any]) -> float:
    """Where the claim's measure starts its window (0 for a measure without a start argument)."""
    name = MEASURES[claim.measure].window
    return float(args.get(name, 0.0)) if name else 0.0


def window_gap(claim: Claim, duration: float) -> str:
    """Why a run of `duration` seconds cannot hold the claim's window, or "" when it can."""
    start = window_start(claim, claim.args)
    if start >= duration:
        return f"its window starts at {start:g} s, after the {duration:g} s run ends"
    if claim.window.end_s is not None and duration < claim.window.end_s - 1e-9:
        return f"its window ends at {claim.window.end_s:g} s ({claim.window.basis}); the run lasts {duration:g} s"
    return ""


def truncated(trajectory: Mapping[str, np.ndarray], metrics: Mapping[str, Any], metrics_from: float,
              end: float, *, with_metrics: bool = True) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The run as if it had ended at `end`: every per-sample array cut there, and (`with_metrics`)
    the robots' metrics.json values recomputed on the shorter trajectory."""
    t = trajectory["t"]
    keep = int(np.searchsorted(t, end, side="right"))
    traj = {k: (v[:keep] if isinstance(v, np.ndarray) and v.ndim and len(v) == len(t) else v)
            for k, v in trajectory.items()}
    if not with_metrics:
        return traj, dict(metrics)
    names = [str(n) for n in trajectory["robot_names"]]
    robots = {name: {**metrics["robots"][name], **robot_metrics(traj, i, metrics["robots"][name]["role"], metrics_from)}
              for i, name in enumerate(names)}
    return traj, {**metrics, "robots": robots}
