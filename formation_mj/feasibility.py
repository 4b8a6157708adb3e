"""Is a scenario physically possible? The nominal peak wheel speed against the motors' no-load speed.

The nominal run starts every robot exactly on its reference or formation slot (zero initial
error) and runs the scenario's own laws on the nominal plant; the peak wheel speed it needs is
what the scenario asks of the motors in steady formation. Shipped scenarios keep it at most
`HEADROOM` of the no-load speed, so no scenario silently asks for the impossible.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from formation_mj.scenario.schema import VIRTUAL_LEADER, Scenario

HEADROOM = 0.7


def on_slot_poses(sc: Scenario, lookahead: dict[str, float]) -> dict[str, tuple[float, float, float]]:
    """Start poses with zero error: each leader on its reference, followers on their slots."""
    ref = sc.leader_reference.sample(0.0) if sc.leader_reference is not None else None
    poses: dict[str, tuple[float, float, float]] = {}
    if ref is not None:
        poses[VIRTUAL_LEADER] = (float(ref.p[0]), float(ref.p[1]), float(ref.theta))
    pending = list(sc.robots)
    while pending:
        for r in list(pending):
            if r.follows is None:  # on its own reference, else on the scenario's, else where it is put
                own = sc.robot_references.get(r.name)
                if own is not None:
                    start = own.sample(0.0)
                    poses[r.name] = (float(start.p[0]), float(start.p[1]), float(start.theta))
                else:
                    poses[r.name] = poses.get(VIRTUAL_LEADER, r.pose)
            elif r.follows in poses:
                x, y, th = poses[r.follows]
                px, py = x + r.l_d * math.cos(th + r.psi_d), y + r.l_d * math.sin(th + r.psi_d)
                d = lookahead[r.name]
                poses[r.name] = (px - d * math.cos(th), py - d * math.sin(th), th)
            else:
                continue
            pending.remove(r)
    return {r.name: poses[r.name] for r in sc.robots}


def peak_wheel_speeds(sc: Scenario) -> dict[str, tuple[float, float]]:
    """Per robot: (nominal peak |wheel rate|, motor no-load speed) [rad/s]."""
    from formation_mj.runner import prepare, run

    params = {p.name: p for p in prepare(sc).params}
    poses = on_slot_poses(sc, {n: p.lookahead for n, p in params.items()})
    robots = tuple(replace(r, pose=poses[r.name]) for r in sc.robots)
    nominal = replace(sc, robots=robots, plant="nominal", obstacles=())
    traj = run(nominal).trajectory
    out = {}
    for i, r in enumerate(sc.robots):
        rates = traj["wheel_rate"][:, i]
        out[r.name] = (float(np.nanmax(np.abs(rates))), params[r.name].motor.no_load_speed)
    return out
