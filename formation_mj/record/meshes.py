"""Triangle meshes of a robot's geoms, read from a compiled `mujoco.MjModel`.

The mesh is built from the compiled model (not from the MJCF text: defaults, `fromto`, `zaxis` and
mesh re-centring already applied), in the robot's root-body frame with every joint at its
reference configuration `qpos0` (wheels at rest), so a recording shows the simulated geometry as
MuJoCo's own viewer draws it.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import mujoco
import numpy as np
import numpy.typing as npt
import trimesh

# Facets of round primitives: enough to read as round at robot scale, few enough to keep the
# recording small (a 4-wheel robot stays under ~2,000 vertices).
CYLINDER_SECTIONS = 32
SPHERE_SUBDIVISIONS = 2
# Geom groups MuJoCo's viewer shows by default (mjvOption.geomgroup = 1, 1, 1, 0, 0, 0).
VISIBLE_GROUPS = (0, 1, 2)

_GEOM = mujoco.mjtGeom
SUPPORTED_GEOMS = frozenset(
    int(g)
    for g in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_CAPSULE, _GEOM.mjGEOM_ELLIPSOID, _GEOM.mjGEOM_CYLINDER,
              _GEOM.mjGEOM_BOX, _GEOM.mjGEOM_MESH)
)


def subtree_bodies(model: mujoco.MjModel, root_body: int) -> list[int]:
    """Ids of `root_body` and all its descendants, parents before children."""
    parent = np.asarray(model.body_parentid)
    members = {root_body}
    # Body ids are numbered depth-first, so a child's id is always larger than its parent's.
    for b in range(root_body + 1, model.nbody):
        if int(parent[b]) in members:
            members.add(b)
    return sorted(members)


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion in MuJoCo order (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float))
    return mat.reshape(3, 3)


def rest_poses(model: mujoco.MjModel, root_body: int) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Pose (R (3, 3), p (3,)) of each body of the subtree in the root-body frame at `qpos0`.

    MuJoCo applies a joint's displacement relative to `qpos0`, so at `qpos0` a body sits exactly
    at its `body_pos`/`body_quat` offset from its parent; composing those needs no `MjData`.
    """
    poses: dict[int, tuple[np.ndarray, np.ndarray]] = {root_body: (np.eye(3), np.zeros(3))}
    for b in subtree_bodies(model, root_body):
        if b == root_body:
            continue
        rot_p, pos_p = poses[int(model.body_parentid[b])]
        poses[b] = (rot_p @ _quat_to_mat(model.body_quat[b]), pos_p + rot_p @ model.body_pos[b])
    return poses


def primitive(kind: int, size: npt.ArrayLike) -> trimesh.Trimesh | None:
    """Mesh of a MuJoCo primitive in its own frame; None for planes, height fields, meshes, SDFs.

    MuJoCo sizes: sphere (r), capsule (r, half-length of the cylinder part), ellipsoid (three
    semi-axes), cylinder (r, half-height), box (half-sizes); capsules and cylinders lie along z,
    as trimesh builds them.
    """
    size = np.asarray(size, dtype=float)
    if kind == _GEOM.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=size[0])
    if kind == _GEOM.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
        mesh.apply_scale(size)
        return mesh
    if kind == _GEOM.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[CYLINDER_SECTIONS, 8])
    if kind == _GEOM.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=CYLINDER_SECTIONS)
    if kind == _GEOM.mjGEOM_BOX:
        return trimesh.creation.box(extents=2.0 * size)
    return None


def shaded(kind: int, size: npt.ArrayLike, mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (V, 3), faces (F, 3) and unit vertex normals (V, 3) of a geom's mesh, for display.

    Round surfaces get their exact normals (the gradient of the implicit surface), so they look
    smooth with few facets; flat faces (boxes, cylinder caps, meshes) get their own vertices and
    the face normal, so edges stay sharp. Much cheaper than trimesh's generic `smooth_shaded`.
    """
    size = np.asarray(size, dtype=float)
    vertices = np.asarray(mesh.vertices, dtype=float)
    if kind in (_GEOM.mjGEOM_SPHERE, _GEOM.mjGEOM_ELLIPSOID, _GEOM.mjGEOM_CAPSULE):
        if kind == _GEOM.mjGEOM_CAPSULE:
            # Away from the nearest point of the capsule's axis segment.
            normals = vertices - np.c_[np.zeros((len(vertices), 2)), np.clip(vertices[:, 2], -size[1], size[1])]
        else:
            semi_axes = size if kind == _GEOM.mjGEOM_ELLIPSOID else np.full(3, size[0])
            normals = vertices / semi_axes**2
        faces = np.asarray(mesh.faces)
    else:
        vertices = vertices[np.asarray(mesh.faces)].reshape(-1, 3)
        faces = np.arange(len(vertices)).reshape(-1, 3)
        normals = np.repeat(np.asarray(mesh.face_normals, dtype=float), 3, axis=0)
        if kind == _GEOM.mjGEOM_CYLINDER:
            side = np.abs(normals[:, 2]) < 0.5
            normals[side] = np.c_[vertices[side, :2], np.zeros(side.sum())]
    return vertices, faces, normals / np.linalg.norm(normals, axis=1, keepdims=True)


@functools.lru_cache(maxsize=256)
def _shaded_primitive(kind: int, size: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    # Robots of one formation share their shapes: build each (kind, size) once per process.
    mesh = primitive(kind, size)
    if mesh is None:
        return None
    arrays = shaded(kind, size, mesh)
    for a in arrays:
        a.setflags(write=False)
    return arrays


def geom_arrays(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """`shaded` vertices, faces and normals of one geom in its own frame; None if not drawable."""
    kind = int(model.geom_type[geom])
    if kind == _GEOM.mjGEOM_MESH:
        mesh_id = int(model.geom_dataid[geom])
        v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
        f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
        # Compiled mesh vertices are already expressed in the geom frame.
        mesh = trimesh.Trimesh(np.array(model.mesh_vert[v0 : v0 + nv], dtype=float),
                               np.array(model.mesh_face[f0 : f0 + nf], dtype=np.int64), process=False)
        return shaded(kind, model.geom_size[geom], mesh) if nf else None
    return _shaded_primitive(kind, tuple(float(v) for v in model.geom_size[geom]))


def geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """Display colour (4,) in [0, 1]: the material's when the geom has one, as MuJoCo renders it."""
    mat = int(model.geom_matid[geom])
    return np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom], dtype=float)


def robot_geoms(model: mujoco.MjModel, root_body: int, groups: Sequence[int] = VISIBLE_GROUPS) -> list[int]:
    """Drawable geoms of the robot's subtree whose geom group is in `groups`.

    The default, groups 0-2, is what MuJoCo's viewer shows unless told otherwise: the `visual`
    classes of the robot assets (group 2), without their `collision` twins (group 3), which would
    draw every part twice. `groups=(3,)` draws the collision shapes instead. A robot with no geom
    in `groups` (all of one group, say) keeps all its drawable geoms.
    """
    bodies = set(subtree_bodies(model, root_body))
    geoms = [g for g in range(model.ngeom)
             if int(model.geom_bodyid[g]) in bodies and int(model.geom_type[g]) in SUPPORTED_GEOMS]
    chosen = [g for g in geoms if int(model.geom_group[g]) in groups]
    return chosen or geoms


def robot_mesh(model: mujoco.MjModel, root_body: int, *, groups: Sequence[int] = VISIBLE_GROUPS,
               geoms: Sequence[int] | None = None) -> trimesh.Trimesh:
    """One mesh of a robot's geoms in its root-body frame, wheels at rest, with vertex colours.

    Args:
        model: the compiled model.
        root_body: id of the robot's root body; the robot is that body's subtree.
        groups: geom groups to draw (see `robot_geoms`).
        geoms: the geoms to include, overriding `groups`.

    Returns:
        A trimesh (unprocessed, so its vertices stay as built) with the display normals of
        `shaded` as vertex normals and per-vertex RGBA colours (uint8).

    Raises:
        ValueError: when the robot has no geom a mesh can show.
    """
    poses = rest_poses(model, root_body)
    geoms = robot_geoms(model, root_body, groups) if geoms is None else list(geoms)
    vertices, faces, normals, colors = [], [], [], []
    offset = 0
    for g in geoms:
        arrays = geom_arrays(model, g)
        if arrays is None:
            continue
        verts, tris, norms = arrays
        rot_b, pos_b = poses[int(model.geom_bodyid[g])]
        rot = rot_b @ _quat_to_mat(model.geom_quat[g])
        pos = pos_b + rot_b @ model.geom_pos[g]
        vertices.append(verts @ rot.T + pos)
        normals.append(norms @ rot.T)
        faces.append(tris + offset)
        rgba = np.clip(np.round(geom_rgba(model, g) * 255.0), 0, 255).astype(np.uint8)
        colors.append(np.tile(rgba, (len(verts), 1)))
        offset += len(verts)
    if not vertices:
        raise ValueError(f"body {root_body} has no box, cylinder, sphere, capsule, ellipsoid or mesh geom")
    return trimesh.Trimesh(vertices=np.vstack(vertices), faces=np.vstack(faces), vertex_normals=np.vstack(normals),
                           vertex_colors=np.vstack(colors), process=False)
