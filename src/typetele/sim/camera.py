"""The simulated RealSense L515: registered RGB and metric depth rendered offscreen (EGL)."""

from __future__ import annotations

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


class SimCamera:
    """:class:`~typetele.devices.robot.Camera` rendering one named camera of a model.

    Rendering must happen on the thread that created the camera (the GL context's).

    Args:
        model, data: the simulation to look at.
        camera: camera name in the model.
        clock: time stamp source, s.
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
    ) -> None:
        self.model, self.data = model, data
        self.camera_id = model.camera(camera).id
        self._intrinsics = l515_intrinsics(width, height)
        fovy = float(np.degrees(2 * np.arctan(height / 2 / self._intrinsics.fy)))
        if abs(fovy - float(model.cam_fovy[self.camera_id])) > 0.05:
            model.cam_fovy[self.camera_id] = fovy
        ensure_headless_gl()
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self._options = mujoco.MjvOption()
        self.clock = clock

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def world_T_camera(self) -> Pose:
        """Optical-frame pose of the camera now."""
        rot = self.data.cam_xmat[self.camera_id].reshape(3, 3) @ _MJ_T_OPTICAL
        return Pose(self.data.cam_xpos[self.camera_id].copy(), quat_from_matrix(rot))

    def render_rgb(self) -> np.ndarray:
        """(H, W, 3) uint8."""
        self._renderer.disable_depth_rendering()
        self._renderer.update_scene(self.data, camera=self.camera_id, scene_option=self._options)
        return self._renderer.render().copy()

    def render_depth(self) -> np.ndarray:
        """(H, W) float32 metres along the optical axis, 0 outside the L515's range."""
        self._renderer.enable_depth_rendering()
        self._renderer.update_scene(self.data, camera=self.camera_id, scene_option=self._options)
        depth = self._renderer.render().astype(np.float32)
        self._renderer.disable_depth_rendering()
        near, far = C.CAMERA_DEPTH_RANGE
        depth[(depth < near) | (depth > far)] = 0.0
        return depth

    def read(self) -> RGBDFrame:
        return RGBDFrame(
            rgb=self.render_rgb(),
            depth=self.render_depth(),
            intrinsics=self._intrinsics,
            world_T_camera=self.world_T_camera(),
            stamp=self.clock(),
        )

    def close(self) -> None:
        self._renderer.close()
