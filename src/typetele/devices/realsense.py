"""The Intel RealSense L515 as a :class:`~typetele.devices.robot.Camera` (pyrealsense2 2.54.2, the last with L515).

A thin driver: one pipeline streaming z16 depth and rgb8 colour, depth aligned to the
colour image on the camera side (``rs.align``), and each frameset turned into an
:class:`~typetele.devices.robot.RGBDFrame`: depth = z16 x the depth sensor's depth
scale (float32 metres, 0 outside ``depth_range``), intrinsics of the colour stream.
RealSense puts pixel centres at integer coordinates, the project at half-integers,
so ``cx = ppx + 0.5`` and ``cy = ppy + 0.5``.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from typetele.devices.errors import DeviceError, MissingPackageError
from typetele.devices.robot import CameraIntrinsics, Pose, RGBDFrame

#: The pyrealsense2 release this driver is written for (L515 support ended in librealsense 2.55.1).
PYREALSENSE_VERSION = "2.54.2.5684"


def import_pyrealsense() -> Any:
    """The ``pyrealsense2`` module, or a clear error saying how to install it."""
    try:
        import pyrealsense2
    except ImportError as exc:
        raise MissingPackageError(
            f"the RealSense driver needs pyrealsense2=={PYREALSENSE_VERSION} (the last release with the L515; "
            "wheels for CPython 3.10/3.11 on x86-64): pip install 'typetele[realsense]'") from exc
    return pyrealsense2


def intrinsics_from_realsense(intr: Any) -> CameraIntrinsics:
    """An ``rs.intrinsics`` (pixel centres at integers) -> :class:`CameraIntrinsics` (centres at +0.5)."""
    return CameraIntrinsics(width=int(intr.width), height=int(intr.height), fx=float(intr.fx), fy=float(intr.fy),
                            cx=float(intr.ppx) + 0.5, cy=float(intr.ppy) + 0.5)


def rgbd_from_frames(depth_frame: Any, color_frame: Any, *, depth_scale: float, intrinsics: CameraIntrinsics,
                     world_T_camera: Pose, depth_range: tuple[float, float] = (0.0, float("inf"))) -> RGBDFrame:
    """One registered pair of RealSense frames -> :class:`RGBDFrame` (the arrays are copied out of the SDK).

    Args:
        depth_frame: a z16 frame (``get_data``, ``get_width``, ``get_height``), aligned to the colour.
        color_frame: an rgb8 frame of the same size; its timestamp (ms) becomes the stamp (s).
        depth_scale: metres per z16 unit (``depth_sensor.get_depth_scale()``).
        intrinsics: of the colour stream.
        world_T_camera: the camera's optical frame in the world.
        depth_range: depths outside ``[near, far]`` m become 0 (no return).
    """
    z16 = np.asanyarray(depth_frame.get_data())
    rgb = np.asanyarray(color_frame.get_data())
    h, w = int(depth_frame.get_height()), int(depth_frame.get_width())
    if z16.dtype != np.uint16 or z16.shape != (h, w):
        raise DeviceError(f"RealSense depth must be z16 ({h}, {w}) uint16, got {z16.dtype} {z16.shape}")
    if rgb.dtype != np.uint8 or rgb.shape != (h, w, 3):
        raise DeviceError(f"RealSense colour must be rgb8 ({h}, {w}, 3) like the aligned depth, got "
                          f"{rgb.dtype} {rgb.shape}")
    if (intrinsics.width, intrinsics.height) != (w, h):
        raise DeviceError(f"RealSense intrinsics are {intrinsics.width}x{intrinsics.height} but the frames {w}x{h}")
    if not depth_scale > 0:
        raise DeviceError(f"RealSense depth scale must be > 0 m per unit, got {depth_scale}")
    depth = z16.astype(np.float32) * np.float32(depth_scale)
    near, far = depth_range
    depth[(depth < near) | (depth > far)] = 0.0
    return RGBDFrame(rgb=np.array(rgb, dtype=np.uint8, copy=True), depth=depth, intrinsics=intrinsics,
                     world_T_camera=world_T_camera, stamp=float(color_frame.get_timestamp()) / 1000.0)


class RealSenseCamera:
    """A RealSense L515 streaming registered RGB-D frames.

    Args:
        serial: the camera's serial number (``None``: the first camera found).
        depth_size: (width, height) of the depth stream (L515: 1024x768, 640x480, 320x240).
        color_size: (width, height) of the colour stream, and of every frame (depth is aligned to it).
        fps: frames per second of both streams.
        world_T_camera: the camera's optical frame in the world (the rig's extrinsics).
        depth_range: (near, far) m; depths outside become 0.
        timeout_ms: how long :meth:`read` waits for a frameset.
        rs_module: the ``pyrealsense2`` module (default: imported on :meth:`start`).
    """

    def __init__(self, serial: str | None = None, *, depth_size: tuple[int, int] = (1024, 768),
                 color_size: tuple[int, int] = (960, 540), fps: int = 30, world_T_camera: Pose | None = None,
                 depth_range: tuple[float, float] = (0.01, 3.0), timeout_ms: int = 1000,
                 rs_module: Any = None) -> None:
        self.serial = serial
        self.depth_size, self.color_size, self.fps = depth_size, color_size, fps
        self.world_T_camera = world_T_camera or Pose.identity()
        self.depth_range = depth_range
        self.timeout_ms = timeout_ms
        self._rs = rs_module
        self._pipeline: Any = None
        self._align: Any = None
        self._intrinsics: CameraIntrinsics | None = None
        self.depth_scale = 0.0
        self._lock = threading.Lock()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise DeviceError("RealSense camera: not started (call start())")
        return self._intrinsics

    def start(self) -> RealSenseCamera:
        """Start the pipeline; read the depth scale and the colour intrinsics."""
        rs = self._rs = self._rs or import_pyrealsense()
        pipeline, config = rs.pipeline(), rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.depth, self.depth_size[0], self.depth_size[1], rs.format.z16, self.fps)
        config.enable_stream(rs.stream.color, self.color_size[0], self.color_size[1], rs.format.rgb8, self.fps)
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            which = f"serial {self.serial}" if self.serial else "any camera"
            raise DeviceError(f"RealSense ({which}): cannot start depth {self.depth_size} and colour "
                              f"{self.color_size} at {self.fps} fps: {exc}") from exc
        try:
            self.depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
            color = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
            self._intrinsics = intrinsics_from_realsense(color)
            self._align = rs.align(rs.stream.color)
        except BaseException:
            pipeline.stop()
            raise
        self._pipeline = pipeline
        return self

    def read(self) -> RGBDFrame:
        """The next registered frameset (blocks up to ``timeout_ms``)."""
        with self._lock:
            if self._pipeline is None:
                raise DeviceError("RealSense camera: not started (call start())")
            try:
                frames = self._pipeline.wait_for_frames(self.timeout_ms)
            except RuntimeError as exc:
                raise DeviceError(f"RealSense camera {self.serial or ''}: no frames within "
                                  f"{self.timeout_ms} ms: {exc}") from exc
            frames = self._align.process(frames)
            depth, color = frames.get_depth_frame(), frames.get_color_frame()
            if not depth or not color:
                raise DeviceError("RealSense camera: a frameset without depth or colour")
            return rgbd_from_frames(depth, color, depth_scale=self.depth_scale, intrinsics=self.intrinsics,
                                    world_T_camera=self.world_T_camera, depth_range=self.depth_range)

    def stop(self) -> None:
        with self._lock:
            if self._pipeline is not None:
                try:
                    self._pipeline.stop()
                finally:
                    self._pipeline = None

    def __enter__(self) -> RealSenseCamera:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def list_cameras(rs_module: Any = None) -> list[dict[str, str]]:
    """Connected RealSense devices: ``[{"serial", "name", "firmware"}]``."""
    rs = rs_module or import_pyrealsense()
    out = []
    for device in rs.context().devices:
        def info(key: Any, d: Any = device) -> str:
            return d.get_info(key) if d.supports(key) else ""
        out.append({"serial": info(rs.camera_info.serial_number), "name": info(rs.camera_info.name),
                    "firmware": info(rs.camera_info.firmware_version)})
    return out
