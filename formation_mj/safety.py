"""Contacts and clearance of a run: which chassis touched what, when, how deep (README "Safety").

Bodies are the robots (their footprints in the body frame, `RobotParams.footprint`) followed by
the static geoms a chassis can touch (obstacles, then the arena's walls; footprints in the world
frame). Contact is recorded as events (control step k, body a, body b, penetration depth [m]),
one per touching pair and control instant:
- MuJoCo plant: MuJoCo's contact list between footprint geoms (`MujocoPlant.chassis_contacts`);
  depth = -dist of the pair's deepest contact.
- nominal plant: the footprints overlap (clearance < 0); depth = -clearance.
Clearance is the footprint distance (`formation_mj.footprint.signed_distance`) between a robot
and every other body, from the recorded poses, the same on both plants.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from formation_mj.footprint import Footprint, chassis_geoms, geom_outline, signed_distance, static_geoms
from formation_mj.params import RobotParams

CATEGORIES = ("robot_robot", "robot_obstacle", "robot_wall")
KIND_CATEGORY = {"robot": "robot_robot", "obstacle": "robot_obstacle", "wall": "robot_wall"}


@dataclass(frozen=True)
class Bodies:
    """What can touch: robots first (body-frame footprints), then static geoms (world frame)."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]  # robot / obstacle / wall
    footprints: tuple[Footprint, ...]
    geoms: tuple[tuple[int, ...], ...]  # per body, its geom ids in the compiled model

    @property
    def n_robots(self) -> int:
        return self.kinds.count("robot")

    def pairs(self) -> np.ndarray:
        """(P, 2) body pairs that can touch: robot-robot (i < j), then robot-static."""
        r, n = self.n_robots, len(self.names)
        rr = [(i, j) for i in range(r) for j in range(i + 1, r)]
        rs = [(i, s) for i in range(r) for s in range(r, n)]
        return np.array(rr + rs, int).reshape(-1, 2)


def bodies_of(model: mujoco.MjModel, params: Sequence[RobotParams], obstacle_names: Sequence[str] = ()) -> Bodies:
    """The bodies of a compiled scene; a static geom named like a scenario obstacle is an obstacle,
    any other (the arena's walls) a wall."""
    robot_geoms = [tuple(chassis_geoms(model, model.body(f"{p.name}/chassis").id)) for p in params]
    statics = static_geoms(model, [g for gs in robot_geoms for g in gs])
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    names = [p.name for p in params]
    kinds = ["robot"] * len(params)
    footprints: list[Footprint] = [p.footprint for p in params]  # type: ignore[misc]  # compiled params have them
    for g in statics:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        names.append(name)
        kinds.append("obstacle" if name in obstacle_names else "wall")
        footprints.append(geom_outline(model, data, g, lambda p: np.asarray(p, float)[:2]))
    return Bodies(tuple(names), tuple(kinds), tuple(footprints), tuple(robot_geoms) + tuple((g,) for g in statics))


def geom_owners(model: mujoco.MjModel, bodies: Bodies) -> np.ndarray:
    """(ngeom,) the body index each footprint geom belongs to, -1 for every other geom."""
    owner = np.full(model.ngeom, -1)
    for b, gs in enumerate(bodies.geoms):
        owner[list(gs)] = b
    return owner


def clearances(pose: np.ndarray, bodies: Bodies) -> np.ndarray:
    """(n, P) footprint clearance of every pair of `bodies.pairs()` over the (n, R, 3) poses [m]."""
    pose = np.asarray(pose, float)
    r = bodies.n_robots
    placed = [fp.placed(pose[:, i]) if i < r else fp.vertices[None] for i, fp in enumerate(bodies.footprints)]
    pairs = bodies.pairs()
    out = np.empty((pose.shape[0], len(pairs)))
    for c, (a, b) in enumerate(pairs):
        out[:, c] = signed_distance(placed[a], bodies.footprints[a].radius, placed[b], bodies.footprints[b].radius)
    return out


def annotate(arrays: dict[str, np.ndarray], bodies: Bodies, *, footprint_contacts: bool) -> None:
    """Add the clearance per sample (`min_clearance_m`) and the body table to a run's arrays; with
    `footprint_contacts` (the nominal plant) also the contacts: overlaps of footprints."""
    pairs = bodies.pairs()
    clear = clearances(arrays["pose"], bodies)
    nearest = np.where(np.isnan(clear), np.inf, clear).min(axis=1, initial=np.inf)  # NaN poses: no value
    arrays["min_clearance_m"] = np.where(np.isfinite(nearest), nearest, np.nan)
    arrays["contact_bodies"] = np.array(bodies.names)
    arrays["contact_kinds"] = np.array(bodies.kinds)
    if not footprint_contacts:
        return
    k, c = np.nonzero(clear < 0)
    arrays["contact_events"] = np.column_stack([k, pairs[c, 0], pairs[c, 1], -clear[k, c]]).astype(float).reshape(-1, 4)
    robot_pair = pairs[c, 1] < bodies.n_robots
    arrays["robot_contacts"] = np.bincount(k[robot_pair], minlength=len(arrays["t"]))
    arrays["obstacle_contacts"] = np.bincount(k[~robot_pair], minlength=len(arrays["t"]))


def _summary(t: np.ndarray, ev: np.ndarray) -> dict[str, Any]:
    steps = np.unique(ev[:, 0]).astype(int)
    return {"steps": int(steps.size),
            "first_t_s": float(t[steps[0]]) if steps.size else None,
            "last_t_s": float(t[steps[-1]]) if steps.size else None,
            "max_penetration_m": float(np.max(ev[:, 3])) if steps.size else None}


def contact_metrics(traj: Mapping[str, np.ndarray], expected_contact: str | None = None) -> dict[str, Any]:
    """metrics.json's `collision`, `contacts`, `min_clearance_m` and `expected_contact`.

    `contacts.<category>` has the steps (control instants with contact), the first and last time,
    the deepest penetration and the pairs (by name) with the same four figures. `collision` is
    true when any chassis touched anything but the floor, also when the scenario expects it.
    """
    t = np.asarray(traj["t"], float)
    names = [str(n) for n in traj.get("contact_bodies", ())]
    kinds = [str(k) for k in traj.get("contact_kinds", ())]
    ev = np.asarray(traj.get("contact_events", np.zeros((0, 4))), float).reshape(-1, 4)
    contacts: dict[str, Any] = {}
    for cat in CATEGORIES:
        mine = np.array([KIND_CATEGORY[kinds[int(b)]] == cat for b in ev[:, 2]], bool).reshape(-1)
        sub = ev[mine]
        pairs = []
        for a, b in dict.fromkeys((int(x), int(y)) for x, y in sub[:, 1:3]):
            pe = sub[(sub[:, 1] == a) & (sub[:, 2] == b)]
            pairs.append({"a": names[a], "b": names[b], **_summary(t, pe)})
        contacts[cat] = {**_summary(t, sub), "pairs": pairs}
    clear = np.asarray(traj.get("min_clearance_m", np.full(len(t), np.nan)), float)
    touched = any(c["steps"] for c in contacts.values())
    return {"collision": bool(touched), "contacts": contacts,
            "min_clearance_m": float(np.nanmin(clear)) if np.isfinite(clear).any() else None,
            "expected_contact": expected_contact}


def contact_line(metrics: Mapping[str, Any]) -> str | None:
    """One line naming the pairs and times of contact, for the printed summary; None without."""
    if not metrics.get("collision"):
        return None
    parts = []
    for cat in CATEGORIES:
        for p in metrics["contacts"][cat]["pairs"]:
            parts.append(f"{p['a']}-{p['b']} {p['first_t_s']:.2f}-{p['last_t_s']:.2f} s "
                         f"({p['steps']} steps, max {p['max_penetration_m'] * 1e3:.1f} mm)")
    expected = metrics.get("expected_contact")
    tail = f" [expected: {expected}]" if expected else ""
    return "COLLISION: " + "; ".join(parts) + tail


def collision_fails(metrics: Mapping[str, Any], fail_on_collision: bool) -> bool:
    """Exit 4 for this run (or results row)? Only when asked, for a completed run whose robots
    touched, and never for a contact the scenario declares expected (`[safety] expected_contact`:
    the contact is the scenario's point; the flag is still recorded)."""
    return bool(fail_on_collision and metrics.get("status") == "ok" and metrics.get("collision")
                and not metrics.get("expected_contact"))
