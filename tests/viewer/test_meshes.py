"""MuJoCo geoms to browser meshes, on the real bimanual scene."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from typetele.control.rotations import quat_to_matrix
from typetele.viewer.meshes import body_meshes


@pytest.fixture(scope="module")
def model():
    from typetele.teleop.rig import SimRig

    sim = SimRig(None, camera=False)
    return sim.world.model, sim.world.data


def _by_body(meshes, name):
    return [m for m in meshes if m.name == name]


def test_a_hand_link_shows_its_visual_mesh_not_its_collision_boxes(model):
    m, _ = model
    meshes = body_meshes(m, resolution=0)
    palm = _by_body(meshes, "right/hand_palm")
    body = m.body("right/hand_palm").id
    visual = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    mesh_faces = sum(int(m.mesh_facenum[m.geom_dataid[g]]) for g in visual)
    faces = sum(len(p.faces) for p in palm)
    boxes = sum(1 for g in range(m.ngeom) if m.geom_bodyid[g] == body and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX)
    assert boxes >= 5, "the palm has collision boxes to leave out"
    assert mesh_faces <= faces < mesh_faces + 500, "the mesh and the small adapter cylinder, not 12 faces per box"
    link = m.body("right/shoulder_link").id
    copies = [g for g in range(m.ngeom) if m.geom_bodyid[g] == link and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert len(copies) == 2 and len({int(m.geom_dataid[g]) for g in copies}) == 1, "one mesh drawn in two groups"
    arm = _by_body(meshes, "right/shoulder_link")
    assert sum(len(p.faces) for p in arm) == int(m.mesh_facenum[m.geom_dataid[copies[0]]]), "shown once"


def test_posed_meshes_sit_where_mujoco_puts_the_geoms(model):
    m, d = model
    meshes = body_meshes(m)
    table = m.body("table").id
    top = m.geom("table_top").id
    white = tuple(int(v) for v in np.round(255 * m.mat_rgba[m.geom_matid[top]][:3]))
    (part,) = [p for p in meshes if p.body == table and p.color == white]  # the top (the legs are metal)
    world = part.vertices @ quat_to_matrix(d.xquat[table]).T + d.xpos[table]
    lo, hi = d.geom_xpos[top] - m.geom_size[top], d.geom_xpos[top] + m.geom_size[top]
    assert len(world) == 8, "a box: eight corners"
    assert np.allclose(world.min(0), lo, atol=1e-5) and np.allclose(world.max(0), hi, atol=1e-5)
    names = {p.name for p in meshes}
    assert {"left/hand_th_ds", "right/bracelet_link", "table"} <= names and "world" not in names, \
        "both hands and arms, no ground plane"


def test_simplified_meshes_keep_the_shape_within_the_grid(model):
    m, _ = model
    full = {p.name: p for p in body_meshes(m, resolution=0) if p.name == "right/hand_if_bs"}
    coarse = {p.name: p for p in body_meshes(m, resolution=5e-3) if p.name == "right/hand_if_bs"}
    a, b = full["right/hand_if_bs"], coarse["right/hand_if_bs"]
    assert len(b.faces) < 0.5 * len(a.faces)
    assert np.allclose(a.vertices.min(0), b.vertices.min(0), atol=5e-3)
    assert np.allclose(a.vertices.max(0), b.vertices.max(0), atol=5e-3)
    assert b.faces.max() < len(b.vertices) and b.faces.dtype == np.int32


def test_simplification_drops_the_faces_it_turns_over():
    """A bumpy 2 cm sphere (20480 faces) simplified on a 6 mm grid: the clustering alone turns about 7% of
    the faces inwards; what the console gets has almost none."""
    import trimesh.creation

    from typetele.sim.camera import simplify_mesh
    from typetele.viewer.meshes import _mesh, _normals

    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.02)
    vert = np.asarray(sphere.vertices) * (1 + np.random.default_rng(0).normal(0, 0.02, (len(sphere.vertices), 1)))
    face = np.asarray(sphere.faces)
    spec = mujoco.MjSpec()
    spec.add_mesh(name="bumpy", uservert=vert.ravel().tolist(), userface=face.ravel().tolist())
    spec.worldbody.add_body().add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="bumpy")
    m = spec.compile()

    def inward(v, f):
        return float(np.mean(np.einsum("ij,ij->i", _normals(v, f), v[f].mean(axis=1)) <= 0))

    slot, position, raw, _ = simplify_mesh(vert, face, 6e-3)
    clustered = vert.copy()
    clustered[slot] = position
    assert inward(clustered, raw) > 0.05, "the case this guards against"
    small_vert, small_face = _mesh(m, 0, 6e-3)
    assert inward(small_vert, small_face) < 0.02
    assert len(small_face) > 0.9 * len(raw), "only the turned faces go"
