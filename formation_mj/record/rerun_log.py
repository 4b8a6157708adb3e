"""Rerun recordings (.rrd) of a finished run, written from its trajectory arrays (issue 8).

`write_recording` turns the `trajectory.npz` layout into one .rrd file: robots as meshes of their
compiled geoms moving on a `sim_time` timeline, paths, slots, leader-follower links, obstacles,
and every error, command, torque, voltage and diagnostic signal as a time series. Everything time
varying goes through columnar `send_columns` in blocks, never one `log` call per sample. The
entity paths are documented for users in docs/recordings.md; `view` opens a file.

rerun, trimesh and MuJoCo are imported when a recording is written, not with this module, so a
run without `--rerun` does not pay for them.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

# The trajectory keys plotted under plots/<name>/<signal>: per follower (n, R), per wheel (n, R, W), flags (n, R).
from formation_mj.trajectory import FOLLOWER_SIGNALS, SATURATION_SIGNALS, WHEEL_SIGNALS

# The safety filter's (n, R) arrays, plotted when the run was filtered: series and 0/1 flags.
FILTER_SERIES = ("filter_deviation", "filter_deviation_acc")
FILTER_FLAGS = ("filter_changed", "filter_fallback")

if TYPE_CHECKING:
    import mujoco
    import rerun as rr

    from formation_mj.scenario.schema import ObstacleSpec

TIMELINE = "sim_time"
# Rows per send_columns call: rerun's own chunk size, so the viewer need not re-split blocks.
BLOCK_ROWS = 4096
# A growing path re-sends its whole past at each keyframe; these two bounds cap the cost at
# about MAX_PATH_KEYFRAMES * MAX_PATH_VERTICES / 2 points per robot whatever the run length.
MAX_PATH_KEYFRAMES = 250
MAX_PATH_VERTICES = 600
# Lift of lines drawn on the floor, so they do not z-fight with it [m].
FLOOR_LIFT = 0.002
FLOOR_MARGIN = 0.5
LABEL_HEIGHT = 0.15  # a robot's name label above its frame origin [m]

# Names of the command components, by command kind and number of values used.
COMMAND_COMPONENTS: dict[tuple[str, int], tuple[str, ...]] = {
    ("velocity", 2): ("v", "omega"),
    ("velocity", 3): ("u", "w", "omega"),
    ("acceleration", 2): ("a", "beta"),
    ("acceleration", 3): ("a_u", "a_w", "beta"),
    ("wrench", 2): ("F_u", "M"),
    ("wrench", 3): ("F_u", "F_w", "M"),
    ("drive_steer", 2): ("tau", "steer_rate"),
}

REFERENCE_COLOR = (90, 90, 90, 160)
CONTACT_COLOR = (220, 40, 40, 255)
FOOTPRINT_ARC = 24  # points per full turn on the rounded corners of a footprint outline
LIMIT_COLOR = (220, 40, 40, 255)
LINK_COLOR = (90, 90, 90, 255)
OBSTACLE_COLOR = (150, 110, 80, 255)
FLOOR_COLOR = (215, 215, 210, 255)


def _part(name: str) -> str:
    import rerun as rr

    return rr.escape_entity_path_part(name)


def robot_entity(name: str) -> str:
    """Entity of a robot's moving frame; its static mesh is at `<entity>/body`."""
    return f"world/robots/{_part(name)}"


def plot_entity(name: str, *signal: str) -> str:
    """Entity of one of a robot's time series, `plots/<name>/<signal>[/<part>...]`."""
    return "/".join(("plots", _part(name), *(_part(s) for s in signal)))


# Arrays of the layout indexed by robot, not by sample.
_PER_ROBOT_KEYS = frozenset({"robot_names", "robot_types", "roles", "leaders", "command_kind", "voltage_limit",
                             "torque_limit"})


@dataclass(frozen=True)
class _Run:
    """The trajectory arrays a recording needs, checked and truncated to the samples of `t`."""

    t: np.ndarray
    names: list[str]
    roles: list[str]
    leaders: list[str]
    pos3: np.ndarray
    quat_xyzw: np.ndarray
    traj: Mapping[str, np.ndarray]

    @property
    def n(self) -> int:
        return len(self.t)

    def get(self, key: str) -> np.ndarray | None:
        """Array `key` cut to the run's n samples (per-sample arrays), None when absent."""
        if key not in self.traj:
            return None
        a = np.asarray(self.traj[key])
        if key in _PER_ROBOT_KEYS:
            return a
        if a.ndim == 0 or a.shape[0] < self.n:
            raise ValueError(f"trajectory array {key!r} has shape {a.shape}, fewer than the {self.n} samples of 't'")
        return a[: self.n]

    def color(self, i: int) -> tuple[int, int, int, int]:
        """Robot i's colour: the same in its mesh, path, slot, plots, the figures and the video."""
        from formation_mj.record.colours import robot_rgba8

        return robot_rgba8(i)


def _strings(a: Any, n: int, default: str) -> list[str]:
    return [default] * n if a is None else [str(s) for s in np.asarray(a).tolist()]


def _yaw_quat_xyzw(theta: np.ndarray) -> np.ndarray:
    half = 0.5 * theta
    return np.stack([np.zeros_like(half), np.zeros_like(half), np.sin(half), np.cos(half)], axis=-1)


def _load(traj: Mapping[str, np.ndarray]) -> _Run:
    t = np.asarray(traj["t"], dtype=float).reshape(-1)
    n = len(t)
    names = _strings(traj["robot_names"], 0, "")
    r = len(names)
    roles = _strings(traj.get("roles"), r, "follower")
    leaders = _strings(traj.get("leaders"), r, "")
    pose = np.asarray(traj["pose"], dtype=float)[:n] if "pose" in traj else None
    if "pos3" in traj:
        pos3 = np.asarray(traj["pos3"], dtype=float)[:n]
    elif pose is not None:
        pos3 = np.concatenate([pose[..., :2], np.zeros((n, r, 1))], axis=-1)
    else:
        raise KeyError("trajectory has neither 'pos3' nor 'pose'")
    if "quat" in traj:
        # MuJoCo stores w, x, y, z; rerun takes x, y, z, w.
        quat = np.asarray(traj["quat"], dtype=float)[:n][..., [1, 2, 3, 0]]
    elif pose is not None:
        quat = _yaw_quat_xyzw(pose[..., 2])
    else:
        raise KeyError("trajectory has neither 'quat' nor 'pose'")
    if pos3.shape != (n, r, 3) or quat.shape != (n, r, 4):
        raise ValueError(f"pos3 {pos3.shape} / quat {quat.shape} do not match n={n} samples of {r} robots")
    return _Run(t=t, names=names, roles=roles, leaders=leaders, pos3=pos3, quat_xyzw=quat, traj=traj)


def _blocks(n: int) -> Iterator[slice]:
    for start in range(0, n, BLOCK_ROWS):
        yield slice(start, min(start + BLOCK_ROWS, n))


def _static(rec: rr.RecordingStream, entity: str, archetype: Any) -> None:
    """Log timeless data; strict, so a malformed array raises instead of warning."""
    rec.log(entity, archetype, static=True, strict=True)


def _send(rec: rr.RecordingStream, entity: str, t: np.ndarray, columns: Callable[[slice], Any]) -> None:
    """send_columns in blocks of BLOCK_ROWS rows; `columns(rows)` builds a block's columns."""
    import rerun as rr

    for rows in _blocks(len(t)):
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t[rows])], columns=columns(rows),
                         strict=True)


def _send_scalars(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray) -> None:
    """A time series, (m,) or (m, k) for k series on one entity (one per wheel, say).

    Non-finite samples (a signal not defined yet, a diverged run) are left out.
    """
    import rerun as rr

    values = np.asarray(values, dtype=float)
    per_row = 1 if values.ndim == 1 else values.shape[1]
    values = values.reshape(len(values), per_row)
    keep = np.isfinite(values).all(axis=1)
    if per_row == 0 or not keep.any():
        return
    tk, vk = t[keep], values[keep]
    _send(rec, entity, tk, lambda rows: rr.Scalars.columns(scalars=vk[rows].reshape(-1)).partition(
        np.full(len(vk[rows]), per_row)))


def _send_points(rec: rr.RecordingStream, entity: str, t: np.ndarray, points: np.ndarray, **static: Any) -> None:
    """One point per sample (finite rows only), e.g. a follower's desired slot."""
    import rerun as rr

    keep = np.isfinite(points).all(axis=1)
    if not keep.any():
        return
    _static(rec, entity, rr.Points3D.from_fields(**static))
    tk, pk = t[keep], points[keep]
    _send(rec, entity, tk,
          lambda rows: rr.Points3D.columns(positions=pk[rows]).partition(np.ones(len(pk[rows]), dtype=int)))


def _decimated(n: int, limit: int) -> np.ndarray:
    """Indices 0, s, 2s, ... and always the last one, at most about `limit` of them."""
    stride = max(1, math.ceil(n / limit))
    idx = np.arange(0, n, stride)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def _strips(points: np.ndarray, lengths: np.ndarray) -> Any:
    """Arrow array of line strips: `points` (P, 3) cut into strips of `lengths` points.

    Built directly in Arrow because rerun converts a list of strips one strip at a time
    (about 75 us each); its type is taken from rerun's own conversion of a one-point strip.
    """
    import pyarrow as pa
    import rerun as rr

    strip_type = rr.components.LineStrip3DBatch([np.zeros((1, 3))]).as_arrow_array().type
    flat = pa.array(np.ascontiguousarray(points, dtype=np.float32).reshape(-1))
    inner = pa.FixedSizeListArray.from_arrays(flat, type=strip_type.value_type)
    offsets = pa.array(np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32))
    return pa.ListArray.from_arrays(offsets, inner, type=strip_type)


def _send_strips(rec: rr.RecordingStream, entity: str, t: np.ndarray, points: np.ndarray, lengths: np.ndarray,
                 per_row: np.ndarray) -> None:
    """Time-varying line strips: row k of `t` holds `per_row[k]` strips of the given lengths."""
    import rerun as rr

    strips = _strips(points, lengths)
    first = np.concatenate([[0], np.cumsum(per_row)])

    def columns(rows: slice) -> Any:
        lo, hi = int(first[rows.start]), int(first[rows.stop])
        return rr.LineStrips3D.columns(strips=strips.slice(lo, hi - lo)).partition(per_row[rows])

    _send(rec, entity, t, columns)


def _log_growing_path(rec: rr.RecordingStream, entity: str, t: np.ndarray, xyz: np.ndarray,
                      color: tuple[int, ...]) -> None:
    """A path that grows with time: at each keyframe, one strip of all positions so far."""
    import rerun as rr

    keep = np.isfinite(xyz).all(axis=1)
    t, xyz = t[keep], xyz[keep]
    if len(t) == 0:
        return
    _static(rec, entity, rr.LineStrips3D.from_fields(colors=[color], radii=[0.006]))
    vertices = _decimated(len(t), MAX_PATH_VERTICES)
    keyframes = _decimated(len(t), MAX_PATH_KEYFRAMES)
    # Each keyframe's strip: the decimated vertices before it, then the keyframe sample itself,
    # so the strip ends exactly where the robot is at that time.
    index = np.concatenate([np.append(vertices[vertices < k], k) for k in keyframes])
    lengths = np.searchsorted(vertices, keyframes) + 1
    _send_strips(rec, entity, t[keyframes], xyz[index], lengths, np.ones(len(keyframes), dtype=int))


def _mesh3d(mesh: Any) -> Any:
    import rerun as rr

    return rr.Mesh3D(vertex_positions=mesh.vertices.astype(np.float32), triangle_indices=mesh.faces.astype(np.uint32),
                     vertex_normals=mesh.vertex_normals.astype(np.float32),
                     vertex_colors=np.asarray(mesh.visual.vertex_colors, dtype=np.uint8))


def _log_wheel(rec: rr.RecordingStream, entity: str, t: np.ndarray, model: mujoco.MjModel, part: Any,
               angle: np.ndarray) -> None:
    """A driven wheel: its static mesh in its own frame under `<entity>/body`, and its pose in the
    chassis frame per sample from the recorded wheel angle."""
    import rerun as rr

    from formation_mj.record.meshes import robot_mesh
    from formation_mj.record.wheels import wheel_transforms

    if not part.geoms:
        return
    _static(rec, f"{entity}/body", _mesh3d(robot_mesh(model, part.body, geoms=part.geoms)))
    keep = np.isfinite(angle)
    if keep.any():
        pos, quat = wheel_transforms(part, angle[keep])
        _send(rec, entity, t[keep], lambda rows: rr.Transform3D.columns(translation=pos[rows], quaternion=quat[rows]))


def _log_robots(rec: rr.RecordingStream, run: _Run, model: mujoco.MjModel, robot_bodies: Mapping[str, int],
                floor_z: float, groups: Sequence[int]) -> None:
    """Each robot: static mesh (the chassis; driven wheels as parts of their own that turn with
    `wheel_angle` when the trajectory has it), time-varying pose, name label, growing path."""
    import rerun as rr

    from formation_mj.record.meshes import robot_geoms, robot_mesh
    from formation_mj.record.wheels import wheel_parts

    angles = run.get("wheel_angle")
    for i, name in enumerate(run.names):
        entity = robot_entity(name)
        if name in robot_bodies:
            root = int(robot_bodies[name])
            parts = wheel_parts(model, root, f"{name}/", tuple(groups)) if angles is not None else []
            turning = {g for part in parts for g in part.geoms}
            chassis = [g for g in robot_geoms(model, root, groups) if g not in turning] if parts else None
            _static(rec, f"{entity}/body", _mesh3d(robot_mesh(model, root, groups=groups, geoms=chassis)))
            for j, part in enumerate(parts):
                assert angles is not None  # parts is empty without wheel angles
                _log_wheel(rec, f"{entity}/wheels/{j}", run.t, model, part, angles[:, i, j])
        # the name floats above the robot and moves with it (a child of its moving frame)
        _static(rec, f"{entity}/label", rr.Points3D([[0.0, 0.0, LABEL_HEIGHT]], labels=[name], colors=[run.color(i)],
                                                    radii=[0.002], show_labels=True))
        pos, quat = run.pos3[:, i], run.quat_xyzw[:, i]
        keep = np.isfinite(pos).all(axis=1) & np.isfinite(quat).all(axis=1)
        tk, pk, qk = run.t[keep], pos[keep], quat[keep]
        _send(rec, entity, tk,
              partial(_transform_columns, translation=pk, quaternion_xyzw=qk))
        path = np.concatenate([pos[:, :2], np.full((run.n, 1), floor_z + FLOOR_LIFT)], axis=1)
        _log_growing_path(rec, f"world/paths/{_part(name)}", run.t, path, run.color(i))


def _transform_columns(rows: slice, translation: np.ndarray, quaternion_xyzw: np.ndarray) -> Any:
    import rerun as rr

    return rr.Transform3D.columns(translation=translation[rows], quaternion=quaternion_xyzw[rows])


def footprint_outline(model: mujoco.MjModel, chassis: int) -> np.ndarray | None:
    """(k, 2) closed outline, in the chassis body's frame, of the chassis's footprint (the convex
    hull of its collision geoms swept by their rounding radius, `formation_mj.footprint`): the
    outline the clearance and contact checks use. None when the chassis has no collision geom."""
    import mujoco

    from formation_mj.footprint import chassis_geoms, convex_hull, geom_outline, union

    geoms = chassis_geoms(model, chassis)
    if not geoms:
        return None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    pos, rot = data.xpos[chassis].copy(), data.xmat[chassis].reshape(3, 3).copy()
    fp = union([geom_outline(model, data, g, lambda p: (rot.T @ (np.asarray(p, float) - pos))[:2]) for g in geoms])
    if fp.radius > 0:
        a = np.linspace(0, 2 * np.pi, FOOTPRINT_ARC, endpoint=False)
        ring = fp.radius * np.column_stack([np.cos(a), np.sin(a)])
        outline = convex_hull((fp.vertices[:, None, :] + ring[None]).reshape(-1, 2))
    else:
        outline = fp.vertices
    return np.vstack([outline, outline[:1]])


def _log_footprints(rec: rr.RecordingStream, run: _Run, model: mujoco.MjModel, robot_bodies: Mapping[str, int],
                    floor_z: float) -> None:
    """Each robot's footprint outline, on the floor, as a child of its moving frame
    (`world/robots/<name>/footprint`), in its colour."""
    import mujoco
    import rerun as rr

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for i, name in enumerate(run.names):
        if name not in robot_bodies:
            continue
        outline = footprint_outline(model, int(robot_bodies[name]))
        if outline is None:
            continue
        z = floor_z + FLOOR_LIFT - float(data.xpos[int(robot_bodies[name]), 2])  # the chassis frame at qpos0
        strip = np.column_stack([outline, np.full(len(outline), z)])
        _static(rec, f"{robot_entity(name)}/footprint", rr.LineStrips3D([strip], colors=[run.color(i)], radii=[0.002]))


def contact_rows(run: _Run) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The trajectory's contact events as (body names, sample index per event, (m, 3) body a,
    body b, depth [m]); none when the trajectory has no events."""
    bodies = [str(b) for b in np.asarray(run.traj.get("contact_bodies", ())).tolist()]
    if "contact_events" not in run.traj:  # m rows, one per event: not a per-sample array
        return bodies, np.zeros(0, int), np.zeros((0, 3))
    ev = np.asarray(run.traj["contact_events"], float).reshape(-1, 4)
    ev = ev[(ev[:, 0] >= 0) & (ev[:, 0] < run.n)]
    return bodies, ev[:, 0].astype(int), ev[:, 1:]


def _log_contacts(rec: rr.RecordingStream, run: _Run, floor_z: float) -> None:
    """Contacts (`contact_events`): at each sample with contact, a point per touching pair
    (between two robots, or at the robot touching an obstacle or wall) labelled with the pair
    and its depth, under `world/contacts`; and each pair's penetration depth [m] over time,
    `plots/contacts/<a>-<b>/depth` (only at samples in contact). The points are cleared at the
    first sample after a contact."""
    import rerun as rr

    bodies, k, rows = contact_rows(run)
    if not len(k):
        return
    names = {n: i for i, n in enumerate(run.names)}

    def where(a: int, b: int, at: int) -> np.ndarray:
        ends = [run.pos3[at, names[bodies[x]], :2] for x in (a, b) if x < len(bodies) and bodies[x] in names]
        xy = np.mean(ends, axis=0) if ends else np.full(2, np.nan)
        return np.array([xy[0], xy[1], floor_z + 2 * FLOOR_LIFT])

    order = np.argsort(k, kind="stable")
    k, rows = k[order], rows[order]
    pair = [f"{bodies[int(a)] if int(a) < len(bodies) else a}-{bodies[int(b)] if int(b) < len(bodies) else b}"
            for a, b, _ in rows]
    points = np.array([where(int(a), int(b), int(s)) for (a, b, _), s in zip(rows, k, strict=True)])
    labels = [f"{p} {1e3 * d:.1f} mm" for p, (_, _, d) in zip(pair, rows, strict=True)]
    steps = np.unique(k)
    after = np.setdiff1d(np.minimum(steps + 1, run.n - 1), steps)  # the sample ending a stretch of contact
    times = np.concatenate([steps, after])
    per_row = np.concatenate([np.bincount(k, minlength=run.n)[steps], np.zeros(len(after), int)])
    index = np.argsort(times, kind="stable")
    times, per_row = times[index], per_row[index]
    _static(rec, "world/contacts", rr.Points3D.from_fields(colors=[CONTACT_COLOR], radii=[0.012], show_labels=True))
    first = np.concatenate([[0], np.cumsum(per_row)])  # events are sorted by sample, as the rows are
    _send(rec, "world/contacts", run.t[times], lambda r: rr.Points3D.columns(
        positions=points[first[r.start]:first[r.stop]],
        labels=labels[first[r.start]:first[r.stop]]).partition(per_row[r]))
    for name in dict.fromkeys(pair):
        sel = np.array([p == name for p in pair])
        _send_scalars(rec, "/".join(("plots", "contacts", _part(name), "depth")), run.t[k[sel]], rows[sel, 2])


def _log_formation(rec: rr.RecordingStream, run: _Run, floor_z: float) -> None:
    """Reference path, desired slots and the leader-follower links."""
    import rerun as rr

    reference = run.get("reference")
    if reference is not None:
        ref = np.asarray(reference, dtype=float)[:, :2]
        ref = ref[np.isfinite(ref).all(axis=1)]
        if len(ref):
            ref = ref[_decimated(len(ref), 5 * MAX_PATH_VERTICES)]
            strip = np.concatenate([ref, np.full((len(ref), 1), floor_z + FLOOR_LIFT)], axis=1)
            _static(rec, "world/reference", rr.LineStrips3D([strip], colors=[REFERENCE_COLOR], radii=[0.004]))
    slot = run.get("slot")
    if slot is not None:
        for i, name in enumerate(run.names):
            xy = np.asarray(slot[:, i], dtype=float)
            pts = np.concatenate([xy, run.pos3[:, i, 2:3]], axis=1)
            _send_points(rec, f"world/slots/{_part(name)}", run.t, pts, colors=[run.color(i)], radii=[0.015])
    pairs = [(run.names.index(lead), j) for j, lead in enumerate(run.leaders) if lead in run.names]
    if not pairs or run.n == 0:
        return
    ends = np.stack([np.stack([run.pos3[:, a], run.pos3[:, b]], axis=1) for a, b in pairs], axis=1)  # (n, L, 2, 3)
    finite = np.isfinite(ends).all(axis=(2, 3))
    rows = finite.any(axis=1)
    per_row = finite.sum(axis=1)[rows]
    _static(rec, "world/links", rr.LineStrips3D.from_fields(colors=[LINK_COLOR], radii=[0.003]))
    points = ends[finite].reshape(-1, 3)
    _send_strips(rec, "world/links", run.t[rows], points, np.full(len(points) // 2, 2), per_row)


def _used_columns(a: np.ndarray) -> int:
    """Number of leading columns of a NaN-padded (n, k) array that hold any value."""
    finite = np.isfinite(a).any(axis=0)
    return int(np.flatnonzero(finite)[-1] + 1) if finite.any() else 0


def _log_limit(rec: rr.RecordingStream, entity: str, t: np.ndarray, limit: float) -> None:
    """A constant +-limit over the run's time span: two series, two samples each suffice."""
    import rerun as rr

    if not np.isfinite(limit) or len(t) == 0:
        return
    _static(rec, entity, rr.SeriesLines(colors=[LIMIT_COLOR, LIMIT_COLOR], names=["upper limit", "lower limit"]))
    _send_scalars(rec, entity, np.array([t[0], t[-1]]), np.array([[limit, -limit], [limit, -limit]]))


def _log_flag(rec: rr.RecordingStream, entity: str, t: np.ndarray, flag: np.ndarray) -> None:
    """A boolean as a 0/1 step series, sampled only where it changes (and at both ends)."""
    import rerun as rr

    if len(t) == 0:
        return
    flag = np.asarray(flag, dtype=bool)
    change = np.flatnonzero(np.diff(flag.astype(np.int8))) + 1
    idx = np.unique(np.concatenate([[0], change, [len(t) - 1]]))
    _static(rec, entity, rr.SeriesLines(interpolation_mode=rr.components.InterpolationMode.StepAfter))
    _send_scalars(rec, entity, t[idx], flag[idx].astype(float))


def _robot_series(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray,
                  color: tuple[int, ...]) -> None:
    """A robot's single time series, drawn in the robot's colour."""
    import rerun as rr

    if np.isfinite(np.asarray(values, dtype=float)).any():
        _static(rec, entity, rr.SeriesLines(colors=[color]))
    _send_scalars(rec, entity, t, values)


def _log_filter(rec: rr.RecordingStream, run: _Run) -> None:
    """The safety filter's per-step arrays of each robot (docs/safety-filter.md §6): the deviations
    as series, whether it changed the command and whether it braked as 0/1 steps."""
    for i, name in enumerate(run.names):
        for key in FILTER_SERIES:
            a = run.get(key)
            if a is not None:
                _robot_series(rec, plot_entity(name, key), run.t, a[:, i], run.color(i))
        for key in FILTER_FLAGS:
            a = run.get(key)
            if a is not None:
                _log_flag(rec, plot_entity(name, key), run.t, a[:, i])


def filtered(traj: Mapping[str, np.ndarray], metrics: Mapping | None) -> bool:
    """Whether the run was filtered: its metrics say so (a `safety_filter` summary), or, for a
    trajectory without its metrics, the filter changed a command or braked."""
    if metrics is not None and metrics.get("safety_filter") is not None:
        return True
    return any(key in traj and np.asarray(traj[key]).any() for key in FILTER_FLAGS)


def _log_plots(rec: rr.RecordingStream, run: _Run, filter_on: bool = False) -> None:
    import rerun as rr

    if filter_on:
        _log_filter(rec, run)

    t = run.t
    kinds = _strings(run.get("command_kind"), len(run.names), "")
    command = run.get("command")
    for i, name in enumerate(run.names):
        for key in FOLLOWER_SIGNALS:
            a = run.get(key)
            if a is not None:
                _robot_series(rec, plot_entity(name, key), t, a[:, i], run.color(i))
        if command is not None:
            c = np.asarray(command[:, i], dtype=float)
            used = _used_columns(c)
            default = tuple(f"tau{j}" if kinds[i] == "wheel_torque" else f"c{j}" for j in range(used))
            for j, label in enumerate(COMMAND_COMPONENTS.get((kinds[i], used), default)):
                _robot_series(rec, plot_entity(name, "command", label), t, c[:, j], run.color(i))
        for key in WHEEL_SIGNALS:
            a = run.get(key)
            if a is not None:
                w = np.asarray(a[:, i], dtype=float)
                wheels = _used_columns(w)
                if wheels:
                    entity = plot_entity(name, key)
                    _static(rec, entity, rr.SeriesLines(names=[f"{key} w{j}" for j in range(wheels)]))
                    _send_scalars(rec, entity, t, w[:, :wheels])
        for key in ("torque_limit", "voltage_limit"):
            lim = run.get(key)
            if lim is not None:
                _log_limit(rec, plot_entity(name, key), t, float(np.asarray(lim, dtype=float)[i]))
        for key in SATURATION_SIGNALS:
            a = run.get(key)
            if a is not None:
                _log_flag(rec, plot_entity(name, key), t, a[:, i])
    tracking = run.get("tracking_error")
    if tracking is not None:
        for i in (i for i, role in enumerate(run.roles) if role == "leader"):
            _robot_series(rec, plot_entity(run.names[i], "tracking_error"), t, tracking, run.color(i))
    for key in run.traj:
        owner = _diag_owner(key, run.names)
        if owner is not None:
            values = run.get(key)
            assert values is not None  # key is one of run.traj's
            signal = key[len(f"diag/{owner}/"):]
            _robot_series(rec, plot_entity(owner, "diag", *signal.split("/")), t, values,
                          run.color(run.names.index(owner)))


def _diag_owner(key: str, names: Sequence[str]) -> str | None:
    """Robot a `diag/<robot>/<signal>` key belongs to (the longest matching name)."""
    if not key.startswith("diag/"):
        return None
    owners = [r for r in names if key.startswith(f"diag/{r}/") and len(key) > len(f"diag/{r}/")]
    return max(owners, key=len) if owners else None


def _floor_z(model: mujoco.MjModel) -> float:
    import mujoco

    planes = np.flatnonzero(np.asarray(model.geom_type) == mujoco.mjtGeom.mjGEOM_PLANE)
    return float(model.geom_pos[planes[0], 2]) if len(planes) else 0.0


def _scene_bounds(run: _Run, obstacles: Sequence[ObstacleSpec]) -> tuple[np.ndarray, np.ndarray]:
    xy = [run.pos3[..., :2].reshape(-1, 2)]
    reference = run.get("reference")
    if reference is not None:
        xy.append(np.asarray(reference, dtype=float)[:, :2])
    for ob in obstacles:
        reach = ob.footprint_radius
        xy.append(np.asarray(ob.pos, dtype=float)[:2] + np.array([[-reach, -reach], [reach, reach]]))
    pts = np.vstack(xy)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        pts = np.zeros((1, 2))
    return pts.min(axis=0) - FLOOR_MARGIN, pts.max(axis=0) + FLOOR_MARGIN


def _log_static_scene(rec: rr.RecordingStream, obstacles: Sequence[ObstacleSpec], bounds: tuple[np.ndarray, np.ndarray],
                      z: float) -> None:
    """World axes (z up), floor and obstacles."""
    import rerun as rr

    _static(rec, "world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    (x0, y0), (x1, y1) = bounds
    quad = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float32)
    floor = rr.Mesh3D(vertex_positions=quad, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                      vertex_normals=np.tile([0.0, 0.0, 1.0], (4, 1)), albedo_factor=FLOOR_COLOR)
    _static(rec, "world/floor", floor)
    for k, ob in enumerate(obstacles):
        x, y = float(ob.pos[0]), float(ob.pos[1])
        height, label = float(ob.height), [ob.name]
        if ob.shape == "box":
            hx, hy, hz = (float(h) for h in ob.half_size)
            archetype: rr.Boxes3D | rr.Cylinders3D = rr.Boxes3D(half_sizes=[[hx, hy, hz]], centers=[[x, y, z + hz]],
                                   quaternions=[_yaw_quat_xyzw(np.array(float(ob.yaw)))], colors=[OBSTACLE_COLOR],
                                   fill_mode="solid", labels=label)
        else:
            archetype = rr.Cylinders3D(lengths=[height], radii=[float(ob.radius)],
                                       centers=[[x, y, z + 0.5 * height]], colors=[OBSTACLE_COLOR],
                                       fill_mode="solid", labels=label)
        _static(rec, f"world/obstacles/{k}", archetype)


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _log_meta(rec: rr.RecordingStream, scenario_text: str, metrics: Mapping | None) -> None:
    import rerun as rr

    from formation_mj.record.files import clean

    _static(rec, "meta/scenario", rr.TextDocument(scenario_text, media_type=rr.MediaType.TEXT))
    # cleaned as metrics.json is (NaN -> null), so a recording rebuilt from the run folder says the same
    text = json.dumps(clean(dict(metrics or {})), indent=2, sort_keys=True, default=_jsonable)
    _static(rec, "meta/metrics", rr.TextDocument(text, media_type=rr.MediaType.TEXT))


def blueprint(robot_names: Sequence[str], roles: Sequence[str], bounds: tuple[np.ndarray, np.ndarray], *,
              filtered: bool = False) -> Any:
    """Default layout: a top-down view of `world` beside the error, torque and voltage plots (and,
    for a filtered run, the safety filter's deviation and flags)."""
    import rerun.blueprint as rrb

    followers = [r for r, role in zip(robot_names, roles, strict=True) if role != "leader"]
    leaders = [r for r, role in zip(robot_names, roles, strict=True) if role == "leader"]
    (x0, y0), (x1, y1) = bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    # High enough that the floor fills the default field of view; a few degrees off vertical
    # (south of the centre) so an orbit about +z stays well defined and +y points up the screen.
    height = max(x1 - x0, y1 - y0, 1.0)
    top_down = rrb.archetypes.EyeControls3D(position=(cx, cy - 0.05 * height, height), look_target=(cx, cy, 0.0),
                                            eye_up=(0.0, 0.0, 1.0))

    def series(name: str, paths: list[str]) -> Any:
        return rrb.TimeSeriesView(name=name, origin="/plots", contents=[f"+ /{p}" for p in paths])

    def per_robot(unit: str, *signals: str) -> Any:
        return rrb.Tabs(*[rrb.TimeSeriesView(name=f"{r} {unit}", origin=f"/{plot_entity(r)}",
                                             contents=[f"+ $origin/{s}/**" for s in signals])
                          for r in robot_names])

    plots = rrb.Vertical(
        series("distance error [m]", [plot_entity(r, "distance_error") for r in followers]
               + [plot_entity(r, "tracking_error") for r in leaders]),
        series("bearing error [rad]", [plot_entity(r, "bearing_error") for r in followers]),
        per_robot("torque [N m]", "torque_request", "torque_delivered", "torque_limit"),
        per_robot("voltage [V]", "voltage", "voltage_limit"),
        *([per_robot("safety filter [(m/s^2)^2, 0/1]", "filter_deviation_acc", *FILTER_FLAGS)] if filtered else []),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(name="formation", origin="/world", eye_controls=top_down), plots,
                       column_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )


def write_recording(path: str | Path, traj: Mapping[str, np.ndarray], *, model: mujoco.MjModel,
                    robot_bodies: Mapping[str, int], obstacles: Sequence[ObstacleSpec] = (), scenario_text: str = "",
                    metrics: Mapping | None = None, application_id: str = "formation_mj",
                    recording_name: str = "", mesh_groups: Sequence[int] = (0, 1, 2)) -> Path:
    """Write a run's trajectory as a rerun recording, atomically.

    Args:
        path: the .rrd file to write; its folder is created if missing.
        traj: the `trajectory.npz` arrays (t (n,), pos3 (n, R, 3), quat (n, R, 4) w-x-y-z, ...);
            a failed run's truncated arrays are fine.
        model: the compiled model the run simulated (robot meshes and floor height come from it).
        robot_bodies: robot name -> root body id in `model`; a robot missing here has no mesh.
        obstacles: the scenario's obstacles (`Scenario.obstacles`).
        scenario_text: the effective scenario (what ran, as TOML), shown under `meta/scenario`.
        metrics: the run's metrics, shown as JSON under `meta/metrics`.
        application_id: rerun application id (recordings of one comparison share it).
        recording_name: names scenario and controller; it is also the recording id, so writing
            the same run twice gives the same id (the file stem when empty).
        mesh_groups: geom groups drawn in the robot meshes; the default is what MuJoCo's viewer
            shows (the assets' visual geoms), `(3,)` draws their collision geoms.

    Returns:
        The path written. When writing fails, `path` is left as it was (absent, or the previous
        file) and no temporary file remains.
    """
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    run = _load(traj)
    bounds = _scene_bounds(run, obstacles)
    floor_z = _floor_z(model)
    name = recording_name or path.stem
    on = filtered(traj, metrics)
    # Same folder, so os.replace is a rename; a unique name, so parallel writers never share it.
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.partial")
    rec = None
    try:
        # no automatic properties: they carry the wall-clock start time; only simulated time here
        rec = rr.RecordingStream(application_id, recording_id=name, send_properties=False)
        rec.set_log_time_enabled(False)
        rec.save(tmp, default_blueprint=blueprint(run.names, run.roles, bounds, filtered=on))
        rec.send_recording_name(name)
        _log_static_scene(rec, obstacles, bounds, floor_z)
        _log_robots(rec, run, model, robot_bodies, floor_z, mesh_groups)
        _log_footprints(rec, run, model, robot_bodies, floor_z)
        _log_contacts(rec, run, floor_z)
        _log_formation(rec, run, floor_z)
        _log_plots(rec, run, on)
        _log_meta(rec, scenario_text, metrics)
        # disconnect() finishes the file (footer included); flush() alone leaves it incomplete.
        rec.disconnect()
        rec = None
        os.replace(tmp, path)
    except BaseException:
        if rec is not None:
            rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return path


def _viewer_command() -> list[str] | None:
    """The rerun viewer executable: on PATH, or next to this interpreter (an unactivated venv)."""
    exe = shutil.which("rerun") or shutil.which("rerun", path=str(Path(sys.executable).parent))
    return [exe] if exe else None


def _has_display() -> bool:
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(path: str | Path, *, out: TextIO | None = None) -> int:
    """Open a recording in the rerun viewer, or say how to where no viewer can start.

    The viewer is started detached (never waited on), and only where a display exists, so this
    returns at once on a headless machine.

    Returns:
        0, or 1 when `path` is not a file.
    """
    out = out or sys.stdout
    path = Path(path)
    if not path.is_file():
        print(f"no recording at {path}", file=out)
        return 1
    command = _viewer_command()
    if command is not None and _has_display():
        try:
            subprocess.Popen([*command, str(path)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        except OSError as err:
            print(f"could not start the rerun viewer ({err})", file=out)
        else:
            print(f"opened {path} in the rerun viewer", file=out)
            return 0
    import rerun as rr

    print(f"No display or rerun viewer here. To look at {path}:\n"
          f"  rerun {path}                  # native viewer (pip install rerun-sdk=={rr.__version__})\n"
          f"  rerun --serve-web {path}      # then open the printed http:// address in a browser\n"
          f"  or drop the file on https://app.rerun.io/version/{rr.__version__}/", file=out)
    return 0
