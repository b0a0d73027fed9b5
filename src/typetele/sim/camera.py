"""The simulated RealSense L515: registered RGB and metric depth rendered offscreen (EGL).

One :meth:`SimCamera.read` is one render pass: the colour and depth buffers of the same
draw are read together and the (reverse-Z) depth buffer is turned into metres here.

Software GL (Mesa llvmpipe) spends its time on triangles and fragments, so by default
the camera renders cheaply: no shadows, reflections, skybox, haze or multisampling,
and the GL copy of each dense visual mesh is simplified by quadric vertex clustering
(:func:`simplify_mesh`; surfaces move by at most the cell size, typically far less).
``quality=True`` renders the model's own visuals at full detail (two draws).
"""

from __future__ import annotations

import contextlib
import copy
import os
import time
from collections.abc import Callable

import mujoco
import numpy as np

from typetele.control.rotations import quat_from_matrix
from typetele.devices.robot import CameraIntrinsics, Pose, RGBDFrame
from typetele.sim import constants as C

#: MuJoCo cameras look along -z with y up; the optical frame looks along +z with y down.
_MJ_T_OPTICAL = np.diag([1.0, -1.0, -1.0])

#: Scene effects switched off by the fast (default) mode; none changes the depth of a surface.
_FAST_OFF = (
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
    mujoco.mjtRndFlag.mjRND_HAZE,
    mujoco.mjtRndFlag.mjRND_FOG,
)

#: Default cell of the fast mode's mesh simplification, m (about two pixels at 1 m).
FAST_MESH_RESOLUTION = 4e-3


def ensure_headless_gl() -> None:
    """Use EGL when MuJoCo picked its windowed default (GLFW) but there is no display.

    MuJoCo chooses its GL backend from ``MUJOCO_GL`` when its rendering module is
    first imported; if that happened before :mod:`typetele.sim` set the variable,
    switch the backend class now (an explicitly chosen backend is left alone).
    """
    from mujoco.rendering.classic import gl_context

    chosen = os.environ.get("MUJOCO_GL", "egl").lower()
    windowed = "glfw" in getattr(gl_context.GLContext, "__module__", "")
    if chosen == "egl" and not os.environ.get("DISPLAY") and windowed:
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext


def l515_intrinsics(width: int = C.CAMERA_WIDTH, height: int = C.CAMERA_HEIGHT) -> CameraIntrinsics:
    """Intrinsics of the simulated L515 (square pixels, centred principal point)."""
    f = C.CAMERA_FY * height / C.CAMERA_HEIGHT
    return CameraIntrinsics(width=width, height=height, fx=f, fy=f, cx=width / 2, cy=height / 2)


def simplify_mesh(
    vert: np.ndarray, face: np.ndarray, resolution: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertex clustering of a triangle mesh on a ``resolution`` grid, each cluster placed by its quadric.

    Every cluster becomes one vertex at the point nearest (least squares) to the planes
    of the faces around it, clamped to its cell, so flat faces stay flat and sharp
    edges sharp (Lindstrom 2000). Faces that collapse or repeat are dropped.

    Returns:
        ``(slot, position, new_face, cluster)``: one input vertex index per cluster (to
        hold it), the clusters' positions, the faces in input vertex indices and each
        input vertex's cluster.
    """
    cell = np.floor(vert / resolution).astype(np.int64)
    _, group, count = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    group = group.ravel()
    n = len(count)
    p0, p1, p2 = (vert[face[:, k]] for k in range(3))
    normal = np.cross(p1 - p0, p2 - p0)
    area = np.linalg.norm(normal, axis=1)
    unit = normal / np.maximum(area, 1e-300)[:, None]
    offset = np.einsum("ij,ij->i", unit, p0)
    a_face = area[:, None, None] * unit[:, :, None] * unit[:, None, :]
    b_face = (area * offset)[:, None] * unit
    a, b = np.zeros((n, 3, 3)), np.zeros((n, 3))
    for k in range(3):
        np.add.at(a, group[face[:, k]], a_face)
        np.add.at(b, group[face[:, k]], b_face)
    mean = np.zeros((n, 3))
    np.add.at(mean, group, vert)
    mean /= count[:, None]
    # least-squares point of the planes, relative to the mean, ignoring flat directions
    u, sv, vt = np.linalg.svd(a)
    inv = np.where(sv > 1e-3 * sv[:, :1], 1.0 / np.maximum(sv, 1e-300), 0.0)
    rhs = b - np.einsum("nij,nj->ni", a, mean)
    step = np.einsum("nji,nj,nkj,nk->ni", vt, inv, u, rhs)
    low = np.zeros((n, 3))
    low[group] = cell * resolution
    position = np.clip(mean + step, low, low + resolution)
    slot = np.full(n, -1, dtype=np.int64)
    slot[group[::-1]] = np.arange(len(group))[::-1]  # first member of each cluster
    new = group[face]
    keep = (new[:, 0] != new[:, 1]) & (new[:, 1] != new[:, 2]) & (new[:, 0] != new[:, 2])
    new = new[keep]
    _, unique = np.unique(np.sort(new, axis=1), axis=0, return_index=True)
    return slot, position, slot[new[np.sort(unique)]], group


def _simplified_mesh_model(model: mujoco.MjModel, resolution: float, min_faces: int = 2000) -> mujoco.MjModel:
    """A copy of ``model`` whose dense, untextured meshes are simplified (:func:`simplify_mesh`).

    Only the rendering context is built from the copy (it uploads the meshes once);
    scenes are still made from the live model, so poses, colours and visibility track it.
    """
    out = copy.copy(model)
    for i in range(model.nmesh):
        nface, vn = int(model.mesh_facenum[i]), int(model.mesh_vertnum[i])
        va, fa, na = int(model.mesh_vertadr[i]), int(model.mesh_faceadr[i]), int(model.mesh_normaladr[i])
        face = model.mesh_face[fa:fa + nface]
        per_vertex_normals = (model.mesh_normalnum[i] == vn
                              and np.array_equal(model.mesh_facenormal[fa:fa + nface], face))
        if nface < min_faces or model.mesh_texcoordnum[i] > 0 or not per_vertex_normals:
            continue
        slot, position, new, cluster = simplify_mesh(model.mesh_vert[va:va + vn].astype(np.float64), face, resolution)
        if len(new) == 0 or len(new) > 0.8 * nface:
            continue
        vert = out.mesh_vert[va:va + vn]
        vert[slot] = position
        # each cluster's normal: the mean of its members' (smooth across the merge)
        normal = np.zeros((vn, 3))
        np.add.at(normal, slot[cluster], model.mesh_normal[na:na + vn])
        normal[slot] /= np.maximum(np.linalg.norm(normal[slot], axis=1), 1e-300)[:, None]
        out.mesh_normal[na + slot] = normal[slot]
        out.mesh_face[fa:fa + len(new)] = new
        out.mesh_facenormal[fa:fa + len(new)] = new
        out.mesh_facenum[i] = len(new)
    return out


def depth_from_buffer(buffer: np.ndarray, model: mujoco.MjModel, orthographic: bool = False) -> np.ndarray:
    """Metric depth (m, along the optical axis) of MuJoCo's reverse-Z depth buffer, in place.

    Mirrors :class:`mujoco.Renderer`'s conversion: near/far planes are
    ``model.vis.map.znear / zfar`` times ``model.stat.extent``.
    """
    extent = model.stat.extent
    znear = np.float32(model.vis.map.znear * extent)
    zfar = np.float32(model.vis.map.zfar * extent)
    z = buffer.astype(np.float64)
    if orthographic:
        z = zfar - z * (zfar - znear)
    else:
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)  # reverse-Z projection
        d_coef = np.float32(-0.5) * d_coef
        z = d_coef / (z + c_coef)
    buffer[...] = z
    return buffer


class SimCamera:
    """:class:`~typetele.devices.robot.Camera` rendering one named camera of a model.

    Rendering must happen on the thread that created the camera (the GL context's).

    Args:
        model, data: the simulation to look at.
        camera: camera name in the model.
        clock: time stamp source, s.
        quality: render the model's own visuals (shadows, reflections, skybox,
            multisampling, full meshes) instead of the fast defaults.
        mesh_resolution: cluster size of the fast mode's mesh simplification, m
            (``0`` keeps the full meshes); ignored with ``quality``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        camera: str = "l515",
        *,
        width: int = C.CAMERA_WIDTH,
        height: int = C.CAMERA_HEIGHT,
        clock: Callable[[], float] = time.monotonic,
        quality: bool = False,
        mesh_resolution: float = FAST_MESH_RESOLUTION,
    ) -> None:
        self.model, self.data = model, data
        self.camera_id = model.camera(camera).id
        self.quality = quality
        self._intrinsics = l515_intrinsics(width, height)
        fovy = float(np.degrees(2 * np.arctan(height / 2 / self._intrinsics.fy)))
        if abs(fovy - float(model.cam_fovy[self.camera_id])) > 0.05:
            model.cam_fovy[self.camera_id] = fovy
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(f"{width}x{height} exceeds the model's offscreen buffer "
                             f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}")
        ensure_headless_gl()
        from mujoco.rendering.classic import gl_context

        context_model = model
        if not quality:
            context_model = _simplified_mesh_model(model, mesh_resolution) if mesh_resolution > 0 else copy.copy(model)
            context_model.vis.quality.offsamples = 0
        self._gl = gl_context.GLContext(width, height) if gl_context.GLContext is not None else None
        if self._gl is not None:
            self._gl.make_current()
        self._context: mujoco.MjrContext | None = mujoco.MjrContext(
            context_model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=10000)
        self._mjv_camera = mujoco.MjvCamera()
        self._mjv_camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._mjv_camera.fixedcamid = self.camera_id
        self._options = mujoco.MjvOption()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)
        self.clock = clock

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def world_T_camera(self) -> Pose:
        """Optical-frame pose of the camera now."""
        rot = self.data.cam_xmat[self.camera_id].reshape(3, 3) @ _MJ_T_OPTICAL
        return Pose(self.data.cam_xpos[self.camera_id].copy(), quat_from_matrix(rot))

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 3) uint8 RGB and (H, W) float32 metres along the optical axis, 0 outside the L515's range.

        Fast mode: one draw, both buffers read from it. Quality mode: a second, flat
        (segmentation-style) draw for depth, since a multisampled depth buffer reads biased.
        """
        if self._context is None:
            raise RuntimeError("render after close")
        if self._gl is not None:
            self._gl.make_current()
        scene, flags = self._scene, mujoco.mjtRndFlag
        mujoco.mjv_updateScene(self.model, self.data, self._options, None, self._mjv_camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, scene)
        if not self.quality:
            for flag in _FAST_OFF:
                scene.flags[flag] = 0
        mujoco.mjr_render(self._rect, scene, self._context)
        if self.quality:
            mujoco.mjr_readPixels(self._rgb, None, self._rect, self._context)
            scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = 1
            mujoco.mjr_render(self._rect, scene, self._context)
            scene.flags[flags.mjRND_SEGMENT] = scene.flags[flags.mjRND_IDCOLOR] = 0
            mujoco.mjr_readPixels(None, self._depth, self._rect, self._context)
        else:
            mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._context)
        depth = depth_from_buffer(self._depth[::-1].copy(), self.model, bool(scene.camera[0].orthographic))
        near, far = C.CAMERA_DEPTH_RANGE
        depth[(depth < near) | (depth > far)] = 0.0
        return self._rgb[::-1].copy(), depth

    def render_rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB (see :meth:`render`)."""
        return self.render()[0]

    def render_depth(self) -> np.ndarray:
        """(H, W) float32 metres along the optical axis, 0 outside the L515's range (see :meth:`render`)."""
        return self.render()[1]

    def read(self) -> RGBDFrame:
        rgb, depth = self.render()
        return RGBDFrame(
            rgb=rgb,
            depth=depth,
            intrinsics=self._intrinsics,
            world_T_camera=self.world_T_camera(),
            stamp=self.clock(),
        )

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # at interpreter exit GL may already be gone
            self.close()

    def close(self) -> None:
        """Free the GL resources (idempotent)."""
        if self._context is not None:
            if self._gl is not None:
                self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None
