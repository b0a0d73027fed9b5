"""The RealSense L515 driver on recorded frames (no camera can be attached here).

Frames are synthetic arrays saved by the tests as ``.npz`` recordings and played back by
a test double of the pyrealsense2 pipeline with its frame API shape (``wait_for_frames``,
``get_depth_frame``, ``get_data``, ``get_depth_scale``, ``get_intrinsics``...). The last
test runs real pyrealsense2 frames (a ``software_device``) through the same conversion.
"""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest

from typetele.devices.errors import DeviceError, MissingPackageError
from typetele.devices.realsense import RealSenseCamera, rgbd_from_frames
from typetele.devices.robot import Camera, CameraIntrinsics, Pose

W, H = 64, 48
SCALE = 0.00025  # the L515's depth unit, m
INTR = {"width": W, "height": H, "fx": 60.0, "fy": 61.0, "ppx": 31.3, "ppy": 23.6}


def record(path, frames: int = 3) -> None:
    """A table plane at 0.6 m with a 10 cm block on it, and a colour gradient."""
    z = np.full((frames, H, W), round(0.6 / SCALE), dtype=np.uint16)
    z[:, 10:20, 30:40] = round(0.5 / SCALE)
    z[:, 0, 0] = 0  # no return
    z[:, 0, 1] = round(5.0 / SCALE)  # beyond the range
    rgb = np.zeros((frames, H, W, 3), dtype=np.uint8)
    rgb[..., 0] = np.arange(W, dtype=np.uint8)[None, None, :] * 4
    rgb[..., 1] = np.arange(H, dtype=np.uint8)[None, :, None] * 5
    rgb[:, :, :, 2] = np.arange(frames, dtype=np.uint8)[:, None, None]
    np.savez(path, depth=z, color=rgb, timestamp_ms=1000.0 + 33.3 * np.arange(frames))


class Frame:
    def __init__(self, array: np.ndarray, stamp_ms: float) -> None:
        self.array, self.stamp_ms = array, stamp_ms

    def get_data(self) -> np.ndarray:
        return self.array

    def get_width(self) -> int:
        return self.array.shape[1]

    def get_height(self) -> int:
        return self.array.shape[0]

    def get_timestamp(self) -> float:
        return self.stamp_ms

    def __bool__(self) -> bool:
        return True


class FakeRealSense:
    """Stands for the ``pyrealsense2`` module, playing a recording back."""

    stream = SimpleNamespace(depth="depth", color="color")
    format = SimpleNamespace(z16="z16", rgb8="rgb8")

    def __init__(self, recording, *, fail_start: str | None = None) -> None:
        data = np.load(recording)
        self.depth, self.color, self.stamps = data["depth"], data["color"], data["timestamp_ms"]
        self.fail_start = fail_start
        self.configs: list = []
        self.aligned_to: list[str] = []
        self.stopped = False
        rs = self

        class _Config:
            def __init__(self) -> None:
                self.device, self.streams = None, []
                rs.configs.append(self)

            def enable_device(self, serial: str) -> None:
                self.device = serial

            def enable_stream(self, stream, width, height, fmt, fps) -> None:
                self.streams.append((stream, width, height, fmt, fps))

        class _Pipeline:
            def __init__(self) -> None:
                self.k = 0

            def start(self, config):
                if rs.fail_start:
                    raise RuntimeError(rs.fail_start)
                sensor = SimpleNamespace(get_depth_scale=lambda: SCALE)
                video = SimpleNamespace(get_intrinsics=lambda: SimpleNamespace(**INTR))
                return SimpleNamespace(get_device=lambda: SimpleNamespace(first_depth_sensor=lambda: sensor),
                                       get_stream=lambda s: SimpleNamespace(as_video_stream_profile=lambda: video))

            def wait_for_frames(self, timeout_ms):
                if self.k >= len(rs.depth):
                    raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
                k, self.k = self.k, self.k + 1
                depth, color = Frame(rs.depth[k], rs.stamps[k]), Frame(rs.color[k], rs.stamps[k])
                return SimpleNamespace(get_depth_frame=lambda: depth, get_color_frame=lambda: color)

            def stop(self) -> None:
                rs.stopped = True

        class _Align:
            def __init__(self, stream) -> None:
                rs.aligned_to.append(stream)

            def process(self, frames):
                return frames  # the recording is already registered

        self.config, self.pipeline, self.align = _Config, _Pipeline, _Align


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "l515.npz"
    record(path)
    return path


def test_frames_become_rgbd_frames(recording) -> None:
    rs = FakeRealSense(recording)
    world_T_camera = Pose(np.array([1.0, 0.0, 0.7]), np.array([0.0, 1.0, 0.0, 0.0]))
    camera = RealSenseCamera("f1230456", depth_size=(W, H), color_size=(W, H), fps=30, rs_module=rs,
                             world_T_camera=world_T_camera, depth_range=(0.01, 3.0)).start()
    try:
        assert isinstance(camera, Camera)
        config = rs.configs[0]
        assert config.device == "f1230456"
        assert config.streams == [("depth", W, H, "z16", 30), ("color", W, H, "rgb8", 30)]
        assert rs.aligned_to == ["color"]
        recorded = np.load(recording)
        for k in range(3):
            frame = camera.read()
            expected = recorded["depth"][k].astype(np.float32) * np.float32(SCALE)
            expected[0, 1] = 0.0  # 5 m is outside the range
            assert frame.depth.dtype == np.float32 and np.array_equal(frame.depth, expected)
            assert frame.depth[15, 35] == pytest.approx(0.5) and frame.depth[30, 5] == pytest.approx(0.6)
            assert np.array_equal(frame.rgb, recorded["color"][k]) and frame.rgb[0, 0, 2] == k
            assert frame.stamp == pytest.approx(recorded["timestamp_ms"][k] / 1000.0)
            assert frame.world_T_camera is world_T_camera
        assert camera.intrinsics == CameraIntrinsics(width=W, height=H, fx=60.0, fy=61.0, cx=31.8, cy=24.1)
        with pytest.raises(DeviceError, match="no frames within 1000 ms"):
            camera.read()
    finally:
        camera.stop()
    assert rs.stopped


def test_point_cloud_matches_realsense_deprojection(recording) -> None:
    rs = FakeRealSense(recording)
    camera = RealSenseCamera(depth_size=(W, H), color_size=(W, H), rs_module=rs).start()
    frame = camera.read()
    camera.stop()
    points = frame.point_cloud(frame="camera")
    v, u = np.nonzero(frame.depth)
    z = frame.depth[v, u].astype(np.float64)
    # rs2_deproject_pixel_to_point without distortion: pixel centres at integer coordinates
    x = (u - INTR["ppx"]) / INTR["fx"] * z
    y = (v - INTR["ppy"]) / INTR["fy"] * z
    assert np.allclose(points, np.stack([x, y, z], axis=1), atol=1e-6)


def test_start_failure_names_the_camera(recording) -> None:
    rs = FakeRealSense(recording, fail_start="No device connected")
    with pytest.raises(DeviceError, match=r"RealSense \(serial f999\): cannot start .*No device connected"):
        RealSenseCamera("f999", rs_module=rs).start()
    with pytest.raises(DeviceError, match="not started"):
        RealSenseCamera(rs_module=rs).read()


def test_unaligned_frames_are_refused() -> None:
    depth = Frame(np.zeros((H, W), dtype=np.uint16), 0.0)
    color = Frame(np.zeros((H * 2, W * 2, 3), dtype=np.uint8), 0.0)
    intr = CameraIntrinsics(width=W, height=H, fx=1, fy=1, cx=1, cy=1)
    with pytest.raises(DeviceError, match="like the aligned depth"):
        rgbd_from_frames(depth, color, depth_scale=SCALE, intrinsics=intr, world_T_camera=Pose.identity())
    with pytest.raises(DeviceError, match="z16"):
        rgbd_from_frames(Frame(np.zeros((H, W), dtype=np.float32), 0.0), color, depth_scale=SCALE,
                         intrinsics=intr, world_T_camera=Pose.identity())


def test_missing_pyrealsense2_says_how_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    with pytest.raises(MissingPackageError, match=r"pyrealsense2==2\.54\.2\.5684.*typetele\[realsense\]"):
        RealSenseCamera().start()


def test_real_pyrealsense2_frames_through_the_same_conversion() -> None:
    """Real frames from pyrealsense2's software device (its synthetic camera), depth scale from its sensor."""
    rs = pytest.importorskip("pyrealsense2")
    device = rs.software_device()
    depth_sensor, color_sensor = device.add_sensor("Depth"), device.add_sensor("Color")
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = W, H, 60.0, 61.0, 31.3, 23.6
    intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
    profiles = []
    for sensor, kind, uid, bpp, fmt in ((depth_sensor, rs.stream.depth, 0, 2, rs.format.z16),
                                        (color_sensor, rs.stream.color, 1, 3, rs.format.rgb8)):
        stream = rs.video_stream()
        stream.type, stream.index, stream.uid, stream.width, stream.height = kind, 0, uid, W, H
        stream.fps, stream.bpp, stream.fmt, stream.intrinsics = 30, bpp, fmt, intr
        profiles.append(sensor.add_video_stream(stream))
    depth_sensor.add_read_only_option(rs.option.depth_units, SCALE)
    device.create_matcher(rs.matchers.dlr_c)
    syncer = rs.syncer()
    depth_sensor.open(profiles[0])
    color_sensor.open(profiles[1])
    depth_sensor.start(syncer)
    color_sensor.start(syncer)
    z = (np.arange(W * H, dtype=np.uint16).reshape(H, W) * 3) % 8000
    rgb = np.random.default_rng(0).integers(0, 256, (H, W, 3), dtype=np.uint8)
    frames = None
    for k in range(3):
        for sensor, profile, data, bpp in ((depth_sensor, profiles[0], z, 2), (color_sensor, profiles[1], rgb, 3)):
            f = rs.software_video_frame()
            f.pixels, f.bpp, f.stride, f.timestamp = data.tobytes(), bpp, bpp * W, 1000.0 + 33.0 * k
            f.domain, f.frame_number = rs.timestamp_domain.hardware_clock, k
            f.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(f)
        frames = syncer.wait_for_frames(2000)
    assert frames.size() == 2
    from typetele.devices.realsense import intrinsics_from_realsense

    scale = depth_sensor.as_depth_sensor().get_depth_scale()
    frame = rgbd_from_frames(frames.get_depth_frame(), frames.get_color_frame(), depth_scale=scale,
                             intrinsics=intrinsics_from_realsense(profiles[1].as_video_stream_profile()
                                                                  .get_intrinsics()),
                             world_T_camera=Pose.identity())
    for sensor in (depth_sensor, color_sensor):
        sensor.stop()
        sensor.close()
    assert scale == pytest.approx(SCALE)
    assert np.array_equal(frame.rgb, rgb)
    assert np.allclose(frame.depth, z.astype(np.float32) * np.float32(scale))
    assert frame.stamp == pytest.approx(1.066)
    assert (frame.intrinsics.cx, frame.intrinsics.cy) == pytest.approx((31.8, 24.1))
