"""Figures of recording: MB on disk per 60 s episode, and frames per second of the sampler and the writer.

The camera frames are rendered by the simulated L515 (a handful with the arms in
different places, cycled; each frame is compressed on its own, so cycling does not
flatter the size). Without a working renderer they are drawn procedurally, and the
figures say which.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from typetele.record.frame import N_POINTS, RecordFrame


class _Image:
    """A stand-in camera frame: RGB and a precomputed world-frame cloud."""

    def __init__(self, rgb: np.ndarray, points: np.ndarray) -> None:
        self.rgb, self._points = rgb, points

    def point_cloud(self, *, frame: str = "world", stride: int = 1) -> np.ndarray:
        return self._points[::stride]


def _rendered_images(count: int) -> list[_Image]:
    from typetele.sim.camera import SimCamera
    from typetele.sim.world import World

    world = World.create()
    camera = SimCamera(world.model, world.data)
    rng = np.random.default_rng(0)
    images = []
    try:
        for _ in range(count):
            for side in ("left", "right"):
                world.arms[side].send_twist(rng.uniform(-0.15, 0.15, 3), np.zeros(3))
                world.hands[side].command(rng.uniform(0.0, 0.8, 16))
            world.step(100)
            frame = camera.read()
            images.append(_Image(frame.rgb, frame.point_cloud(frame="world")))
    finally:
        camera.close()
    return images


def _procedural_images(count: int) -> list[_Image]:
    """A textured table under a gradient, with moving blocks; a table-top cloud of 200k points."""
    rng = np.random.default_rng(0)
    v = np.mgrid[0:480, 0:640][0]
    images = []
    for i in range(count):
        rgb = np.empty((480, 640, 3), dtype=np.uint8)
        base = 120 + 60 * (v / 480.0)
        for c, gain in enumerate((1.0, 0.8, 0.55)):
            rgb[..., c] = np.clip(gain * base + rng.normal(0, 6, base.shape), 0, 255)
        x0 = 100 + 40 * i
        rgb[200:300, x0 : x0 + 80] = (200, 200, 205)
        points = np.column_stack([rng.uniform(-0.1, 0.9, 200_000), rng.uniform(-0.7, 0.7, 200_000),
                                  0.75 + rng.exponential(0.02, 200_000)]).astype(np.float32)
        images.append(_Image(rgb, points))
    return images


def _store_mb(path: Path) -> float:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 1e6


def sampler_fps(images: list[_Image], repeats: int = 3) -> float:
    """Frames per second of crop + voxel + random sampling of full-resolution world clouds."""
    from typetele.record.pointcloud import PointCloudSampler

    sampler = PointCloudSampler()
    clouds = [im.point_cloud() for im in images] * repeats
    start = time.perf_counter()
    for cloud in clouds:
        sampler(cloud)
    return len(clouds) / (time.perf_counter() - start)


def record_episode(images: list[_Image], *, seconds: float, fps: float, rgb_codec: str, root: Path) -> dict[str, Any]:
    """Record one episode through :class:`SimTimeRecorder` on a 2 ms simulated clock; its figures."""
    from typetele.record.recorder import FrameSources, RecorderConfig, SimTimeRecorder
    from typetele.record.writer import EpisodeWriter

    path = root / f"episode_{rgb_codec}.zarr"
    writer = EpisodeWriter(path, fps=fps, rgb_shape=images[0].rgb.shape[:2], rgb_codec=rgb_codec)
    count = {"n": 0}

    def camera() -> _Image:
        count["n"] += 1
        return images[count["n"] % len(images)]

    rng = np.random.default_rng(1)
    sources = FrameSources(camera=camera, state=lambda: rng.normal(size=44), action=lambda: rng.normal(size=44),
                           types=lambda: ("tip_pinch", "power_sphere_grasp"))
    recorder = SimTimeRecorder(writer, sources, RecorderConfig(fps=fps))
    recorder.start_episode()
    steps = round(seconds / 0.002)
    start = time.perf_counter()
    for k in range(steps + 1):
        recorder.poll(k * 0.002)
    recorder.end_episode()
    wall = time.perf_counter() - start
    status = recorder.status()
    from typetele.record.reader import DatasetReader

    stamps = DatasetReader(path).episode(0).array("timestamp")
    return {"frames": len(stamps), "mb": _store_mb(path), "capture_fps_wall": len(stamps) / wall,
            "fps_sim_time": (len(stamps) - 1) / float(stamps[-1] - stamps[0]), "missed": status.missed,
            "errors": status.errors}


def writer_fps(images: list[_Image], *, frames: int, rgb_codec: str, root: Path) -> dict[str, float]:
    """Frames per second of the writer alone (clouds already sampled), and MB of that store."""
    from typetele.record.pointcloud import PointCloudSampler
    from typetele.record.writer import EpisodeWriter

    sampler = PointCloudSampler()
    clouds = [sampler(im.point_cloud()) for im in images]
    path = root / f"writer_{rgb_codec}.zarr"
    writer = EpisodeWriter(path, rgb_shape=images[0].rgb.shape[:2], rgb_codec=rgb_codec)
    state = np.zeros(44, dtype=np.float32)
    writer.start_episode()
    start = time.perf_counter()
    for i in range(frames):
        j = i % len(images)
        writer.add_frame(RecordFrame(point_cloud=clouds[j], state=state, action=state, types=("a", "b"),
                                     timestamp=i / 15.0, rgb=images[j].rgb))
    writer.end_episode()
    return {"fps": frames / (time.perf_counter() - start), "mb": _store_mb(path)}


def run_recording_bench(*, seconds: float = 60.0, fps: float = 15.0, distinct_frames: int = 8) -> dict[str, Any]:
    """All figures: a ``seconds`` episode at ``fps`` with 640x480 RGB and 4096-point clouds."""
    try:
        images, source = _rendered_images(distinct_frames), "sim_l515_render"
    except Exception:  # no GL here: procedural frames, and the figures say so
        images, source = _procedural_images(distinct_frames), "procedural"
    frames = int(seconds * fps) + 1
    figures: dict[str, Any] = {"rgb_source": source, "episode_s": seconds, "fps_target": fps, "points": N_POINTS,
                               "rgb_shape": list(images[0].rgb.shape)}
    with tempfile.TemporaryDirectory(prefix="typetele-bench-") as tmp:
        root = Path(tmp)
        figures["sampler_fps"] = sampler_fps(images)
        episode = record_episode(images, seconds=seconds, fps=fps, rgb_codec="jpeg", root=root)
        figures.update({f"episode_{k}": v for k, v in episode.items()})
        for codec in ("jpeg", "lossless"):
            result = writer_fps(images, frames=frames, rgb_codec=codec, root=root)
            figures[f"writer_fps_{codec}"] = result["fps"]
            figures[f"mb_per_episode_{codec}"] = result["mb"]
    return {key: round(v, 3) if isinstance(v, float) else v for key, v in figures.items()}
