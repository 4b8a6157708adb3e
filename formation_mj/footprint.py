"""Footprints: the plan-view outline of a chassis or an obstacle, and the clearance between two.

A footprint is a convex polygon swept by a disc: hull(vertices) + disc(radius). A cylinder or a
sphere is one vertex with its radius (exact), a box its four corners with radius 0. The outline
of several geoms is their convex hull; where that mixes shapes, a disc enters as its circumscribed
regular `CIRCLE_SIDES`-gon (conservative by at most 0.12 % of its radius). Pieces that lie inside
another piece (a caster inside its chassis) are dropped first, so a one-cylinder chassis stays an
exact disc.

Clearance (`signed_distance`) is the distance between two footprints, negative when they overlap
(then minus the penetration depth: the shortest translation that separates them). For convex
polygons that is exact: separated, the nearest points lie on a vertex and an edge; overlapping,
the separating-axis test over the edge normals gives the depth. The disc radii subtract from the
cores' signed distance exactly (the Minkowski sum with a disc of radius r moves every boundary
point out by r).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

CIRCLE_SIDES = 64
_CHUNK = 1 << 20  # elements of the (n, ka, kb) vertex-edge table computed at once


@dataclass(frozen=True)
class Footprint:
    """hull(vertices) + disc(radius), in the owner's frame (a robot's body frame, or the world).

    Attributes:
        vertices: (k, 2) convex polygon, counter-clockwise; one vertex for a disc.
        radius: radius of the swept disc [m].
    """

    vertices: np.ndarray
    radius: float = 0.0

    def placed(self, pose: np.ndarray) -> np.ndarray:
        """(n, k, 2) world vertices for (n, 3) poses (x, y, theta)."""
        pose = np.atleast_2d(np.asarray(pose, float))
        c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
        vx, vy = self.vertices[:, 0][None], self.vertices[:, 1][None]
        return np.stack([pose[:, :1] + c * vx - s * vy, pose[:, 1:2] + s * vx + c * vy], axis=-1)


def disc(centre: Sequence[float], radius: float) -> Footprint:
    return Footprint(np.array([centre[:2]], float), float(radius))


def box(centre: Sequence[float], half_size: Sequence[float], yaw: float = 0.0) -> Footprint:
    hx, hy = float(half_size[0]), float(half_size[1])
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    return Footprint(convex_hull(corners @ np.array([[c, s], [-s, c]]) + np.asarray(centre[:2], float)))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain); duplicates and collinear points dropped."""
    pts = np.unique(np.round(np.asarray(points, float), 12), axis=0)
    if len(pts) <= 2:
        return pts

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and np.cross(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def union(pieces: Sequence[Footprint]) -> Footprint:
    """The convex outline of several footprints (module docstring)."""
    kept = [p for i, p in enumerate(pieces)
            if not any(j != i and _inside(p, q) and (not _inside(q, p) or j < i) for j, q in enumerate(pieces))]
    if len(kept) == 1:
        return kept[0]
    angles = 2 * np.pi * (np.arange(CIRCLE_SIDES) + 0.5) / CIRCLE_SIDES
    ring = np.column_stack([np.cos(angles), np.sin(angles)]) / np.cos(np.pi / CIRCLE_SIDES)
    points = [p.vertices if p.radius == 0 else (p.vertices[:, None, :] + p.radius * ring[None]).reshape(-1, 2)
              for p in kept]
    return Footprint(convex_hull(np.concatenate(points)))


def _inside(p: Footprint, q: Footprint) -> bool:
    """p within q: every disc of p's sweep lies in q."""
    sd = signed_distance(p.vertices[:, None, :], 0.0, np.broadcast_to(q.vertices, (len(p.vertices), *q.vertices.shape)),
                         q.radius)
    return bool(np.all(sd <= -p.radius + 1e-12))


def _normals(v: np.ndarray) -> np.ndarray:
    """(n, m, 2) unit axes to test for the (n, k, 2) polygons: edge normals (and a segment's direction)."""
    k = v.shape[1]
    if k == 1:
        return v[:, :0]
    edges = (np.roll(v, -1, axis=1) - v)[:, : k if k > 2 else 1]
    axes = np.stack([edges[..., 1], -edges[..., 0]], axis=-1)
    if k == 2:
        axes = np.concatenate([axes, edges], axis=1)
    return axes / np.linalg.norm(axes, axis=-1, keepdims=True)


def _vertex_edge_distance(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n,) smallest distance from the (n, kp, 2) points to the edges of the (n, k, 2) polygons."""
    a, b = v[:, None, :, :], np.roll(v, -1, axis=1)[:, None, :, :]
    d = b - a
    rel = p[:, :, None, :] - a
    length2 = np.sum(d * d, axis=-1)
    t = np.clip(np.sum(rel * d, axis=-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    gap = rel - t[..., None] * d
    return np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=(1, 2)))


def _core_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    axes = np.concatenate([_normals(a), _normals(b)], axis=1)
    dist = np.minimum(_vertex_edge_distance(a, b), _vertex_edge_distance(b, a))
    if axes.shape[1] == 0:  # two points
        return dist
    pa, pb = np.einsum("nkd,nmd->nmk", a, axes), np.einsum("nkd,nmd->nmk", b, axes)
    gap = np.maximum(pb.min(-1) - pa.max(-1), pa.min(-1) - pb.max(-1))
    sat = gap.max(axis=1)
    return np.where(sat > 0, dist, sat)


def signed_distance(a: np.ndarray, ra: float, b: np.ndarray, rb: float) -> np.ndarray:
    """Clearance between footprints given by world vertices a (n, ka, 2) and b (n, kb, 2) and their
    radii: (n,) distances, negative = minus the penetration depth; NaN where a pose is NaN."""
    a, b = _same_length(np.asarray(a, float), np.asarray(b, float))
    n = a.shape[0]
    step = max(1, _CHUNK // max(1, a.shape[1] * b.shape[1] * 2))
    out = np.empty(n)
    for s in range(0, n, step):
        out[s:s + step] = _core_distance(a[s:s + step], b[s:s + step])
    return out - ra - rb


def _same_length(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = max(a.shape[0], b.shape[0])
    return np.broadcast_to(a, (n, *a.shape[1:])), np.broadcast_to(b, (n, *b.shape[1:]))


# -- from the compiled model --------------------------------------------------------------------
def geom_outline(model: mujoco.MjModel, data: mujoco.MjData, g: int, to_local) -> Footprint:
    """Plan-view outline of geom g in the frame `to_local` maps world points into (a 2-D function).

    A sphere, or a cylinder or capsule standing upright, is a disc; anything else its oriented
    bounding box projected onto the floor (conservative)."""
    rot = data.geom_xmat[g].reshape(3, 3)
    centre = data.geom_xpos[g]
    size = model.geom_size[g]
    kind = int(model.geom_type[g])
    upright = abs(rot[2, 2]) > 1.0 - 1e-9
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE or (upright and kind in (mujoco.mjtGeom.mjGEOM_CYLINDER,
                                                                       mujoco.mjtGeom.mjGEOM_CAPSULE)):
        return disc(to_local(centre), float(size[0]))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        half = size
    elif kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
        half = np.array([size[0], size[0], size[1] + (size[0] if kind == mujoco.mjtGeom.mjGEOM_CAPSULE else 0.0)])
    else:  # ellipsoid, mesh and the rest: MuJoCo's own bounding box of the geom
        half = model.geom_aabb[g, 3:]
        centre = centre + rot @ model.geom_aabb[g, :3]
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    corners = centre + (signs * half) @ rot.T
    return Footprint(convex_hull(np.array([to_local(c) for c in corners])))


def collides(model: mujoco.MjModel, g1: int, g2: int) -> bool:
    """MuJoCo's contype/conaffinity test: can geoms g1 and g2 touch?"""
    return bool((model.geom_contype[g1] & model.geom_conaffinity[g2]) or (model.geom_contype[g2] & model.geom_conaffinity[g1]))


def chassis_geoms(model: mujoco.MjModel, chassis_body: int) -> list[int]:
    """The chassis's collision geoms: those fixed to the chassis body that can touch one another
    (contype & conaffinity != 0), as two robots' shells do. Wheels sit on bodies of their own, and
    a caster touches only the floor and obstacles: neither is part of the footprint."""
    start = int(model.body_geomadr[chassis_body])  # a body's geoms are contiguous (-1: none)
    return [g for g in range(start, start + int(model.body_geomnum[chassis_body]))
            if model.geom_contype[g] & model.geom_conaffinity[g]] if start >= 0 else []


def static_geoms(model: mujoco.MjModel, chassis: Sequence[int]) -> list[int]:
    """World geoms a chassis geom can touch, except planes (the floor): obstacles and walls."""
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0 and int(model.geom_type[g]) != mujoco.mjtGeom.mjGEOM_PLANE
            and any(collides(model, g, c) for c in chassis)]
