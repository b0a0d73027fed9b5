"""The visible geometry of a MuJoCo model as triangle meshes, one group per body and colour.

A browser scene poses each body from ``data.xpos``/``data.xquat``; the meshes are in
the body's frame. Which geoms are shown: groups 0-2 (what MuJoCo draws by default)
with a visible colour, except the ground plane (the console draws a grid) and, in a
body that has visual-only meshes (``contype = conaffinity = 0``), the collision
primitives that approximate those meshes. Dense meshes are simplified on a grid
(:func:`typetele.sim.camera.simplify_mesh`, the same clustering as the camera's fast
mode), so both arms and hands load in a browser in about a second; the few faces the
clustering turns over (where a thin wall folds onto itself) are dropped.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
VISIBLE_GROUPS = (0, 1, 2)
SIMPLIFY_ABOVE_FACES = 2000
DEFAULT_RESOLUTION = 3e-3  # m


@dataclass(frozen=True)
class BodyMesh:
    """Triangles of one body in one colour.

    Attributes:
        body: the body's id in the model.
        name: the body's name (``"body<id>"`` when unnamed).
        vertices: (N, 3) float32 m in the body frame.
        faces: (M, 3) int32 vertex indices.
        color: (3,) uint8 RGB.
        opacity: 0..1.
    """

    body: int
    name: str
    vertices: npt.NDArray[np.float32]
    faces: npt.NDArray[np.int32]
    color: tuple[int, int, int]
    opacity: float


def _quat_matrix(q: FloatArray) -> FloatArray:
    from typetele.control.rotations import quat_to_matrix

    return quat_to_matrix(np.asarray(q, dtype=np.float64))


def _primitive(kind: int, size: FloatArray) -> tuple[FloatArray, npt.NDArray[np.int64]] | None:
    """Vertices and faces of a MuJoCo primitive in its geom frame, or ``None`` for one that is not drawn."""
    import mujoco
    import trimesh.creation as create

    g = mujoco.mjtGeom
    if kind == g.mjGEOM_BOX:
        mesh = create.box(extents=2 * size[:3])
    elif kind == g.mjGEOM_SPHERE:
        mesh = create.icosphere(subdivisions=2, radius=size[0])
    elif kind == g.mjGEOM_ELLIPSOID:
        mesh = create.icosphere(subdivisions=2, radius=1.0)
        mesh.vertices = mesh.vertices * size[:3]
    elif kind == g.mjGEOM_CAPSULE:
        mesh = create.capsule(height=2 * size[1], radius=size[0], count=[16, 8])
    elif kind == g.mjGEOM_CYLINDER:
        mesh = create.cylinder(radius=size[0], height=2 * size[1], sections=24)
    else:
        return None
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


def _mesh(model: object, mesh_id: int, resolution: float) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Vertices and faces of a model mesh (simplified when dense) in its geom frame."""
    from typetele.sim.camera import simplify_mesh

    m = model
    va, vn = int(m.mesh_vertadr[mesh_id]), int(m.mesh_vertnum[mesh_id])  # type: ignore[attr-defined]
    fa, fn = int(m.mesh_faceadr[mesh_id]), int(m.mesh_facenum[mesh_id])  # type: ignore[attr-defined]
    vert = np.asarray(m.mesh_vert[va:va + vn], dtype=np.float64)  # type: ignore[attr-defined]
    face = np.asarray(m.mesh_face[fa:fa + fn], dtype=np.int64)  # type: ignore[attr-defined]
    if resolution > 0 and fn > SIMPLIFY_ABOVE_FACES:
        slot, position, new_face, cluster = simplify_mesh(vert, face, resolution)
        if 0 < len(new_face) < fn:
            full = vert.copy()
            full[slot] = position
            # which input face each output face came from (the same selection simplify_mesh makes)
            grouped = cluster[face]
            distinct = np.flatnonzero((grouped[:, 0] != grouped[:, 1]) & (grouped[:, 1] != grouped[:, 2])
                                      & (grouped[:, 0] != grouped[:, 2]))
            _, first = np.unique(np.sort(grouped[distinct], axis=1), axis=0, return_index=True)
            source = distinct[np.sort(first)]
            # a face the clustering turned over (thin walls fold onto themselves) would show as a speckle
            new_face = new_face[np.einsum("ij,ij->i", _normals(vert, face[source]), _normals(full, new_face)) > 0]
            keep = np.unique(new_face)
            remap = np.full(len(vert), -1, dtype=np.int64)
            remap[keep] = np.arange(len(keep))
            return full[keep], remap[new_face]
    return vert, face


def _normals(vert: FloatArray, face: npt.NDArray[np.int64]) -> FloatArray:
    """(M, 3) un-normalised normals of the triangles ``face`` of ``vert``."""
    return np.cross(vert[face[:, 1]] - vert[face[:, 0]], vert[face[:, 2]] - vert[face[:, 0]])


def _visible(model: object, geom: int) -> bool:
    m = model
    if int(m.geom_group[geom]) not in VISIBLE_GROUPS:  # type: ignore[attr-defined]
        return False
    return _rgba(model, geom)[3] > 0.01


def _rgba(model: object, geom: int) -> FloatArray:
    m = model
    mat = int(m.geom_matid[geom])  # type: ignore[attr-defined]
    return np.asarray(m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[geom], dtype=np.float64)  # type: ignore[attr-defined]


def body_meshes(model: object, *, resolution: float = DEFAULT_RESOLUTION,
                bodies: set[int] | None = None) -> list[BodyMesh]:
    """Every visible geom of ``model`` merged per (body, colour); ``bodies`` limits which bodies.

    Args:
        model: a ``mujoco.MjModel``.
        resolution: grid of the mesh simplification, m (``0`` keeps full meshes).
        bodies: body ids to include (default: all but the world body's ground plane).
    """
    import mujoco

    m = model
    plane = mujoco.mjtGeom.mjGEOM_PLANE
    mesh_type = mujoco.mjtGeom.mjGEOM_MESH
    ngeom = int(m.ngeom)  # type: ignore[attr-defined]
    body_of = np.asarray(m.geom_bodyid)  # type: ignore[attr-defined]
    visual_only = (np.asarray(m.geom_contype) == 0) & (np.asarray(m.geom_conaffinity) == 0)  # type: ignore[attr-defined]
    types = np.asarray(m.geom_type)  # type: ignore[attr-defined]
    has_visual_mesh = {int(body_of[g]) for g in range(ngeom)
                       if types[g] == mesh_type and visual_only[g] and _visible(m, g)}
    parts: dict[tuple[int, tuple[int, int, int], float], list[tuple[FloatArray, npt.NDArray[np.int64]]]] = (
        defaultdict(list))
    seen: set[tuple[int, int, bytes]] = set()
    cache: dict[int, tuple[FloatArray, npt.NDArray[np.int64]]] = {}
    for g in range(ngeom):
        body = int(body_of[g])
        if (bodies is not None and body not in bodies) or types[g] == plane or not _visible(m, g):
            continue
        if body in has_visual_mesh and types[g] != mesh_type and not visual_only[g]:
            continue  # a collision primitive inside a visual mesh
        pos = np.asarray(m.geom_pos[g], dtype=np.float64)  # type: ignore[attr-defined]
        quat = np.asarray(m.geom_quat[g], dtype=np.float64)  # type: ignore[attr-defined]
        key = (body, int(m.geom_dataid[g]) if types[g] == mesh_type else -1 - g,  # type: ignore[attr-defined]
               np.round(np.concatenate([pos, quat]), 6).tobytes())
        if key in seen:
            continue  # the same mesh drawn twice (e.g. in two groups)
        seen.add(key)
        if types[g] == mesh_type:
            mesh_id = int(m.geom_dataid[g])  # type: ignore[attr-defined]
            if mesh_id not in cache:
                cache[mesh_id] = _mesh(m, mesh_id, resolution)
            local = cache[mesh_id]
        else:
            made = _primitive(int(types[g]), np.asarray(m.geom_size[g], dtype=np.float64))  # type: ignore[attr-defined]
            if made is None:
                continue
            local = made
        vert = local[0] @ _quat_matrix(quat).T + pos
        rgba = _rgba(m, g)
        color = tuple(int(v) for v in np.round(255 * np.clip(rgba[:3], 0, 1)))
        parts[(body, color, round(float(rgba[3]), 2))].append((vert, local[1]))  # type: ignore[index]
    out = []
    for (body, color, opacity), pieces in parts.items():
        offsets = np.cumsum([0] + [len(v) for v, _ in pieces[:-1]])
        vertices = np.concatenate([v for v, _ in pieces]).astype(np.float32)
        faces = np.concatenate([f + o for (_, f), o in zip(pieces, offsets, strict=True)]).astype(np.int32)
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
        out.append(BodyMesh(body, name, vertices, faces, color, opacity))  # type: ignore[arg-type]
    return out
